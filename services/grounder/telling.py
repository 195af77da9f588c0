"""The robot's own words for what it will do: made from the grounding (the objects'
descriptions, in order), never echoed from what the user typed — "put teh bleu cube in the left
bin" comes back as "put the blue cube in the left bin"."""

from __future__ import annotations

from services.grounder.plan import Step
from services.grounder.references import describe
from services.grounder.symbols import World


def plan_words(steps: list[Step], world: World) -> list[str]:
    """One phrase per cube moved, in order: "put the red cube in the left bin", "pick up the
    blue cube" (held), "put the green cube on the red cube"."""
    phrases: list[str] = []
    picked: dict[str, int] = {}     # cube -> the index of its "pick up" phrase, until released
    hands: dict[str, str] = {}      # cube -> " with my left hand", when the words named it
    for step in steps:
        if step.action == "pickup":
            picked[step.object] = len(phrases)
            hands[step.object] = f" with my {step.arm} hand" if step.hand else ""
            phrases.append(f"pick up {describe(world, step.object)}{hands[step.object]}")
            continue
        cube = step.carried
        where = "in" if step.action == "drop" else "on"
        target = describe(world, step.object)
        if cube is not None and cube in picked:
            phrases[picked.pop(cube)] = (f"put {describe(world, cube)} {where} {target}"
                                         f"{hands.get(cube, '')}")
        else:
            phrases.append(f"put it {where} {target}")
    return phrases


def plan_sentence(steps: list[Step], world: World) -> str:
    """"put the red cube in the left bin, then put the blue cube on the red cube"."""
    return ", then ".join(plan_words(steps, world))
