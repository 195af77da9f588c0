"""Answers to "which one?" read among the candidates only, and the words that tell the
candidates apart in the question.

An answer is read in the user's words, compared with the other candidates: a colour, a side or a
superlative ("the left one", "the leftmost", "the nearer one": of a cube in the middle and one on
the right, the one in the middle is the left one), an ordinal in the question's order ("the
second one"), what it rests on ("the one on the red cube"), what it is nearest or farthest from
("the one closest to the red cube"), or the others ("not that one, the other", "not the left
one"). An answer that fits none gives no candidate, and the robot asks again.

Candidates are listed from the robot's left to its right, so that "the first one" and "the second
one" mean the same whether the user counts the question's list or the table.
"""

from __future__ import annotations

from common.messages import Candidate
from services.grounder.features import rank_of
from services.grounder.lexicon import BIN_NOUNS, COLOR_WORDS, ORDINALS, RELATION_WORDS, WORD_CLASS
from services.grounder.symbols import World, extremes, holds
from services.grounder.tagger import tag, tokenize

# Relations true of an object alone, applied before the superlatives that compare.
_ABSOLUTE_RELATIONS = ("left", "right", "center", "top", "bottom", "above")
_BACKWARD = {"other", "remaining", "rest"}
# Relation words of an answer or a description: the corpus annotation's, and "far" (the far one).
_RELATION_OF = {**RELATION_WORDS, "far": "back"}
# Words of a place measured from another object: nearest it, or farthest from it.
_NEAR_WORDS = {"nearest", "closest", "near", "close", "next", "by", "beside", "nearer", "closer"}
_FAR_WORDS = {"farthest", "furthest", "far", "farther", "further"}
# Cubes whose distances to a landmark differ by less than this (metres) are equally near.
_SAME_DISTANCE = 0.01


def ordered(world: World, objects: list[str]) -> list[str]:
    """Objects from the robot's left to its right (a stacked cube at its stack's place)."""
    def key(o: str):
        position = world.position(o)
        return (-(position[1]) if position else 0.0, position[0] if position else 0.0, o)
    return sorted(objects, key=key)


def distinguish(world: World, candidates: list[str]) -> list[Candidate]:
    """Each candidate with what tells it from the others ("on your left", "on the green cube",
    "closest to you"), in the order given."""
    from services.grounder.references import describe
    out: list[Candidate] = []
    for object_id in candidates:
        distinct = _distinct(world, object_id, candidates)
        base = (f"the {world.color_of(object_id)} cube" if world.type_of(object_id) == "cube"
                else describe(world, object_id))
        out.append(Candidate(object=object_id, distinct=distinct,
                             description=f"{base} {distinct}"))
    return out


def _distinct(world: World, object_id: str, candidates: list[str]) -> str:
    colors = {world.color_of(o) for o in candidates}
    below = world.rests_on(object_id)
    side = world.side_of(object_id)
    sides = [world.side_of(o) for o in candidates]
    if sides.count(side) == 1 and side in ("left", "right"):
        return f"on your {side}"
    if sides.count(side) == 1 and side == "center":
        return "in the middle"
    if below is not None and [world.rests_on(o) for o in candidates].count(below) == 1:
        from services.grounder.references import describe
        return f"on {describe(world, below)}"
    if len(colors) == len(candidates):
        return f"that is {world.color_of(object_id)}"
    placed = [o for o in candidates if world.position(o) is not None]
    if len(placed) == len(candidates):
        for relation, words in (("front", "closest to you"), ("back", "farthest from you"),
                                ("leftmost", "farthest to your left"),
                                ("rightmost", "farthest to your right")):
            if holds(world, relation, object_id, placed):
                return words
        rank = ordered(world, candidates).index(object_id) + 1
        ordinal = {v: k for k, v in ORDINALS.items()}.get(rank, str(rank))
        return f"{ordinal} from your left"
    return f"on your {side}" if side in ("left", "right") else "in the middle"


def resolve_answer(world: World, answer: str, candidates: list[str],
                   previous: list[str] = ()) -> list[str]:
    """The candidates an answer describes, read among the candidates only: a colour, a side or
    a superlative compared with the others ("the left one", "the leftmost", "the nearer one"),
    an ordinal ("the second one"), what it rests on ("the one on the red cube"), what it is
    nearest ("the one closest to the red cube"), or the others ("not that one, the other": not
    ``previous``, the answer taken before)."""
    tokens = [t for t in tag(tokenize(answer)) if t.how != "punctuation" or t.text == ","]
    words = [t.canonical for t in tokens]
    if not [w for w in words if w != ","]:
        return []
    pool = ordered(world, candidates)
    if "not" in words:
        return _not_this_but(world, tokens, pool, list(previous))
    if any(w in _BACKWARD for w in words) and previous and not set(words) & COLOR_WORDS:
        # "the other one": not the one taken before
        return [o for o in pool if o not in previous]
    words = [w for w in words if w != ","]
    surface = [t.word for t in tokens if t.text != ","]
    landmark = _answer_landmark(world, words, surface, candidates)
    if landmark is not None:
        head, kind, marks = landmark
        pool = _colored(world, pool, head)
        if not marks:
            return []
        if kind == "on":
            return [o for o in pool if world.rests_on(o) in marks]
        return _nearest_to(world, pool, marks[0], far=(kind == "far"))
    pool = _colored(world, pool, surface)
    relations = list(dict.fromkeys(_RELATION_OF[w] for w in words if w in _RELATION_OF))
    ordinals = [ORDINALS[w] for w in words if w in ORDINALS]
    if "last" in words and not ordinals:
        ordinals = [len(pool)]
    sides = [WORD_CLASS[w] for w in words if WORD_CLASS.get(w) in ("RIGHT", "NEAR", "FAR")]
    said_color = any(w in COLOR_WORDS for w in surface)
    if not (said_color or relations or ordinals):
        return [o for o in candidates if _names(world, o, candidates, words)]
    if ordinals and not relations:
        # "the second one": the question's order (left to right)
        return [pool[ordinals[0] - 1]] if 0 < ordinals[0] <= len(pool) else []
    for relation in relations:
        if len(pool) < 2:
            break
        # among the candidates, a side is the one farthest that way ("the one on your left"
        # of a cube in the middle and one on the right)
        relation = {"left": "leftmost", "right": "rightmost"}.get(relation, relation)
        if relation == "center":
            middle = [o for o in pool if holds(world, "center", o, pool)]
            pool = middle or [o for o in pool if holds(world, "innermost", o, pool)]
        elif relation in _ABSOLUTE_RELATIONS:
            pool = [o for o in pool if holds(world, relation, o, pool)]
        else:
            pool = extremes(world, relation, pool)
    if ordinals:
        pool = [o for o in pool if rank_of(world, o, pool, sides[0] if sides else "LEFT")
                == ordinals[0]]
    return pool


def _colored(world: World, pool: list[str], surface: list[str]) -> list[str]:
    colors = [w for w in surface if w in COLOR_WORDS]
    return [o for o in pool if world.color_of(o) in colors] if colors else pool


def _not_this_but(world: World, tokens, pool: list[str], previous: list[str]) -> list[str]:
    """"not that one, the other", "not the left one, the right one", "not the red one":
    the candidates the negated part does not describe, narrowed by what follows."""
    words = [t.canonical for t in tokens]
    start = words.index("not")
    end = next((k for k in range(start + 1, len(words)) if words[k] in (",", "but")),
               len(words))
    negated = " ".join(t.text for t in tokens[start + 1:end])
    rest = " ".join(t.text for t in tokens[end + 1:] if t.text not in (",", "but"))
    pointing = all(t.canonical in ("that", "this", "it", "one", "the") for t in
                   tokens[start + 1:end])
    if pointing:
        excluded = [o for o in previous if o in pool]
    else:
        excluded = resolve_answer(world, negated, pool, previous)
    if not excluded:
        return []
    left = [o for o in pool if o not in excluded]
    rest_words = [w for w in rest.split() if w not in ("the", "one", "other", "please")]
    if rest_words and left:
        return resolve_answer(world, rest, left)
    return left


def _answer_landmark(world: World, words: list[str], surface: list[str],
                     candidates: list[str]) -> tuple[list[str], str, list[str]] | None:
    """``(words before, "on" | "near" | "far", the objects it is measured from)`` of an answer
    that places the candidate by another object ("the one on the red cube", "the one closest
    to the red cube"); None for any other answer (and for "closest to you")."""
    for k, w in enumerate(words):
        if w in ("on", "onto", "atop", "upon") or w in _NEAR_WORDS or w in _FAR_WORDS:
            after_words = words[k + 1:]
            after = surface[k + 1:]
            if after_words[:2] == ["top", "of"]:
                after, after_words = after[2:], after_words[2:]
            colors = [x for x in after if x in COLOR_WORDS]
            bins = [x for x in after_words if x in BIN_NOUNS]
            if not colors and not bins:
                continue   # "on the left", "closest to you": a place, not an object
            kind = "on" if w in ("on", "onto", "atop", "upon") else \
                "far" if w in _FAR_WORDS else "near"
            marks = [o for o in world.ids if o not in candidates
                     and world.type_of(o) in (("bin",) if bins else ("cube",))
                     and (not colors or world.color_of(o) in colors)
                     and (not bins or not ({"left", "right"} & set(after_words))
                          or world.side_of(o) in after_words)]
            return surface[:k], kind, marks
    return None


def _nearest_to(world: World, pool: list[str], landmark: str, far: bool = False) -> list[str]:
    here = world.position(landmark)
    placed = [o for o in pool if world.position(o) is not None]
    if here is None or not placed:
        return []
    sign = -1.0 if far else 1.0

    def distance(o: str) -> float:
        x, y = world.position(o)
        return sign * ((x - here[0]) ** 2 + (y - here[1]) ** 2) ** 0.5

    best = min(distance(o) for o in placed)
    return [o for o in placed if distance(o) - best < _SAME_DISTANCE]


def _names(world: World, object_id: str, candidates: list[str], words: list[str]) -> bool:
    """Whether the answer repeats the words that tell this candidate apart."""
    distinct = _distinct(world, object_id, candidates).split()
    content = [w for w in distinct if w not in ("on", "your", "the", "to", "that", "is", "from")]
    return bool(content) and all(w in words for w in content)
