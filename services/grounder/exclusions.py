"""What the user said not to do, as safety conjuncts of the specification.

Each excluded cube gets its two pickups as actions that are always false
(``[](!pickup_left_cube_red & !pickup_right_cube_red)``), an excluded bin the drops into it, a
cube nothing may go on the stacks onto it, an excluded hand every action of that hand — each
conjunct with the user's phrase as its source, so that the controller is proved not to touch it
and the report shows why. The robot runs only the actions the grounding bound to a primitive, so
these propositions are never run: they are there to be false.
"""

from __future__ import annotations

from common import tasks
from common.propositions import object_token
from common.scenes import Scene
from common.spec import Conjunct, Spec, Variable
from services.grounder.reading import Exclusion
from services.grounder.references import describe
from services.grounder.symbols import World

ARMS = ("left", "right")


def forbidden_actions(exclusion: Exclusion, scene: Scene) -> list[str]:
    """The action propositions an exclusion keeps false."""
    names = []
    for cube in exclusion.cubes:
        names += [f"pickup_{arm}_{object_token(scene, cube)}" for arm in ARMS]
    for bin_id in exclusion.bins:
        names += [f"drop_{arm}_into_{bin_id}" for arm in ARMS]
    for cube in exclusion.onto:
        names += [f"stack_{arm}_onto_{object_token(scene, cube)}" for arm in ARMS]
    if exclusion.hand is not None:
        names += [f"{action}_{exclusion.hand}" for action in tasks.get(scene.task).actions]
    return names


def with_exclusions(spec: Spec, exclusions: list[Exclusion], scene: Scene) -> Spec:
    """``spec`` with one safety conjunct per exclusion over its forbidden actions."""
    taken = {v.name for v in spec.inputs} | {v.name for v in spec.outputs}
    outputs, conjuncts = [], []
    for exclusion in exclusions:
        names = [n for n in forbidden_actions(exclusion, scene) if n not in taken]
        if not names:
            continue
        taken |= set(names)
        outputs += [Variable(name=n, role="action") for n in names]
        source = f'"{exclusion.phrase}": never ' + ", ".join(names)
        conjuncts += [Conjunct(section="sys_init", formula=f"!{n}", source=source)
                      for n in names]
        conjuncts.append(Conjunct(section="sys_trans",
                                  formula=" & ".join(f"!{n}'" for n in names), source=source))
    if not outputs:
        return spec
    return Spec(inputs=spec.inputs, outputs=list(spec.outputs) + outputs,
                conjuncts=list(spec.conjuncts) + conjuncts, name=spec.name)


def nothing_sentence(exclusions: list[Exclusion], world: World) -> str:
    """What the robot says to an instruction that was only what not to do."""
    cubes = list(dict.fromkeys(c for e in exclusions for c in e.cubes))
    if cubes and set(cubes) == set(world.cubes):
        return "Okay, I won't move any of the cubes."
    colors = {world.color_of(c) for c in cubes}
    if len(cubes) > 1 and len(colors) == 1 and \
            set(cubes) == {c for c in world.cubes if world.color_of(c) in colors}:
        return f"Okay, I won't move any of the {colors.pop()} cubes."
    if cubes:
        names = [describe(world, c) for c in cubes]
        said = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " or " + names[-1]
        return f"Okay, I won't move {said}."
    bins = list(dict.fromkeys(b for e in exclusions for b in e.bins))
    if bins:
        return f"Okay, I won't put anything in {' or '.join(describe(world, b) for b in bins)}."
    onto = list(dict.fromkeys(c for e in exclusions for c in e.onto))
    if onto:
        return f"Okay, I won't put anything on {' or '.join(describe(world, c) for c in onto)}."
    return "Okay, I won't do anything."
