"""Arrangements said as a whole: towers in a given order, sorting rules by colour, stacks as
things ("the pile", "whatever is sitting on the red cube", "the lone cube"), "of the two red
cubes, the one ...", and "once that's done" — each spelled out as the plain steps it means."""

from __future__ import annotations

from common import tasks
from services.grounder.lexicon import BIN_NOUNS, COLOR_WORDS, CUBE_NOUNS
from services.grounder.reading import (PREPOSITIONS, SENTENCE_ENDS, SIDES, STACK_NOUNS, ObjectsOf,
                                       Reading, clauses, name_of, np_end, np_with_place_end,
                                       sentences)
from services.grounder.symbols import World


def stacks_of(world: World) -> list[list[str]]:
    """Each stack of two or more cubes, bottom first."""
    out = []
    for cube in world.cubes:
        if world.rests_on(cube) is None and world.has_on_top(cube):
            tower, top = [cube], cube
            while True:
                above = next((c for c in world.cubes if world.rests_on(c) == top), None)
                if above is None or above in tower:
                    break
                tower.append(above)
                top = above
            out.append(tower)
    return out


def stack_things(words: list[str], world: World, objects_of: ObjectsOf, reading: Reading
                  ) -> list[str]:
    """"the pile" as a place (its top cube) or as a thing (its cubes), "whatever is on X",
    "everything off X", "the lone cube", "add X to Y", "X should end up on Y"."""
    if not tasks.get(world.task).releases_onto("cube"):
        # no cube is put on another: there are no stacks to speak of, and "the tower" is none
        # of the cubes ("where did you park the car", heard "would you pick the tower")
        said = next((words[k - 1:k + 1] for k, w in enumerate(words[1:], 1)
                     if w in STACK_NOUNS and words[k - 1] in ("the", "that", "this", "your", "a")),
                    None)
        if said is not None:
            reading.problems.append(f"I see no {said[1]} on the table (you said "
                                    f"'{' '.join(said)}')")
        return words
    stacks = stacks_of(world)
    out: list[str] = []
    i = 0
    while i < len(words):
        w = words[i]
        if w in ("whatever", "what", "whichever") and i + 1 < len(words) and words[i + 1] in (
                "is", "sits", "rests", "lies"):
            j = i + 2
            while j < len(words) and words[j] in ("sitting", "resting", "lying", "stacked",
                                                  "placed", "now", "currently"):
                j += 1
            if j < len(words) and words[j] in ("on", "atop", "upon"):
                j += 2 if words[j + 1:j + 3] == ["top", "of"] else 0
                np = np_end(words, j + 1)
                below = objects_of(words[j + 1:np]) if np is not None else []
                above = [c for c in world.cubes if len(below) == 1
                         and world.rests_on(c) == below[0]]
                if len(above) == 1:
                    out += name_of(world, above[0])
                    i = np
                    continue
                if np is not None:
                    reading.problems.append(f"I see nothing on {' '.join(words[j + 1:np])}")
                    return words
        lead = 3 if words[i:i + 3] == ["all", "the", "cubes"] else \
            2 if words[i:i + 2] == ["all", "cubes"] else 0
        if lead and words[i + lead:i + lead + 1] in (["off"], ["from"]):
            # "take everything off the red cube" (read as "all cubes off ..."): the cubes on it,
            # top first (the question proposed to pick up the red cube itself)
            j = i + lead + 1 + (words[i + lead + 1:i + lead + 2] == ["of"])
            np = np_end(words, j)
            below = objects_of(words[j:np]) if np is not None else []
            if len(below) == 1:
                above, top = [], below[0]
                while (top := next((c for c in world.cubes if world.rests_on(c) == top),
                                   None)) is not None:
                    above.insert(0, top)
                if not above:
                    reading.problems.append(f"I see nothing on {' '.join(words[j:np])}")
                    return words
                if len(above) <= 2:
                    names = [w for c in above for w in ["and", *name_of(world, c)]][1:]
                    out += names
                    i = np
                    continue
        if w in ("lone", "single", "lonely", "solitary", "loose") and out and out[-1] == "the" \
                and i + 1 < len(words) and words[i + 1] in CUBE_NOUNS and stacks:
            alone = [c for c in world.cubes
                     if world.rests_on(c) is None and not world.has_on_top(c)]
            if len(alone) == 1:
                out = out[:-1] + name_of(world, alone[0])
                i += 2
                continue
        if w in STACK_NOUNS and out and out[-1] in ("the", "that", "this", "your"):
            if len(stacks) != 1:
                reading.problems.append("I see " + ("no stack" if not stacks else
                                                    f"{len(stacks)} stacks")
                                        + f" on the table (you said 'the {w}'): tell me which "
                                          f"cube you mean")
                return words
            tower = stacks[0]
            out.pop()
            place = len(out) >= 1 and out[-1] in ("on", "onto", "to", "atop", "of", "upon")
            if len(out) >= 3 and out[-3:] == ["the", "top", "of"]:
                out = out[:-3]
                place = True
                if not out or out[-1] not in ("on", "onto", "to", "atop"):
                    out.append("on")
            if place:
                if out[-1] == "to":
                    out[-1] = "on"
                out += name_of(world, tower[-1])
            else:
                names = [name_of(world, c) for c in reversed(tower)]
                for k, n in enumerate(names):
                    out += (["and"] if k else []) + n
            i += 1
            continue
        out.append(w)
        i += 1
    # "add X to Y": put X on Y ("X should end up on Y": _modal_go)
    result: list[str] = []
    for sentence in sentences(out):
        if sentence and sentence[0] == "add" and "on" in sentence:
            sentence = ["put"] + sentence[1:]
        result += sentence
    return [w for k, w in enumerate(result) if not (w == "over" and k + 1 < len(result)
                                                    and result[k + 1] in ("onto", "on", "to"))]


# "X should end up on Y", "X needs to go in Y", "X should be placed in Y", "X gets dropped
# into Y": put X on Y
_MODALS = (["should"], ["must"], ["will"], ["can"], ["could"], ["need", "to"], ["needs", "to"],
           ["have", "to"], ["has", "to"], ["are", "to"], ["is", "to"], ["ought", "to"],
           ["get"], ["gets"])
_PLACED = ("placed", "put", "dropped", "moved", "set", "stacked", "taken", "carried", "laid")
_BECOMING = (["end", "up"], ["go"], ["be"], ["sit"], ["end"], ["wind", "up"],
             *(["be", p] for p in _PLACED), *([p] for p in _PLACED))


# ---- partitives ------------------------------------------------------------------------------

def partitives(words: list[str]) -> list[str]:
    """"Of the two red cubes, take the one nearer to you": the one of those red cubes."""
    out = []
    for sentence in sentences(words):
        if sentence[:2] == ["of", "the"] and "," in sentence:
            comma = sentence.index(",")
            head = sentence[2:comma]
            colors = [w for w in head if w in COLOR_WORDS]
            rest = sentence[comma + 1:]
            if colors and "one" in rest:
                k = rest.index("one")
                rest = rest[:k] + [colors[0], "cube"] + rest[k + 1:]
                sentence = rest
        out += sentence
    return out


# ---- towers in order -------------------------------------------------------------------------

_BOTTOM = ({"base", "bottom", "foundation"},)
_TOP = ({"top"},)


def towers(words: list[str], world: World, reading: Reading) -> list[str]:
    """A tower said as its colours in order, bottom-up: the stacks that build it."""
    out = []
    for sentence in sentences(words):
        on = _stacked_on(sentence)
        if on is not None:
            above, base = on
            cubes = [[c for c in world.cubes if world.color_of(c) == color]
                     for color in [base, *above]]
            if all(len(of_color) == 1 for of_color in cubes):
                order = [of_color[0] for of_color in cubes]
                pairs = list(zip(order[1:], order))
                if len(above) > 1:
                    # which goes first on it is not said: asked, with the order said
                    return propose_stacks(words, world, reading, pairs)
                out += ["put"] + name_of(world, pairs[0][0]) + ["on"] + \
                    name_of(world, pairs[0][1]) + ["."]
                continue
        order = _chain(sentence) or _tower_order(sentence)
        if order is None:
            out += sentence
            continue
        missing = [c for c in dict.fromkeys(world.color_of(c) for c in world.cubes)
                   if c not in order]
        if missing and _all_said(sentence):
            # "stack the cubes with the blue one at the base and the red one on top": all of
            # them, so the one colour not said goes between; more than one, and which is not known
            if len(missing) > 1 or len(order) != 2:
                reading.problems.append(f"you said to stack all the cubes, but not where the "
                                        f"{' and '.join(missing)} go: tell me the order")
                reading.whole = True   # (what the grounding would make of the rest is moot)
                return words
            order = [order[0], *missing, order[1]]
        cubes = []
        for color in order:
            of_color = [c for c in world.cubes if world.color_of(c) == color]
            if len(of_color) != 1:
                reading.problems.append(f"I see {len(of_color) or 'no'} {color} cubes: tell me "
                                        f"which one goes in the tower")
                return words
            cubes.append(of_color[0])
        stacks = [(below, above) for below, above in zip(cubes, cubes[1:])
                  if world.rests_on(above) != below]   # (what stands already stays)
        if not stacks:
            return say_to_whole(reading, words, "That tower stands already.")
        for below, above in stacks:
            out += ["put"] + name_of(world, above) + ["on"] + name_of(world, below) + \
                [",", "then"]
        out = out[:-2] + ["."]
    return out


_ON = (["on", "top", "of"], ["onto"], ["on"], ["atop"])
_CUBE_WORDS = CUBE_NOUNS | {"one", "the"}


def _chain(sentence: list[str]) -> list[str] | None:
    """"red on top of blue on top of green", "the red cube on the blue cube on the green one":
    three or more colours each said on the next, as a tower bottom first; None when the sentence
    has no such chain. (Read as it was, the cube in the middle was lost, or the order turned.)"""
    for start, word in enumerate(sentence):
        if word not in COLOR_WORDS:
            continue
        chain, k = [word], start + 1
        while True:
            while k < len(sentence) and sentence[k] in _CUBE_WORDS:
                k += 1
            on = next((len(p) for p in _ON if sentence[k:k + len(p)] == p), 0)
            j = k + on
            while on and j < len(sentence) and sentence[j] == "the":
                j += 1
            if not on or j >= len(sentence) or sentence[j] not in COLOR_WORDS:
                break
            chain.append(sentence[j])
            k = j + 1
        if len(chain) >= 3 and len(set(chain)) == len(chain):
            return chain[::-1]
    return None


def _stacked_on(sentence: list[str]) -> tuple[list[str], str] | None:
    """"pick up the red cube and the green cube and stack them on the blue cube": the colours
    said before "them" and the colour of the cube they go on; None when the sentence is not
    that. (Read as a tower of its colours in order, the blue cube went on top.)"""
    at = next((i for i in range(len(sentence) - 1) if sentence[i] in ("stack", "pile", "put",
                                                                       "place", "set")
               and sentence[i + 1] == "them"), None)
    if at is None:
        return None
    k = at + 2
    if sentence[k:k + 1] in (["up"], ["all"]):
        k += 1
    if sentence[k:k + 3] == ["on", "top", "of"]:
        k += 3
    elif sentence[k:k + 1] in (["on"], ["onto"]):
        k += 1
    else:
        return None
    if sentence[k:k + 1] == ["the"]:
        k += 1
    if k >= len(sentence) or sentence[k] not in COLOR_WORDS:
        return None
    before = list(dict.fromkeys(w for w in sentence[:at] if w in COLOR_WORDS))
    if not before or sentence[k] in before:
        return None
    return before, sentence[k]


def _tower_order(sentence: list[str]) -> list[str] | None:
    """The colours of a tower sentence bottom-up, or None when it is not one."""
    # "stack the cubes with the blue one at the base and the red one on top"
    all_in_order = "stack" in sentence and _all_said(sentence) and \
        any(w in _BOTTOM[0] | _TOP[0] for w in sentence)
    said_tower = any(w in ("tower", "pile", "build") for w in sentence) or \
        any(sentence[i:i + 2] in (["stack", "them"], ["pile", "them"], ["a", "stack"])
            for i in range(len(sentence))) or all_in_order
    colors = [(i, w) for i, w in enumerate(sentence) if w in COLOR_WORDS]
    if not said_tower or len({c for _, c in colors}) < (1 if all_in_order else 2):
        return None
    role: dict[str, int] = {}     # colour -> 0 bottom, 1 in between, 2 top; first said first
    for k, (i, color) in enumerate(colors):
        end = colors[k + 1][0] if k + 1 < len(colors) else len(sentence)
        start = colors[k - 1][0] + 1 if k else 0
        after = sentence[i + 1:end][:6]
        before = sentence[start:i]
        # "blue at the base", "with red on the bottom", "the bottom is blue", "first blue"
        said_is = before[-1:] == ["is"]
        if any(w in _BOTTOM[0] for w in after) or "first" in before[-2:] or (
                said_is and any(w in _BOTTOM[0] for w in before[-3:])):
            found = 0
        elif any(w in _TOP[0] for w in after) or "last" in before[-2:] \
                or "finally" in before[-2:] or (said_is and any(w in _TOP[0]
                                                                for w in before[-3:])):
            found = 2
        else:
            found = 1
        role[color] = found if role.get(color, 1) == 1 else role[color]
    if len(role) == 1 and 0 in role.values():
        return None   # "stack all the cubes, red at the bottom": whole_tower proposes the rest
    return sorted(role, key=lambda c: role[c])   # (stable: in the order first said)


ALL_CUBES = (["all", "the", "cubes"], ["all", "cubes"], ["all", "the", "blocks"],
             ["all", "blocks"], ["the", "cubes"], ["the", "blocks"], ["every", "cube"],
             ["every", "block"], ["them", "all"], ["all", "of", "them"], ["everything"],
             ["all", "three"], ["all", "three", "cubes"], ["the", "three", "cubes"],
             ["the", "bricks"])


def _all_said(sentence: list[str]) -> bool:
    """Whether the sentence is about all the cubes ("stack the cubes", "all of them")."""
    return any(sentence[i:i + len(p)] == p for p in ALL_CUBES for i in range(len(sentence)))


def propose_stacks(words: list[str], world: World, reading: Reading,
                   pairs: list[tuple[str, str]]) -> list[str]:
    """The stacks ``(above, below)`` proposed, and the question that asks them; none when one
    would put a cube where the user said not to ("don't put the blue cube on the red cube.
    Stack them all.")."""
    said_not = next((e.phrase for e in reading.exclusions
                     for _, below in pairs if below in e.onto), None)
    if said_not is not None:
        return say_to_whole(reading, words, f"I'm not sure in which order to stack them, and "
                                            f"you said {said_not!r}: tell me which cube goes "
                                            f"on which")
    reading.proposal = ", then ".join(
        f"put {' '.join(name_of(world, above))} on {' '.join(name_of(world, below))}"
        for above, below in pairs)
    reading.proposed = pairs
    return say_to_whole(reading, words, f"I'm not sure in which order to stack them. Should I "
                                        f"{reading.proposal}?")


def say_to_whole(reading: Reading, words: list[str], problem: str) -> list[str]:
    """What the robot says to the whole instruction (what grounding finds in it is not added)."""
    reading.problems.append(problem)
    reading.whole = True
    return words


# ---- sorting rules ---------------------------------------------------------------------------

# "the rest": the phrases, longest first (remainders.py reads them outside a sorting rule)
REMAINDER = (["whatever", "is", "left", "over"], ["whatever", "is", "left"],
             ["whatever", "remains"], ["all", "the", "rest"], ["all", "the", "others"],
             ["the", "rest"], ["everything", "else"], ["all", "cubes", "else"],
             ["anything", "else"], ["the", "others"], ["the", "other", "ones"],
             ["the", "remaining", "ones"], ["the", "remaining", "cubes"])


def sorting_rules(words: list[str], world: World, reading: Reading) -> list[str]:
    """Rules that say where each colour goes: every cube of the colour, to that bin; "the rest"
    is every colour no rule of the instruction names."""
    parts = sentences(words)
    rules_of = [_rules_of(sentence) for sentence in parts]
    present = list(dict.fromkeys(world.color_of(c) for c in world.cubes))
    said = [c for rules in rules_of if rules for c, _ in rules if c is not None]
    out = []
    for sentence, rules in zip(parts, rules_of):
        if rules is None and _into_both_bins(sentence):
            # "put the cubes in the bins": which goes in which is not said
            reading.problems.append("Which bin should each cube go in? Say, for example, "
                                    "'the red cubes in the left bin'")
            reading.whole = True
            return words
        if rules is None and not said and _by_colour(sentence):
            return _proposed_by_colour(words, world, reading)
        if rules is None and not said and _sort_unsaid(sentence):
            # "sort the cubes": by colour, the one way the robot knows, asked first
            return _proposed_by_colour(words, world, reading, "I'm not sure how to sort them.")
        if rules is None:
            out += sentence
            continue
        for color, side in rules:
            colors = [color] if color is not None else [c for c in present if c not in said]
            for c in colors:
                if c in present:
                    out += ["put", "all", "the", c, "cubes", "in", "the", side, "bin", "."]
    return out


def _into_both_bins(sentence: list[str]) -> bool:
    """"... in the bins", "into both bins", "in the two containers", "a red cube in each bin",
    "in different bins", "the red cubes in the left bin and the right bin": no one bin said
    for each cube."""
    return _between_the_bins(sentence) or any(
        sentence[k] in ("in", "into") and sentence[k + 1:k + 2] and (
            sentence[k + 1] in _SEVERAL and
            next((w for w in sentence[k + 1:k + 4] if w not in _SEVERAL), "") in _BINS or
            sentence[k + 1] in ("each", "every") and
            next((w for w in sentence[k + 2:k + 5] if w not in ("one", "of", "the")), "")
            in _BINS | BIN_NOUNS) for k in range(len(sentence)))


def _between_the_bins(sentence: list[str]) -> bool:
    """Cubes said as many ("the red cubes", "them") put "in the left bin and the right bin"
    ("in the left and right bins"): which goes where is not said (one was put in each, the
    order guessed). Two cubes said one by one ("the red cube and the blue cube in the left
    and right bins") go in the order said."""
    for k, w in enumerate(sentence):
        if w not in ("in", "into"):
            continue
        place = [v for v in sentence[k + 1:k + 9] if v not in ("the", "both")]
        sides = {"left", "right"}
        if len(place) >= 4 and place[0] in sides and place[2] in sides and \
                place[0] != place[2] and place[1] == "and" and place[3] in _BINS | BIN_NOUNS or \
                len(place) >= 5 and place[0] in sides and place[3] in sides and \
                place[0] != place[3] and place[1] in BIN_NOUNS and place[2] == "and" and \
                place[4] in BIN_NOUNS:
            before = sentence[:k]
            many = [v for v in before if v in _MANY]
            named = sum(1 for v in before if v in CUBE_NOUNS)
            return bool(many) and named == 0
    return False


_MANY = frozenset({"cubes", "blocks", "ones", "them", "bricks", "pieces", "everything"})
_BINS = frozenset({"bins", "baskets", "containers", "buckets", "trays", "crates"})
_SEVERAL = ("the", "both", "two", "different", "separate", "their", "own")


def _sort_unsaid(sentence: list[str]) -> bool:
    """"sort the cubes", "sort them": how is not said (no colour, no bin, no rule)."""
    return "sort" in sentence and not any(
        w in COLOR_WORDS or w in BIN_NOUNS or w in _BINS or w in ("color", "colors", "in",
                                                                 "into", "by")
        for w in sentence)


def _by_colour(sentence: list[str]) -> bool:
    """"sort the cubes by colour", "put each cube in the bin of its colour": no colour said."""
    return any(w in ("color", "colors") for w in sentence) and \
        not any(w in COLOR_WORDS for w in sentence) and (
            "sort" in sentence or any(sentence[k:k + 2] in (["its", "color"], ["by", "color"],
                                                             ["their", "color"])
                                      for k in range(len(sentence))))


def _proposed_by_colour(words: list[str], world: World, reading: Reading,
                        lead: str = "The bins have no colour of their own.") -> list[str]:
    """The bins have no colour: with two colours and two bins, each colour to the bin on its
    side of the table (the one its cubes are nearer, on average), asked first; else asked."""
    colors = list(dict.fromkeys(world.color_of(c) for c in world.cubes))
    sides = {world.objects[b].side: b for b in world.bins}
    reading.whole = True   # (what the grounding would make of the rest is moot)
    if len(colors) != 2 or set(sides) != {"left", "right"}:
        reading.problems.append("The bins have no colour of their own: tell me which colour "
                                "goes in which bin (say, 'red cubes in the left bin')")
        return words

    def leftness(color: str) -> float:
        ys = [world.position(c)[1] for c in world.cubes
              if world.color_of(c) == color and world.position(c) is not None]
        return sum(ys) / len(ys) if ys else 0.0
    left, right = sorted(colors, key=leftness, reverse=True)   # (+y is the robot's left)
    reading.proposal = (f"put all the {left} cubes in the left bin, then put all the {right} "
                        f"cubes in the right bin")
    reading.problems.append(f"{lead} Should I {reading.proposal}?")
    return words


def _rules_of(sentence: list[str]) -> list[tuple[str | None, str]] | None:
    """``[(colour or None for the rest, side)]`` when the whole sentence is sorting rules."""
    words = [w for w in sentence if w not in ("please", "just")]
    if words[:1] == ["sort"]:
        colon = next((i for i, w in enumerate(words) if w in (",", ":")), None)
        if colon is None:
            return None
        words = words[colon + 1:]
    parts: list[list[str]] = [[]]
    for w in words:
        if w in (",", ";", ".", "and", "!", ":"):
            if parts[-1]:
                parts.append([])
        else:
            parts[-1].append(w)
    parts = [p for p in parts if p]
    if len(parts) < 1:
        return None
    rules = []
    for part in parts:
        rule = _rule(part)
        if rule is None:
            return None
        rules.append(rule)
    if not any(_ruly(p) for p in parts) and len(rules) < 2:
        return None
    return rules


def _ruly(part: list[str]) -> bool:
    """A word only a rule uses ("belongs", "gets", "anything")."""
    return any(w in ("belongs", "belong", "gets", "get", "anything", "everything", "whatever",
                     "goes", "receives", "takes") for w in part)


def _rule(part: list[str]) -> tuple[str | None, str] | None:
    side = next((w for w in part if w in SIDES), None)
    if side is None:
        return None
    for rest in REMAINDER:
        if any(part[k:k + len(rest)] == rest for k in range(len(part))):
            after = part[part.index(rest[-1]) + 1:]   # "whatever is left over into the left bin"
            side = next((w for w in after if w in SIDES), side)
            return None, side
    colors = [w for w in part if w in COLOR_WORDS]
    if len(colors) != 1:
        return None
    allowed = COLOR_WORDS | SIDES | {"the", "all", "any", "anything", "everything", "cube",
                                      "cubes", "ones", "one", "block", "blocks", "belongs",
                                      "belong", "goes", "go", "to", "into", "in", "on", "bin",
                                      "side", "gets", "get", "takes", "receives", "is", "for",
                                      "should", "must", "can", "box", "basket", "that",
                                      "are", "cube", "pieces", "piece", "every"}
    if any(w not in allowed for w in part):
        return None
    return colors[0], side


# ---- "once that's done" ---------------------------------------------------------------------

def after_done(words: list[str]) -> list[str]:
    """"once that is done, ..." and "when you are done, ...": then; "once you have dropped X in
    Y, ...": drop X in Y, then ...; "X can go in Y": put X in Y."""
    out: list[str] = []
    i = 0
    while i < len(words):
        seq = words[i:i + 4]
        if seq[:1] in (["once"], ["when"], ["after"]) and seq[1:4] in (
                ["that", "is", "done"], ["it", "is", "done"], ["you", "are", "done"]):
            out.append("then")
            i += 4
            continue
        if seq[:1] in (["once"], ["after"], ["when"]) and seq[1:3] == ["you", "have"] and \
                (not out or out[-1] in SENTENCE_ENDS) and "," in words[i:]:
            comma = words.index(",", i)
            out += words[i + 3:comma] + [",", "then"]
            i = comma + 1
            continue
        out.append(words[i])
        i += 1
    return _modal_go(out)


def _modal_go(words: list[str]) -> list[str]:
    """"the blue cube can go in the right bin", "X should end up on Y", "X needs to be placed
    in Y", "X gets dropped into Y": put it there."""
    out: list[str] = []
    for sentence in sentences(words):
        for a, b in reversed(clauses(sentence)):
            clause = sentence[a:b]
            lead = 1 if clause and clause[0] in (",", ";", ":", "and", "but", "then") else 0
            while lead < len(clause) and clause[lead] == "then":
                lead += 1
            # (the subject with where it is: "the red cube closest to you must be moved ...")
            ends = [e for e in (np_with_place_end(clause, lead), np_end(clause, lead))
                    if e is not None]
            np, modal = next(((e, m) for e in ends for m in _MODALS
                              if clause[e:e + len(m)] == m), (None, None))
            if modal is None:
                continue
            rest = clause[np + len(modal):]
            verb = next((v for v in _BECOMING if rest[:len(v)] == v
                         and rest[len(v):len(v) + 1] and rest[len(v)] in PREPOSITIONS), None)
            if verb is not None:
                clause = clause[:lead] + ["put"] + clause[lead:np] + rest[len(verb):]
                sentence = sentence[:a] + clause + sentence[b:]
        out += sentence
    return out
