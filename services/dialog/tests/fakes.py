"""Fake services for the dialog's pure loop: canned worlds and groundings, a grounder that asks
which object a phrase means the way the grounder's contract says, and a synth whose verdict
depends on which assumptions the spec carries (worked out by hand for each case)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import msgspec

from common import keys, tasks
from common.grounding import ActionSymbol, GroundingSet, ObjectSymbol, Scope, ScopeSymbol, Span
from common.messages import (Candidate, Clarification, ErrorReply, ExecuteReply, GroundReply,
                             GroundRequest, RobotStatus, SceneReply, SynthReply, SynthRequest,
                             WorldState)
from common.propositions import sensor_valuation
from common.scenes import Scene, load_scene
from common.slugs_files import parse_structuredslugs
from common.spec import Assumption, Conjunct, Spec
from common.strategy import Controller, StrategyState
from services.dialog.actions import Action, Call, Record, Speak, Watch
from services.dialog.loop import Session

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
              scopes: list[ScopeSymbol], plan: str = "") -> GroundReply:
    return GroundReply(task=task, scopes=[s.scope for s in scopes], spec=spec,
                       grounding=GroundingSet(scopes=scopes), references=references, plan=plan)


@dataclass(frozen=True)
class Unclear:
    """A phrase of the instruction that fits several objects; each candidate is picked out by
    any of its ``words`` in an answer ("left" in "the one on your left")."""

    span: Span
    kind: str
    candidates: list[tuple[Candidate, set[str]]]
    reason: str = "ambiguous"


@dataclass
class FakeGrounder:
    """Grounds as the grounder's contract says: while a phrase is not decided by the choices
    (in order: an answer that fits one candidate decides, several narrows them, none leaves them
    as they were), it asks about the first such phrase; then ``ground(decided)`` with the
    object each phrase's span decided."""

    phrases: list[Unclear]
    ground: Callable[[dict[tuple[int, int], str]], GroundReply]
    requests: list[GroundRequest] = field(default_factory=list)

    def __call__(self, request: GroundRequest) -> GroundReply:
        self.requests.append(request)
        decided: dict[tuple[int, int], str] = {}
        for phrase in self.phrases:
            span = (phrase.span.start, phrase.span.end)
            offered, reason, misfit = phrase.candidates, phrase.reason, ""
            for choice in request.choices:
                if (choice.start, choice.end) != span:
                    continue
                words = set(choice.answer.lower().replace(",", " ").split())
                fits = [c for c in offered if c[1] & words]
                if len(fits) == 1:
                    decided[span] = fits[0][0].object
                    break
                if fits:
                    offered, reason, misfit = fits, "still_ambiguous", ""
                else:
                    reason, misfit = "fits_none", choice.answer
            if span not in decided:
                return GroundReply(task="sorting", clarifications=[Clarification(
                    reason=reason, span=phrase.span, kind=phrase.kind,
                    candidates=[c for c, _ in offered], answer=misfit)])
        return self.ground(decided)


def mention(object_id: str, start: int, end: int, words: str) -> ObjectSymbol:
    kind = "bin" if object_id.startswith("bin") else "cube"
    color = object_id.split("_")[1] if kind == "cube" else None
    return ObjectSymbol(id=object_id, type=kind, color=color, span=Span(start=start, end=end,
                                                                         words=words))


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
    # A reply, a function of the instruction's text, or a FakeGrounder (of the whole request).
    ground: GroundReply | Callable[[str], GroundReply] | FakeGrounder
    synth: FakeSynth
    run_end: str | list[str] = "done"   # a list: one per run, in order
    down: set[str] = field(default_factory=set)
    calls: list[Call] = field(default_factory=list)
    executed: list = field(default_factory=list)
    # Whether perception sees a run that ended "done" as its steps leave the table (False: the
    # table as it was, as after a "done" the robot did not earn).
    run_shows: bool = True
    # What a fake perception on the bus answers, the last first (``test_service.fake_services``).
    perceived: list[WorldState] = field(default_factory=list)

    def answer(self, session: Session, call: Call) -> list[Action]:
        self.calls.append(call)
        if call.service in self.down:
            return session.on_no_reply(call.id)
        request = call.request
        if call.key == keys.SCENE:
            return session.on_reply(call.id, SceneReply(scene=load_scene(request.name)))
        if call.key == keys.WORLD:
            if session.state == "checking" and self.run_shows:   # the run's end, as seen
                return session.on_reply(call.id, seen_after(self.scene, self.executed[-1]))
            return session.on_reply(call.id, WorldState(
                world=self.scene, sensors=sensor_valuation(self.scene)))
        if call.key == keys.GROUND:
            if isinstance(self.ground, FakeGrounder):
                reply = self.ground(request)
            else:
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


def seen_after(scene: Scene, request) -> WorldState:
    """Perception's world once the run of ``request`` (an ExecuteRequest) did its steps: each
    cube in or on its target, or lifted (unobserved) when only picked up."""
    scopes = [Scope(action=b.primitive, gripper=b.gripper, object=b.object)
              for b in request.bindings]
    goals = tasks.get(scene.task).step_goals(scopes)
    objects, lifted = [], []
    for obj in scene.objects:
        goal, where, _ = goals.get(obj.id, (None, "", ""))
        if goal in ("in", "on"):
            obj = msgspec.structs.replace(obj, position=None, on=where if goal == "on" else None,
                                          in_=where if goal == "in" else None)
        elif goal == "held":
            lifted.append(obj.id)
        objects.append(obj)
    world = msgspec.structs.replace(scene, objects=objects)
    return WorldState(world=world, sensors=sensor_valuation(world), sim_time=12.0,
                      unobserved=lifted)


_END_MESSAGES = {"done": "",
                 "stale_plan": "the world changed since the plan was made: "
                               "observed_cube_blue is false"}


def says(actions: list[Action], kind: str | None = None) -> list[str]:
    return [a.text for a in actions if isinstance(a, Speak) and (kind is None or a.kind == kind)]


def records(actions: list[Action], kind: str) -> list[dict]:
    return [a.data for a in actions if isinstance(a, Record) and a.kind == kind]
