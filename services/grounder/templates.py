"""Formula templates: the instruction's steps to GR(1) conjuncts, per task.

The vocabulary (action and memory propositions) and every template are documented in
``VOCABULARY.md`` beside this file; the paper's formulas (1)-(4) are the pickup templates:

    sorting   "Pick up the blue cube with your right hand"
              SYS_TRANS     (!observed_cube_blue' | right_gripper) -> !pickup_right'
              SYS_LIVENESS  pickup_right
    stacking  "Take the red cube"
              SYS_TRANS     (!observed_cube_red' | understack_cube_red' | right_gripper) -> !pickup_right'
              SYS_LIVENESS  pickup_right

Memory propositions are set and reset by actions as in the authors' LTLMoP specifications
("right_gripper is set on pickup_right and reset on drop_right"). Every conjunct carries the phrase
it came from in its ``source``.
"""

from __future__ import annotations

import re
from collections import OrderedDict

from common import tasks
from common.propositions import bin_clear, object_token, observed, sensor_names, understack
from common.scenes import Scene
from common.spec import Conjunct, Spec, Variable
from services.grounder.plan import Step


def _quote(phrase: str) -> str:
    return f'"{phrase}"' if phrase else "(no phrase)"


class _Names:
    """Action proposition names: ``pickup_right``, or object-specific ``pickup_right_cube_red``."""

    def __init__(self, steps: list[Step], scene: Scene):
        self.scene = scene
        self.task = tasks.get(scene.task)
        cubes = {s.object for s in steps if self.takes(s)}
        cubes |= {s.carried for s in steps if s.carried is not None}
        self.object_specific = len(cubes) > 1
        self.by_key: dict[tuple, str] = {}
        self.used: set[str] = set()

    def takes(self, step: Step) -> bool:
        """Whether the step takes a cube (a pickup) rather than letting one go."""
        return self.task.step(step.action).takes

    def token(self, object_id: str) -> str:
        return object_token(self.scene, object_id)

    def action(self, step: Step) -> str:
        key = (step.action, step.arm, step.object, step.carried)
        if key in self.by_key:
            return self.by_key[key]
        name = f"{step.action}_{step.arm}"
        if self.object_specific:
            cube = step.object if self.takes(step) else (step.carried or step.object)
            name += f"_{self.token(cube)}"
        if name in self.used:
            name += f"_to_{self.token(step.object)}"
        suffix, base = 2, name
        while name in self.used:
            name, suffix = f"{base}_{suffix}", suffix + 1
        self.used.add(name)
        self.by_key[key] = name
        return name

    def fill(self, text: str, step: Step, act: str, holder: str) -> str:
        """A template of the step's task (``common.tasks.StepTemplate``) with its placeholders
        filled for ``step``."""
        obj = self.scene.get(step.object)
        values = {"act": act, "gripper": f"{step.arm}_gripper", "holder": holder}
        if obj.type == "bin":
            values["bin_clear"] = bin_clear(obj.side)
        else:
            token = self.token(step.object)
            values.update(observed=observed(token), understack=understack(token))
        return text.format(**values)


def build_spec(steps: list[Step], scene: Scene, name: str = "") -> Spec:
    """The GR(1) specification of the steps in ``scene``: sensors in, actions and memories out.
    Each step's own conjuncts come from its task's template (``common.tasks``)."""
    names = _Names(steps, scene)
    conjuncts: list[Conjunct] = []
    actions: "OrderedDict[str, Step]" = OrderedDict()
    memories: "OrderedDict[str, tuple[list[str], list[str], str]]" = OrderedDict()
    arm_phrases: dict[str, list[tuple[str, str, str]]] = {}
    step_names = [names.action(step) for step in steps]

    def add(section: str, formula: str, source: str) -> None:
        conjunct = Conjunct(section=section, formula=formula, source=source)
        if conjunct not in conjuncts:
            conjuncts.append(conjunct)

    # Which cubes each arm carries to a release, when several are carried.
    holding_memory: dict[tuple[str, str], str] = {}
    if names.object_specific:
        for step in steps:
            if not names.takes(step) and step.carried is not None:
                holding_memory[(step.arm, step.carried)] = (
                    f"{step.arm}_holding_{names.token(step.carried)}")

    pickup_of: dict[str, str] = {}
    for step, act in zip(steps, step_names):
        source = _quote(step.phrase)
        gripper = f"{step.arm}_gripper"
        template = names.task.step(step.action)
        actions.setdefault(act, step)
        arm_phrases.setdefault(step.arm, []).append((step.action, act, step.phrase))
        holder = gripper if template.takes else holding_memory.get((step.arm, step.carried),
                                                                      gripper)
        blocked = [names.fill(t, step, act, holder) for t in template.blocked]
        add("sys_trans", f"({' | '.join(blocked)}) -> !{act}'", source)
        add("sys_liveness", act, source)
        for effect in template.effects:
            add("env_trans", names.fill(effect, step, act, holder), source)
        if template.takes:
            pickup_of[step.object] = act
            memories.setdefault(gripper, ([], [], step.arm))[0].append(act)
            key = (step.arm, step.object)
            if key in holding_memory:
                memories.setdefault(holding_memory[key], ([], [], step.arm))[0].append(act)
        else:
            memories.setdefault(gripper, ([], [], step.arm))[1].append(act)
            if holder != gripper:
                memories.setdefault(holder, ([], [], step.arm))[1].append(act)

    # Memory: set on the arm's pickups, reset on its releases (LTLMoP's "is set on ... and reset
    # on ..."). An arm that never releases keeps the paper's bare formula (1): no update rule.
    for memory, (sets, resets, arm) in memories.items():
        if not resets:
            continue
        sets_text = " | ".join(f"{a}'" for a in dict.fromkeys(sets))
        resets_text = " | ".join(f"{a}'" for a in dict.fromkeys(resets))
        held = f"({sets_text} | {memory})" if sets else memory
        phrases = "; ".join(dict.fromkeys(_quote(p) for _, _, p in arm_phrases[arm]))
        add("sys_trans", f"{memory}' <-> ({held} & !({resets_text}))",
            f"memory {memory}: set on {', '.join(dict.fromkeys(sets)) or 'nothing'}, reset on "
            f"{', '.join(dict.fromkeys(resets))}; {phrases}")

    # One thing at a time per arm.
    by_arm: dict[str, list[str]] = {}
    for act, step in actions.items():
        by_arm.setdefault(step.arm, []).append(act)
    for arm, acts in by_arm.items():
        for i, a in enumerate(acts):
            for b in acts[i + 1:]:
                add("sys_trans", f"!({a}' & {b}')",
                    f"one action at a time for the {arm} arm: {_quote(actions[a].phrase)}, "
                    f"{_quote(actions[b].phrase)}")

    # Order that matters: a stack onto a cube that an earlier step stacked must wait for it.
    stacked_by: dict[str, str] = {}
    for step, act in zip(steps, step_names):
        if step.action != "stack":
            continue
        if step.object in stacked_by:
            token = names.token(step.object)
            placed = f"placed_{token}"
            earlier = stacked_by[step.object]
            reset = pickup_of.get(step.object)
            update = (f"{placed}' <-> (({earlier}' | {placed}) & !{reset}')" if reset
                      else f"{placed}' <-> ({earlier}' | {placed})")
            add("sys_trans", update, f"memory {placed}: set on {earlier}"
                                     f"{', reset on ' + reset if reset else ''}")
            add("sys_trans", f"!{placed} -> !{act}'",
                f"order: {_quote(step.phrase)} after {_quote(actions[earlier].phrase)}")
            memories.setdefault(placed, ([earlier], [reset] if reset else [], step.arm))
        if step.carried is not None:
            stacked_by[step.carried] = act

    outputs = [Variable(name=a, role="action") for a in actions]
    used_memories = [m for m in memories if any(m in c.formula for c in conjuncts)]
    outputs += [Variable(name=m, role="memory") for m in used_memories]
    init = [Conjunct(section="sys_init", formula=f"!{v.name}",
                     source="the robot starts doing nothing, holding nothing")
            for v in outputs]
    inputs = [Variable(name=s, role="sensor") for s in sensor_names(scene)]
    return Spec(inputs=inputs, outputs=outputs, conjuncts=init + conjuncts, name=name)


_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_CONSTANTS = {"TRUE", "FALSE"}


def foreign_propositions(spec: Spec, scene: Scene) -> list[str]:
    """The propositions of ``spec`` that are neither a sensor of ``scene``
    (``common.propositions.sensor_names``) nor one of the spec's own outputs; [] when none."""
    sensors = set(sensor_names(scene))
    outputs = {v.name for v in spec.outputs}
    foreign = [v.name for v in spec.inputs if v.name not in sensors]
    for conjunct in spec.conjuncts:
        for name in _IDENTIFIER.findall(conjunct.formula):
            if name not in sensors and name not in outputs and name not in _CONSTANTS:
                foreign.append(name)
    return list(dict.fromkeys(foreign))


def write_spec(spec: Spec) -> str:
    """The structured-slugs text of a spec (the one place the grounder writes it)."""
    try:
        from common.slugs_format import write_structuredslugs
    except ImportError:  # until common/slugs_format.py lands: the same format, written here
        return _write_structuredslugs(spec)
    return write_structuredslugs(spec)


def _write_structuredslugs(spec: Spec) -> str:
    out: list[str] = []
    for header, variables in (("[INPUT]", spec.inputs), ("[OUTPUT]", spec.outputs)):
        out.append(header)
        out.extend(v.name for v in variables)
        out.append("")
    for section in ("env_init", "sys_init", "env_trans", "sys_trans", "env_liveness",
                    "sys_liveness"):
        conjuncts = spec.section(section)
        if conjuncts:
            out.append(f"[{section.upper()}]")
            for c in conjuncts:
                if c.source:
                    out.append("# source: " + " ".join(c.source.split()))
                out.append(c.formula)
            out.append("")
    return "\n".join(out)
