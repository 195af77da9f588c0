"""What an instruction asks that cannot be done whatever the world does (the grounder refuses
it in the user's terms instead of planning it)."""

from __future__ import annotations

from services.grounder.plan import Step, held_in
from services.grounder.references import describe
from services.grounder.symbols import World


def impossible_steps(steps: list[Step], world: World) -> list[str]:
    """What the instruction asks that cannot be done whatever the world does, in the user's
    terms: a cube that is in a bin (it stays there), one cube put into two bins, a cube picked
    up from under the cube the instruction itself put on it, a second cube picked up by a hand
    that still holds one (or by the other hand, when the instruction named this one), a cube
    put on itself, on a cube in a hand, or on a cube another was put on, and one cube a clause
    puts in two places. (A drop with nothing picked up is not refused here: its specification
    is unsatisfiable, and the robot explains it from the minimal core, as in the paper.)"""
    problems: list[str] = []
    dropped: dict[str, str] = {}
    covered_by: dict[str, str] = {}
    holding: dict[str, str] = held_in(world)   # hand -> the cube in it
    released: dict[tuple[int, int], str] = {}  # a clause's words -> the cube it put down
    for step in steps:
        if step.action == "pickup":
            cube = world.objects.get(step.object)
            name = _name(world, step.object)
            if step.hand is not None and step.arm != step.hand and step.hand in holding:
                # ("pick up the red cube and the blue cube with your right hand": the blue one
                # was picked up with the left hand, against what was said)
                problems.append(f"I can hold only one cube in my {step.hand} hand, and it "
                                f"would hold {_name(world, holding[step.hand])}: say which hand "
                                f"should pick up {name}")
            if step.arm in holding and holding[step.arm] != step.object:
                problems.append(f"I can't pick up {name} with my {step.arm} hand while it holds "
                                f"{_name(world, holding[step.arm])}: tell me where to put "
                                f"{_name(world, holding[step.arm])} first")
            holding[step.arm] = step.object
            if cube is not None and cube.in_ is not None:
                problems.append(f"{name[0].upper()}{name[1:]} is already in "
                                f"{_name(world, cube.in_)}: I can't take it out again")
            elif step.object in dropped:
                problems.append(f"I can't put {name} in {_name(world, dropped[step.object])} and "
                                f"then move it again: a cube in a bin stays there")
            elif step.object in covered_by:
                problems.append(f"I can't pick up {name} after putting "
                                f"{_name(world, covered_by[step.object])} on it")
            for target, top in list(covered_by.items()):
                if top == step.object:
                    del covered_by[target]
        elif step.action == "stack" and holding.get(step.arm) == step.object:
            problems.append(f"I can't put {_name(world, step.object)} on itself: tell me which "
                            f"cube it goes on")
        elif step.action == "stack" and step.object in holding.values():
            problems.append(f"I can't put a cube on {_name(world, step.object)} while I hold "
                            f"it: tell me where {_name(world, step.object)} goes first")
        elif step.action == "stack" and step.object in covered_by and \
                covered_by[step.object] != step.carried:
            problems.append(f"I can't put a second cube on {_name(world, step.object)} after "
                            f"putting {_name(world, covered_by[step.object])} on it: tell me "
                            f"where the second one goes")
        elif step.action in ("drop", "stack") and step.carried is None and \
                step.span in released:
            # ("put a blue cube on each of the other cubes": one cube, stacked three times)
            where = "cube it goes on" if step.action == "stack" else "bin it goes in"
            problems.append(f"A cube goes in one place only: tell me which {where}, "
                            f"{_name(world, released[step.span])}")
        elif step.action == "drop" and step.carried is not None:
            dropped[step.carried] = step.object
        elif step.action == "stack" and step.carried is not None:
            covered_by[step.object] = step.carried
        if step.action in ("drop", "stack"):
            holding.pop(step.arm, None)
            if step.carried is not None:
                released[step.span] = step.carried
    return list(dict.fromkeys(problems))


def _name(world: World, object_id: str) -> str:
    return describe(world, object_id)
