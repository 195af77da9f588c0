"""Fake services for the dialog's pure loop: canned worlds and groundings, and a synth whose
verdict depends on which assumptions the spec carries (worked out by hand for each case)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from common import keys
from common.grounding import ActionSymbol, GroundingSet, Scope, ScopeSymbol
from common.messages import (ErrorReply, ExecuteReply, GroundReply, RobotStatus, SceneReply,
                             SynthReply, SynthRequest, WorldState)
from common.propositions import sensor_valuation
from common.scenes import Scene, load_scene
from common.slugs_format import parse_structuredslugs
from common.spec import Assumption, Conjunct, Spec
from common.strategy import Controller, StrategyState
from services.dialog.loop import Action, Call, Record, Session, Speak, Watch

SPECS = Path(__file__).resolve().parents[2] / "synth" / "tests" / "specs"


def paper_spec(name: str) -> Spec:
    return parse_structuredslugs((SPECS / f"{name}.structuredslugs").read_text(), name=name)


def controller_for(spec: Spec) -> Controller:
    inputs = [v.name for v in spec.inputs]
    outputs = [v.name for v in spec.outputs]
    state = StrategyState(id=0, inputs={n: True for n in inputs},
                          outputs={n: False for n in outputs}, successors=[0])
    return Controller(inputs=inputs, outputs=outputs, states=[state], initial=[0])


def scope(action: str, gripper: str, obj: str, proposition: str) -> ScopeSymbol:
    return ScopeSymbol(scope=Scope(action=action, gripper=gripper, object=obj),
                       action=ActionSymbol(type=action, proposition=proposition,
                                           gripper=gripper, objects=[obj]))


def grounding(task: str, spec: Spec, references: dict[str, str],
              scopes: list[ScopeSymbol]) -> GroundReply:
    return GroundReply(task=task, scopes=[s.scope for s in scopes], spec=spec,
                       grounding=GroundingSet(scopes=scopes), references=references)


@dataclass
class FakeSynth:
    """Unrealizable until the spec's env liveness holds one of ``repairs`` (each a set of
    formulas that together repair it); ``ranked`` are the candidates it mines, best first."""

    ranked: list[Assumption]
    repairs: list[set[str]]
    unsat_core: list[Conjunct] | None = None
    realizable_with_init: bool = False
    requests: list[SynthRequest] = field(default_factory=list)

    def __call__(self, request: SynthRequest) -> SynthReply:
        self.requests.append(request)
        if self.unsat_core is not None:
            return SynthReply(verdict="unsatisfiable", seconds=0.01, core=self.unsat_core)
        assumed = {c.formula for c in request.spec.section("env_liveness")}
        if any(r <= assumed for r in self.repairs) or (
                self.realizable_with_init and request.init_state):
            return SynthReply(verdict="realizable", seconds=0.01,
                              controller=controller_for(request.spec))
        candidates = [a for a in self.ranked if a.formula not in request.rejected
                      and a.formula not in assumed] if request.mine else []
        return SynthReply(verdict="unrealizable", seconds=0.01, candidates=candidates)


@dataclass
class FakeStack:
    """Answers a session's calls the way the real services would, synchronously."""

    scene: Scene
    ground: GroundReply | Callable[[str], GroundReply]
    synth: FakeSynth
    run_end: str | list[str] = "done"   # a list: one per run, in order
    down: set[str] = field(default_factory=set)
    calls: list[Call] = field(default_factory=list)
    executed: list = field(default_factory=list)

    def answer(self, session: Session, call: Call) -> list[Action]:
        self.calls.append(call)
        if call.service in self.down:
            return session.on_no_reply(call.id)
        request = call.request
        if call.key == keys.SCENE:
            return session.on_reply(call.id, SceneReply(scene=load_scene(request.name)))
        if call.key == keys.WORLD:
            return session.on_reply(call.id, WorldState(
                world=self.scene, sensors=sensor_valuation(self.scene)))
        if call.key == keys.GROUND:
            reply = self.ground(request.text) if callable(self.ground) else self.ground
            if isinstance(reply, ErrorReply):
                return session.on_error(call.id, reply)
            return session.on_reply(call.id, reply)
        if call.key == keys.SYNTHESIZE:
            return session.on_reply(call.id, self.synth(request))
        if call.key == keys.EXECUTE:
            self.executed.append(request)
            return session.on_reply(call.id, ExecuteReply(accepted=True, run_id=request.run_id))
        raise AssertionError(f"unexpected call {call}")

    def run(self, session: Session, actions: list[Action]) -> list[Action]:
        """Carry out calls and watches until the session waits for the user (or is done)."""
        out: list[Action] = []
        queue = list(actions)
        while queue:
            action = queue.pop(0)
            out.append(action)
            if isinstance(action, Call):
                queue.extend(self.answer(session, action))
            elif isinstance(action, Watch):
                end = self.run_end.pop(0) if isinstance(self.run_end, list) else self.run_end
                queue.extend(session.on_status(RobotStatus(
                    run_id=action.run_id, state=end, sim_time=12.0,
                    message=_END_MESSAGES.get(end, "the lid stayed closed"),
                    final_world=self.scene)))
        return out


_END_MESSAGES = {"done": "",
                 "stale_plan": "the world changed since the plan was made: "
                               "observed_cube_blue is false"}


def says(actions: list[Action], kind: str | None = None) -> list[str]:
    return [a.text for a in actions if isinstance(a, Speak) and (kind is None or a.kind == kind)]


def records(actions: list[Action], kind: str) -> list[dict]:
    return [a.data for a in actions if isinstance(a, Record) and a.kind == kind]
