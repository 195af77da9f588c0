"""The robot's own words for what it will do and for where things are: made from the grounding
(the objects' descriptions, in order), never echoed from what the user typed — "put teh bleu
cube in the left bin" comes back as "put the blue cube in the left bin"."""

from __future__ import annotations

from services.grounder.plan import Step
from services.grounder.references import describe
from services.grounder.symbols import World


def plan_words(steps: list[Step], world: World) -> list[str]:
    """One phrase per cube moved, in order: "put the red cube in the left bin", "pick up the
    blue cube" (held), "put the green cube on the red cube"."""
    phrases: list[str] = []
    held: dict[str, str] = {}       # arm -> cube picked, not yet released
    for step in steps:
        if step.action == "pickup":
            held[step.arm] = step.object
            phrases.append(f"pick up {describe(world, step.object)}")
            continue
        cube = step.carried or held.get(step.arm)
        held.pop(step.arm, None)
        where = "in" if step.action == "drop" else "on"
        target = describe(world, step.object)
        if cube is not None and f"pick up {describe(world, cube)}" in phrases:
            k = len(phrases) - 1 - phrases[::-1].index(f"pick up {describe(world, cube)}")
            phrases[k] = f"put {describe(world, cube)} {where} {target}"
        else:
            phrases.append(f"put it {where} {target}")
    return phrases


def plan_sentence(steps: list[Step], world: World) -> str:
    """"put the red cube in the left bin, then put the blue cube on the red cube"."""
    return ", then ".join(plan_words(steps, world))


def where_things_are(world: World) -> str:
    """Where every cube is, in one sentence: "The blue cube is on the green cube and the red
    cube is in the left bin." Cubes on the table are said only when nothing else is."""
    placed, on_table = [], []
    for cube in world.cubes:
        obj = world.objects[cube]
        name = describe(world, cube)
        if getattr(obj, "in_", None):
            placed.append(f"{name} is in {describe(world, obj.in_)}")
        elif world.rests_on(cube) is not None:
            placed.append(f"{name} is on {describe(world, world.rests_on(cube))}")
        else:
            on_table.append(name)
    if not placed:
        return "Every cube is on the table." if on_table else "There are no cubes on the table."
    if len(placed) == 1:
        text = placed[0]
    else:
        text = ", ".join(placed[:-1]) + " and " + placed[-1]
    return text[0].upper() + text[1:] + "."
