"""Referring expressions: the user's own words for every object the instruction grounded.

The dialog asks about objects in these words ("Will the blue block remain within reach?"). For
each object the most descriptive phrase the user used is kept: one with a noun beats a pronoun
("the blue block" over "it"), one with a color or a place beats a bare noun ("the cube on the left"
over "the cube"), and among equals the first. An object the user only called "it" gets a
description made from its properties, worded as the user worded its kind ("the red block").
"""

from __future__ import annotations

from services.grounder.lexicon import COLOR_WORDS
from services.grounder.symbols import World

NOUNS = {"cube", "block", "box", "bin", "basket", "container", "bucket", "tray", "crate",
          "brick", "square", "piece", "one", "hand", "arm", "gripper", "object", "thing"}
_PLACE_WORDS = {"left", "right", "middle", "center", "top", "bottom", "innermost", "outermost",
                "leftmost", "rightmost", "closest", "nearest", "farthest", "furthest", "front",
                "back", "far", "inner", "outer"}
_DROP_LEADING = {"a", "an", "this", "that", "another", "one"}


def _informativeness(words: list[str]) -> int:
    score = 0
    if any(w in NOUNS and w != "one" for w in words):
        score += 2
    if any(w in COLOR_WORDS for w in words):
        score += 1
    if any(w in _PLACE_WORDS for w in words):
        score += 1
    return score


def _tidy(words: list[str]) -> str:
    """A mention as a definite description ("a green cube" -> "the green cube")."""
    words = [w for w in words if w not in (",", ".")]
    if words and words[0] in _DROP_LEADING and len(words) > 1:
        words = ["the"] + words[1:]
    elif words and words[0] not in ("the", "your", "my") and words[0] not in ("both", "all"):
        words = ["the"] + words
    if words and words[0] == "your":
        words = ["the"] + words[1:]
    return " ".join(words)


def describe(world: World, object_id: str, noun: str | None = None) -> str:
    """A description of an object from its properties: "the red cube", "the left bin"."""
    if object_id.startswith("gripper_"):
        return f"the {object_id.split('_', 1)[1]} hand"
    obj = world.objects[object_id]
    if obj.type == "bin":
        return f"the {obj.side} {noun or 'bin'}"
    same = [c for c in world.cubes if world.color_of(c) == obj.color]
    text = f"the {obj.color} {noun or 'cube'}"
    if len(same) < 2:
        return text
    # One of several of its colour: where it is, if no other is there; else which of them.
    where = {c: _where(world, c) for c in same}
    if list(where.values()).count(where[object_id]) == 1:
        return f"{text} {where[object_id]}"
    placed = [c for c in same if world.position(c) is not None]
    for key, words in ((lambda c: world.position(c)[1], "leftmost"),
                       (lambda c: -world.position(c)[1], "rightmost"),
                       (lambda c: -world.position(c)[0], "closest to you"),
                       (lambda c: world.position(c)[0], "farthest from you")):
        if placed and object_id in placed and max(placed, key=key) == object_id:
            if words.startswith(("left", "right")):
                return f"the {words} {obj.color} {noun or 'cube'}"
            return f"{text} {words}"
    return f"{text} {where[object_id]}"


def _where(world: World, cube_id: str) -> str:
    below = world.rests_on(cube_id)
    if below is not None:
        return f"on {describe(world, below)}"
    side = world.side_of(cube_id)
    return f"on the {side}" if side in ("left", "right") else "in the middle"


def referring_expressions(world: World, mentions: list[tuple[str, list[str]]]) -> dict[str, str]:
    """For each object, the user's best words for it; ``mentions`` are (object, words) in order."""
    best: dict[str, tuple[int, str]] = {}
    nouns: dict[str, str] = {}
    for object_id, words in mentions:
        for w in words:
            if w in NOUNS and w != "one":
                nouns.setdefault(world.type_of(object_id), w)
        score = _informativeness(words)
        if score >= 2 and (object_id not in best or score > best[object_id][0]):
            best[object_id] = (score, _tidy(words))
    out: dict[str, str] = {}
    for object_id, _ in mentions:
        if object_id in out:
            continue
        if object_id in best:
            out[object_id] = best[object_id][1]
        else:
            out[object_id] = describe(world, object_id, nouns.get(world.type_of(object_id)))
    return out
