"""Prohibitions and selections: what not to do, taken out of the instruction as an
``Exclusion`` (a cube never picked up, a bin never dropped into, a hand never used), and what a
selection takes out of the pool a phrase is read in ("everything except the red cubes",
"whichever cube isn't red")."""

from __future__ import annotations

from common import tasks
from services.grounder.lexicon import COLOR_WORDS
from services.grounder.reading import (CLAUSE_BREAKS, DETERMINERS, HANDS, MOVE_VERBS, NOUNS,
                                       PREPOSITIONS, SENTENCE_ENDS, SIDES, Exclusion, ObjectsOf,
                                       Reading, clauses, is_verb, joined, kind_of, name_of,
                                       noun_phrases, np_end, np_with_place_end, sentences,
                                       split_kinds)
from services.grounder.symbols import World


def selections(words: list[str], world: World, objects_of: ObjectsOf,
                reading: Reading) -> list[str]:
    """"everything except X", "apart from X, all ...", "whichever cube isn't red", "the cube
    that is neither green nor red": X out of the pool the phrase is read in."""
    out: list[str] = []
    i = 0
    while i < len(words):
        w = words[i]
        two = tuple(words[i:i + 2])
        lead = 2 if two in (("apart", "from"), ("other", "than"), ("except", "for"),
                            ("aside", "from")) else 1 if w in ("except", "besides",
                                                                "excluding", "but") else 0
        if lead and (w != "but" or (out and out[-1] in ("cubes", "all", "everything"))):
            j = i + lead
            np = np_with_place_end(words, j)
            if np is not None and words[j] in ("one", "1") and words[j + 1:j + 2] and \
                    words[j + 1] in COLOR_WORDS:
                np = np_with_place_end(words, j + 1) or np   # "except one red cube"
            if np is not None:
                phrase = " ".join(words[i:np])
                excluded = _excepted(words[j:np], world, objects_of)
                if excluded is None:
                    # "except the one" with four cubes: which one is not known, so none is
                    # taken out, and the robot asks rather than leaving them all alone (once:
                    # "except one red cube" was asked about already, as a count)
                    if not reading.problems:
                        reading.problems.append(f"I'm not sure which cube you mean by "
                                                f"'{' '.join(words[j:np])}': say which one "
                                                f"to leave")
                    i = np
                    continue
                if excluded:
                    reading.exclusions.append(Exclusion(phrase=phrase, cubes=excluded))
                    reading.hidden += excluded
                    i = np
                    if i < len(words) and words[i] == "," and (not out or out[-1] == ","):
                        i += 1
                    continue
        if w in ("whichever", "whatever", "which", "that") and i + 1 < len(words):
            # "whichever cube isn't red", "the cube that is not red", "... neither green nor red"
            j = i + 1
            noun = None
            if w in ("whichever", "whatever") and words[j] in NOUNS:
                noun = words[j]
                j += 1
            if j + 1 < len(words) and words[j] in ("is", "are"):
                colors, k = _negated_colors(words, j + 1)
                if colors:
                    cubes = [c for c in world.cubes if world.color_of(c) in colors]
                    left = [c for c in world.cubes if c not in cubes]
                    reading.exclusions.append(Exclusion(phrase=" ".join(words[i:k]),
                                                        cubes=cubes))
                    head = noun_phrases(out[-6:])
                    if noun is None and w in ("that", "which") and len(left) == 1 and head \
                            and head[-1][1] == len(out[-6:]):
                        # "the block that is not blue": the one cube it can be
                        out = out[:len(out) - len(out[-6:]) + head[-1][0]] + \
                            name_of(world, left[0])
                    elif noun is not None and len(left) == 1:
                        out += name_of(world, left[0])   # the one cube it can be
                    elif noun is not None:
                        reading.hidden += cubes
                        out += ["the", noun]
                    else:
                        reading.hidden += cubes
                    i = k
                    continue
        out.append(w)
        i += 1
    return out


_PLACING = {"put", "place", "drop", "set", "lay", "stack"}
_MANY = {"all", "both", "every", "each", "two", "three", "four", "cubes", "blocks", "ones",
         "and", "or", "nor", "pieces", "bricks"}


def _excepted(phrase: list[str], world: World, objects_of: ObjectsOf) -> list[str] | None:
    """The cubes an "except ..." phrase takes out of the pool; None when it names one cube
    but fits several ("the one", "the blue one" with two blue cubes)."""
    head = phrase[:next((k for k, w in enumerate(phrase) if k and w in PREPOSITIONS | {
        "nearest", "closest", "next", "near", "by", "beside", "at"}), len(phrase))]
    if kind_of(head) == "bin":
        return []   # (a bin is not one of the cubes the pool holds)
    # "the one on the far right" among cubes is a cube, not the bin farther right
    said = [("cubes" if w == "ones" else "cube") if w in ("one", "ones") and k < len(head)
            else w for k, w in enumerate(phrase)]
    cubes, _ = split_kinds(objects_of(said), world)
    if len(cubes) > 1 and not _MANY & set(phrase):
        return None
    return cubes


def _np_ends(words: list[str], j: int, world: World, objects_of: ObjectsOf) -> list[int]:
    """Where the noun phrase at ``j`` may end, longest first: with what says where the cube is
    ("the red cube in the middle") when that names a cube, and without (when it names none,
    "the blue cube on the left" with two there, everything the cube may be is meant)."""
    np = np_end(words, j)
    if np is None:
        return []
    whole = np_with_place_end(words, j)
    if whole is not None and whole != np and _targets(words[j:whole], world, objects_of)[0]:
        return [whole, np]
    return [np]


def _targets(phrase: list[str], world: World, objects_of: ObjectsOf
             ) -> tuple[list[str], list[str]]:
    """The cubes and bins a prohibition's noun phrase may mean: "don't touch any cube", "... a
    red cube" are every cube it may be, not the one "a cube" would name."""
    return split_kinds(objects_of(["every" if w in ("any", "a", "an") else w for w in phrase]),
                       world)


def _negated_colors(words: list[str], j: int) -> tuple[list[str], int]:
    """The colours of "not red" / "neither green nor red" at ``j``, and where they end."""
    if j < len(words) and words[j] == "not" and j + 1 < len(words) \
            and words[j + 1] in COLOR_WORDS:
        return [words[j + 1]], j + 2
    if j < len(words) and words[j] == "neither":
        colors, k = [], j + 1
        while k < len(words) and (words[k] in COLOR_WORDS or words[k] in ("nor", "or", ",")):
            if words[k] in COLOR_WORDS:
                colors.append(words[k])
            k += 1
        return colors, k
    return [], j


def prohibitions(words: list[str], world: World, objects_of: ObjectsOf,
                  reading: Reading) -> list[str]:
    out_sentences = []
    pending_pronoun: list[str] | None = None
    for sentence in sentences(words):
        kept: list[str] = []
        for a, b in clauses(sentence):
            clause = sentence[a:b]
            lead = clause[:1] if clause and clause[0] in (",", ";", ":", "and", "but",
                                                          "then") else []
            body = clause[len(lead):]
            while len(body) > 1 and body[0] in ("but", "only", "simply", "just") and (
                    body[0] == "but" or is_verb(body[1])):
                body = body[1:]   # "..., but not the right one", "only put ..."
            found = _prohibition(body, world, objects_of)
            if found is None:
                found = _not_that(body, kept, world, objects_of, reading.problems)
                if found is not None and found[0].cubes and (_pool_said(kept) or found[1]):
                    # "put the cubes in the left bin, but not the blue one", "the blue cubes
                    # ..., but not the one closest to you": out of the pool
                    reading.hidden += found[0].cubes
                if found is not None:
                    found = (found[0], None, found[2])
            if found is None:
                if pending_pronoun is not None and any(w not in CLAUSE_BREAKS for w in body):
                    body = _it_is(body, pending_pronoun)
                    pending_pronoun = None
                kept += (lead if kept else []) + body
                continue
            exclusion, subject, remainder = found
            if subject and not (exclusion.cubes or exclusion.bins or exclusion.onto or
                                exclusion.hand):
                # "don't touch the yellow cube" with none here: asked, not taken as nothing
                reading.problems.append(f"I don't see {' '.join(subject)} here "
                                        f"(you said '{exclusion.phrase}')")
            if any(w in ("else", "other", "others", "rest") for w in body):
                # "... and don't touch anything else": all but what the instruction names
                named = _named_elsewhere(words, body, objects_of)
                exclusion.cubes = [c for c in exclusion.cubes if c not in named]
            reading.exclusions.append(exclusion)
            if subject:
                pending_pronoun = subject
            if remainder:
                if subject and ("it" in remainder or "them" in remainder):
                    # "the blue cube stays where it is and it goes in the left bin": the "it"
                    # of the rest is the blue cube
                    remainder = _it_is(remainder, subject)
                    pending_pronoun = None
                kept += (lead if kept else []) + remainder
        kept = _tidy_clause(kept)
        if kept and any(w in ("other", "others") for w in kept) and reading.exclusions:
            # "don't touch the red cube in the middle and put the other red cubes in the left
            # bin": the others are the ones left when the one not touched is out of the pool
            reading.hidden += [c for e in reading.exclusions for c in e.cubes
                               if c not in reading.hidden]
        if kept:
            out_sentences.append(kept + ([] if kept[-1] in SENTENCE_ENDS else ["."]))
    return joined(out_sentences)


def _it_is(words: list[str], subject: list[str]) -> list[str]:
    """``words`` with each "it" said as ``subject`` (the cube the prohibition named), and each
    "them" when it names several ("don't put the red cubes in the left bin, put them in the
    right bin": the clause said not to do is gone, and "them" with it)."""
    plural = bool(_MANY & set(subject)) or (subject[-1:] and subject[-1].endswith("s"))
    said = {"it", "them"} if plural else {"it"}
    return [w for v in words for w in (subject if v in said else [v])]


def _named_elsewhere(words: list[str], body: list[str], objects_of: ObjectsOf) -> set[str]:
    """The objects the noun phrases of ``words`` outside the clause ``body`` name."""
    at = next((i for i in range(len(words)) if words[i:i + len(body)] == body), None)
    others = words[:at] + ["."] + words[at + len(body):] if at is not None else words
    return {o for a, b in noun_phrases(others) for o in objects_of(others[a:b])}


def _tidy_clause(words: list[str]) -> list[str]:
    while words and words[0] in (",", ";", ":", "and", "but", "then", "just"):
        words = words[1:]
    while words and words[-1] in (",", ";", ":", "and", "but"):
        words = words[:-1]
    if words and all(w in SENTENCE_ENDS or w in ("please", "just", "ok", "okay")
                     for w in words):
        return []
    return words


def _prohibition(body: list[str], world: World, objects_of: ObjectsOf
                 ) -> tuple[Exclusion, list[str] | None, list[str]] | None:
    """``(exclusion, subject, remainder)`` when the clause says what not to do; ``subject`` is
    the noun phrase a following "it" means; ``remainder`` what the clause says to do besides."""
    words = [w for w in body if w not in ("please", "just", "also")]
    phrase = " ".join(w for w in body if w not in (",", "."))
    if not words:
        return None
    # a hand: "keep your right hand still", "don't use your left arm", "only use your left hand"
    hand = _hand_kept_still(words)
    if hand is not None and "only" in words:
        # "use only your right hand to put ...": the other hand excluded, the rest done
        return Exclusion(phrase=phrase, hand=hand), None, [w for w in words if w != "only"]
    if hand is not None:
        still = next((k for k, w in enumerate(words) if w in _STILL), None)
        rest = words[still + 1:] if still is not None else []
        while rest and rest[0] in ("while", "as", "when", "and", "you", "then", ","):
            rest = rest[1:]   # "hold your left arm still while you put ..."
        said = words[:still + 1] if still is not None else words
        return Exclusion(phrase=" ".join(said), hand=hand), None, rest
    start = 0
    while start < len(words) and words[start] in ("so", "now", "ok", "okay", "and", "but"):
        start += 1
    words = words[start:]
    neg = None
    if words[:2] == ["do", "nothing"]:
        return Exclusion(phrase=phrase, cubes=list(world.cubes)), None, words[2:]
    if words[:1] and words[0] in MOVE_VERBS and words[1:2] == ["nothing"]:
        # "put nothing in the left bin": no bin said, no cube moved
        place = next((k + 1 for k, w in enumerate(words) if w in PREPOSITIONS), None)
        end = np_end(words, place) if place is not None else None
        found = _place_excluded(words[place:end], phrase, world, objects_of) if end else None
        return (found or Exclusion(phrase=phrase, cubes=list(world.cubes))), None, []
    if words[:2] in (["do", "not"], ["does", "not"]) or words[:1] == ["never"]:
        neg = 2 if words[0] in ("do", "does") else 1
        rest = words[neg:]
        while rest and rest[0] in ("ever", "even", "please"):
            rest = rest[1:]
        if rest[:1] == ["move"] and rest[1:3] in (["any", "of"], ["anything"]) or \
                rest[:2] in (["touch", "anything"], ["move", "anything"], ["do", "anything"]):
            return Exclusion(phrase=phrase, cubes=list(world.cubes)), None, []
        if rest and rest[0] in MOVE_VERBS or rest[:2] == ["pick", "up"]:
            verb_end = 1
            while verb_end < len(rest) and rest[verb_end] in ("up", "down", "away", "with"):
                verb_end += 1
            if rest[0] == "use":
                side = next((w for w in rest if w in SIDES), None)
                if side is not None and any(w in HANDS for w in rest):
                    return Exclusion(phrase=phrase, hand=side), None, []
            if rest[verb_end:verb_end + 2] in (["anything", "in"], ["anything", "into"],
                                               ["anything", "on"], ["anything", "onto"]):
                # "don't put anything in the right bin": that bin, for every cube ("... on
                # the red cube": nothing on it)
                place_np = np_end(rest, verb_end + 2)
                found = _place_excluded(rest[verb_end + 2:place_np], phrase, world,
                                        objects_of) if place_np is not None else None
                if found is not None:
                    return found, None, rest[place_np:]
            # "don't touch the red cube in the middle": what says where it is is the cube's
            # ("don't put the blue cubes on the left": where they would go)
            ends = [np_end(rest, verb_end)] if rest[0] in _PLACING else \
                _np_ends(rest, verb_end, world, objects_of)
            if not ends or ends[0] is None:
                return None
            np = ends[0]
            target = rest[verb_end:np]
            cubes, bins = _targets(target, world, objects_of)
            after = rest[np:]
            if bins and not cubes:
                return Exclusion(phrase=phrase, bins=bins), None, []
            if after and after[0] in ("in", "into", "on", "onto") and cubes:
                # "don't put the red cube in the right bin": that bin, for every cube here;
                # "don't put the blue cube on the red cube": nothing on the red cube
                place_np = np_end(after, 1)
                if place_np is not None:
                    found = _place_excluded(after[1:place_np], phrase, world, objects_of)
                    if found is not None:
                        return found, target, []
            return Exclusion(phrase=phrase, cubes=cubes), target, []
        return None
    if words[:1] == ["without"] and len(words) > 1 and words[1] in MOVE_VERBS | {
            "moving", "touching", "disturbing", "using", "picking", "lifting"}:
        rest = words[2:]
        if rest[:1] == ["up"]:
            rest = rest[1:]
        hand = _hand_said(rest) if words[1] == "using" else None
        if hand is not None:   # "without using your left hand"
            return Exclusion(phrase=phrase, hand=hand[0]), None, rest[hand[1]:]
        np = np_end(rest, 0)
        if np is None:
            return None
        if words[1] == "using":
            side = next((w for w in rest[:np] if w in SIDES), None)
            if side is not None:
                return Exclusion(phrase=phrase, hand=side), None, rest[np:]
        cubes, _ = split_kinds(objects_of(rest[:np]), world)
        return Exclusion(phrase=phrase, cubes=cubes), rest[:np], rest[np:]
    if words[:1] == ["not"] and words[1:2] in (["with"], ["using"], ["by"]):
        hand = _hand_said(words[2:])
        if hand is not None:   # "..., not with your left hand"
            return Exclusion(phrase=phrase, hand=hand[0]), None, words[2 + hand[1]:]
    if words[:2] == ["hands", "off"] or words[:1] in (["ignore"], ["avoid"]) or \
            words[:2] in (["stay", "away"], ["keep", "away"]):
        skip = 2 if words[0] in ("hands", "stay", "keep") else 1
        if words[skip:skip + 1] == ["from"]:
            skip += 1
        ends = _np_ends(words, skip, world, objects_of)
        if not ends:
            return None
        np = ends[0]
        cubes, bins = split_kinds(objects_of(words[skip:np]), world)
        return Exclusion(phrase=phrase, cubes=cubes, bins=bins), words[skip:np], words[np:]
    if words[:1] == ["keep"]:
        # "keep the red cube where it is and ...": as "leave" ("keep X out of the left bin" is
        # a bin kept clear, below)
        for np in _np_ends(words, 1, world, objects_of):
            tail = words[np:]
            for still in _KEPT:
                if tail[:len(still)] == still:
                    cubes, bins = split_kinds(objects_of(words[1:np]), world)
                    rest = tail[len(still):]
                    while rest and rest[0] in ("and", ",", "then"):
                        rest = rest[1:]
                    return Exclusion(phrase=phrase, cubes=cubes, bins=bins), words[1:np], rest
    if words[:1] == ["leave"]:
        for np in _np_ends(words, 1, world, objects_of):
            tail = words[np:]
            for still in (["alone"], ["where", "it", "is"], ["where", "they", "are"],
                          ["as", "it", "is"], ["as", "they", "are"], ["in", "place"],
                          ["be"], ["untouched"], ["there"], ["on", "the", "table"], []):
                # (a bare "leave the blue one", the clause ending there: leave it alone)
                if tail[:len(still)] == still and (still or not tail or tail[0] in (
                        ".", ",", ";", "!", "and", "but", "then")):
                    cubes, bins = split_kinds(objects_of(words[1:np]), world)
                    return Exclusion(phrase=phrase, cubes=cubes, bins=bins), words[1:np], \
                        tail[len(still):]
        return None
    kept_clear = _bin_kept_clear(words, phrase, world, objects_of)
    if kept_clear is not None:
        return kept_clear
    # "X stays put", "X should stay where it is", "X should not go in the right bin"
    for np in _np_ends(words, 0, world, objects_of):
        if np >= len(words):
            continue
        subject, tail = words[:np], words[np:]
        modal = 1 if tail[0] in ("should", "must", "will", "shall", "can") else 0
        verb = tail[modal:]
        if verb[:1] in (["stay"], ["stays"], ["remain"], ["remains"]) and (
                verb[1:2] in (["put"], ["where"], ["still"], ["there"], ["in"], ["as"])
                or len(verb) == 1 or verb[1] in _STAY_ENDS):
            cubes, bins = split_kinds(objects_of(subject), world)
            # "the blue cubes stay put and the red cubes go in the left bin": the rest is done
            rest = _after_staying(verb[1:])
            said = words[:len(words) - len(rest)]
            while rest and said and said[-1] in _STAY_ENDS:
                said = said[:-1]
            return Exclusion(phrase=" ".join(w for w in said if w not in (",", ".")),
                             cubes=cubes, bins=bins), subject, rest
        if verb[:1] == ["not"] or (modal == 0 and verb[:2] in (["do", "not"], ["does", "not"])):
            rest = verb[1:] if verb[0] == "not" else verb[2:]
            if rest[:1] in (["go"], ["be"], ["end"]) and len(rest) > 1:
                k = 1 + (rest[1:2] == ["up"])
                if rest[k:k + 1] and rest[k] in PREPOSITIONS:
                    place_np = np_end(rest, k + 1)
                    if place_np is not None:
                        found = _place_excluded(rest[k + 1:place_np], phrase, world,
                                                objects_of)
                        if found is not None:
                            return found, subject, []
    return None


def _place_excluded(place: list[str], phrase: str, world: World, objects_of: ObjectsOf
                    ) -> Exclusion | None:
    """The exclusion of a place a cube must not be put: the bins ``place`` names, or where
    cubes are stacked the cubes it names (nothing is stacked on them); None if it names
    neither, or both (on a sorting table "... on the red cube" is asked about)."""
    cubes, bins = split_kinds(objects_of(place), world)
    if bins and not cubes:
        return Exclusion(phrase=phrase, bins=bins)
    if cubes and not bins and tasks.get(world.task).releases_onto("cube"):
        return Exclusion(phrase=phrase, onto=cubes)
    return None


# How "keep X ..." says X stays: "where it is", "in place", "still".
_KEPT = (["where", "it", "is"], ["where", "they", "are"], ["in", "place"], ["still"],
         ["as", "it", "is"], ["as", "they", "are"], ["there"])

# What may stand between "nothing" / "no red cubes" and the bin: "nothing goes in the left bin".
_GOING = (["goes"], ["go"], ["should", "go"], ["may", "go"], ["can", "go"], ["is", "to", "go"],
          ["are", "to", "go"], ["must", "go"], [])
# What says a bin is not to be used: "the left bin is off limits".
_OFF_LIMITS = (["is", "off", "limits"], ["'s", "off", "limits"], ["is", "out", "of", "bounds"],
               ["is", "off-limits"],
               ["is", "not", "to", "be", "used"])


def _bin_kept_clear(words: list[str], phrase: str, world: World, objects_of: ObjectsOf
                    ) -> tuple[Exclusion, list[str] | None, list[str]] | None:
    """A bin kept clear: "no red cubes in the left bin", "nothing goes into the right bin",
    "keep the blue cubes out of the left bin", "the left bin is off limits". Every cube is kept
    out of that bin (the exclusion is the bin's); the cubes said are the subject a "them" or
    "it" after it means ("no red cubes in the left bin, put them in the right bin")."""
    subject: list[str] | None = None
    k = None
    if words[:1] == ["nothing"]:
        k = 1
    elif words[:1] == ["no"] and len(words) > 2 and words[1] not in DETERMINERS | {
            ",", "wait", "not", "no", "i", "you", "it", "that", "this"}:
        np = np_end(words, 1)
        if np is not None and kind_of(words[1:np]) == "cube":
            subject, k = ["the"] + words[1:np], np
    elif words[:1] == ["keep"]:
        np = np_end(words, 1)
        if np is not None and kind_of(words[1:np]) == "cube" and words[np:np + 2] == [
                "out", "of"]:
            subject, k = words[1:np], np + 1   # (the "of" read as "in" below)
    if k is not None:
        going = next((g for g in _GOING if words[k:k + len(g)] == g), [])
        k += len(going)
        if k < len(words) and words[k] in ("in", "into", "inside", "of", "on", "onto"):
            place_np = np_end(words, k + 1)
            found = _place_excluded(words[k + 1:place_np], phrase, world, objects_of) \
                if place_np is not None else None
            if found is not None:   # ("nothing goes on the red cube": nothing on it)
                return found, subject, words[place_np:]
        return None
    np = np_end(words, 0)
    if np is not None and kind_of(words[:np]) == "bin":
        limits = next((o for o in _OFF_LIMITS if words[np:np + len(o)] == o), None)
        if limits is not None:
            cubes, places = split_kinds(objects_of(words[:np]), world)
            if places and not cubes:
                return Exclusion(phrase=phrase, bins=places), None, words[np + len(limits):]
    return None


# What may end "X stays ..." before the clause goes on: "... and", "..., then".
_STAY_ENDS = ("and", ",", ";", "but", "then", "while")
# How "X stays" is said to the end: "put", "where it is", "in place", "as they are", ...
_STAYING = (["put"], ["still"], ["there"], ["in", "place"], ["where", "it", "is"],
            ["where", "they", "are"], ["as", "it", "is"], ["as", "they", "are"],
            ["where", "it", "stands"], ["where", "they", "stand"], [])


def _after_staying(tail: list[str]) -> list[str]:
    """What a clause "X stays put ..." says to do after it ("and the red cubes go in the left
    bin"); nothing when it says nothing more, or goes on in words not known to end it."""
    for staying in _STAYING:
        if tail[:len(staying)] == staying:
            rest = tail[len(staying):]
            if rest[:1] and rest[0] in _STAY_ENDS:
                while rest and rest[0] in _STAY_ENDS:
                    rest = rest[1:]
                return rest
    return []


def _not_that(body: list[str], before: list[str], world: World, objects_of: ObjectsOf,
              problems: list[str]) -> tuple[Exclusion, list[str] | None, list[str]] | None:
    """"..., not the left one" after "in the right bin": the left bin is excluded; the noun
    "one" is the noun of the last noun phrase before it, or of the cubes moved when it says no
    side of a bin ("the blue cubes ..., but not the one closest to you"); with the cubes moved
    when they are several (the pool the excluded one is taken out of)."""
    if body[:1] != ["not"] or not before:
        return None
    target = [w for w in body[1:] if w != "."]
    said = " ".join(w for w in body if w != ".")
    side = next((w for w in target if w in SIDES), None)
    if [w for w in before if w != ","][-1:] and [w for w in before if w != ","][-1] in HANDS \
            and side is not None and target[-1] in ("one", "hand", "arm", side) \
            and len(target) <= 3:
        # "using your right hand, not the left one": the hand, not a bin on that side
        return Exclusion(phrase=said, hand=side), None, []
    if np_with_place_end(body, 1) != len(body) - (body[-1:] == ["."]):
        return None
    spans = noun_phrases(before)
    pool = None
    # the head: "the left one", "the one closest to you"
    k = next((i for i, w in enumerate(target) if w in ("one", "ones")), None)
    cube = None if k is None else "cube" if target[k] == "one" else "cubes"
    if k is not None and any(w in COLOR_WORDS for w in target[:k]):
        target = target[:k] + [cube] + target[k + 1:]   # a colour: a cube
    elif k is not None and spans:
        last = before[spans[-1][0]:spans[-1][1]]
        moved = [before[a:b] for a, b in spans if kind_of(before[a:b]) == "cube"]
        several = bool(moved) and any(w in _MANY for w in moved[0])
        bin_said = side is not None and kind_of(last) == "bin"
        if bin_said and several and target[k] == "one":
            # "put the red cubes in the right bin, not the one on the left": the left bin, or
            # the red cube on the left? (a wrong guess would move the cube)
            problems.append(f"I'm not sure what you mean by '{said}': the "
                            f"{side} bin, or one of {' '.join(moved[0])}? Tell me again in "
                            f"other words")
            return None
        if moved and (not bin_said or (several and target[k] == "ones")):
            # "put the blue cubes in the left bin but not the one closest to you": one of the
            # blue cubes, not a bin ("..., not the left one" after a bin is that bin)
            colors = [w for w in moved[0] if w in COLOR_WORDS]
            target = target[:k] + colors + [cube] + target[k + 1:]
            if several:
                pool = moved[0]
        else:
            noun = before[spans[-1][1] - 1]
            target = target[:k] + [noun if noun in NOUNS else "one"] + target[k + 1:]
    cubes, bins = split_kinds(objects_of(target), world)
    if not cubes and not bins:
        return None
    return Exclusion(phrase=said, cubes=cubes, bins=bins), pool, []


_STILL = ("still", "free", "idle", "empty", "down", "behind", "away")
_POOLS = (["the", "cubes"], ["all", "cubes"], ["all", "the", "cubes"], ["every", "cube"],
          ["everything"], ["them", "all"], ["all", "of", "them"], ["the", "blocks"],
          ["all", "the", "blocks"], ["all", "blocks"], ["each", "cube"])


def _pool_said(words: list[str]) -> bool:
    """Whether ``words`` speak of cubes as a pool ("the cubes", "everything") a "not the
    blue one" after them takes a cube out of."""
    return any(words[i:i + len(p)] == p for p in _POOLS for i in range(len(words)))


def _hand_said(words: list[str]) -> tuple[str, int] | None:
    """The side of "your left hand" / "the right arm" at the start of ``words``, and where
    that ends; None when they do not start with a hand."""
    k = 0
    while k < len(words) and words[k] in ("your", "the", "my", "its"):
        k += 1
    if k + 1 < len(words) and words[k] in SIDES and words[k + 1] in HANDS:
        return words[k], k + 2
    return None


def _hand_kept_still(words: list[str]) -> str | None:
    """The hand of "keep your right hand still / out of this / free", "don't use your left
    arm"; the other hand of "use only your left hand"."""
    side = next((w for w in words if w in SIDES), None)
    if side is None or not any(w in HANDS for w in words):
        return None
    if words[0] in ("keep", "hold") and any(w in _STILL for w in words):
        return side
    if words[:1] == ["only"] or words[1:2] == ["only"] or "only" in words[:4]:
        return "right" if side == "left" else "left"
    return None


