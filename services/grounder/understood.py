"""Act only on what was understood.

After the grammar and the model have read the positive instruction (``meaning.read`` took out
what not to do), the steps are kept only when nothing the robot did not understand could change
them:

- an excluded cube is never picked up, an excluded bin never dropped into, an excluded hand
  never used (the steps are planned with the other hand); a step that would is not taken, and
  the robot says why;
- a word it does not know, or a "not" / "except" / correction it could not read, makes it ask
  "I don't know what 'mean' means here. Should I put the red cube in the left bin?" instead of
  going by the rest (proposed only when each cube the steps pick up was named, once: else "...,
  so I won't guess");
- a correction it could not place, or a stack it cannot tell, is said the same way;
- a cube the instruction names that no step touches ("... and the blue cube too") makes it ask
  "I'm not sure what to do with the blue cube. Should I put the red cube in the left bin?"
  (``coverage``).

Words that carry nothing ("um", "please", "okay so") were dropped before and never stop it.
"""

from __future__ import annotations

from services.grounder.coverage import left_out
from services.grounder.lexicon import BIN_NOUNS, COLOR_WORDS, CUBE_NOUNS, ORDINALS
from services.grounder.reading import FILLERS, Reading
from services.grounder.sightings import PERCEPTION_WORDS
from services.grounder.placements import unsupported_place
from services.grounder.plan import build_steps
from services.grounder.references import describe
from services.grounder.symbols import World
from services.grounder.tagger import tokenize
from services.grounder.telling import plan_sentence

# Words that change what is done when the robot cannot place them.
# Places said of nowhere in particular: "put the blue cube anywhere but on the red cube" put it on
# the red cube, "anywhere" said to be a word not known and the rest done.
_ANY_PLACE = frozenset({"anywhere", "nowhere", "elsewhere", "otherwise"})
_CHANGES_MEANING = frozenset({"not", "never", "no", "except", "without", "instead", "mean",
                              "meant", "actually", "rather", "apart", "besides", "neither",
                              "nor", "unless", "ignore", "scratch", "sorry"}) | PERCEPTION_WORDS \
    | _ANY_PLACE
# Words after which an unknown word stands where a verb would ("please zorp the red cube").
_BEFORE_A_VERB = frozenset({",", ".", "and", "then", "please", "now", "so", "to", "can", "could",
                            "would", "will", "should", "must", "you", "just", "also", "ok",
                            "okay", "first", "next", "finally", "i", "we"})
_STARTS_A_PHRASE = frozenset({"the", "a", "an", "it", "them", "this", "that", "these", "those",
                              "all", "both", "each", "every", "your", "my", "one"})
# What follows a word said last in its clause, as "twice" in "put it in the left bin twice": there it
# may say how often, or how, the whole is done.
_ENDS_A_CLAUSE = frozenset({".", "!", "?", ";", ",", "and", "then"})
# What a lid does, said of the bin a cube goes in ("the bin that opens first").
_LID_VERBS = frozenset({"open", "opens", "close", "closes", "opened", "closed"})
# What an order "from left to right" goes by.
_SIDES_OF = frozenset({"left", "right", "front", "back", "top", "bottom", "near", "far"})
# Words before a "back" that is a place ("the cube at the back", "the one in back").
_BEFORE_BACK = frozenset({"the", "at", "in", "to", "from", "toward", "towards"})
# Nouns of the objects: an unknown word right before one may be what tells them apart ("the
# zorp cube" with a red and a blue cube on the table).
_NOUNS = CUBE_NOUNS | BIN_NOUNS

# Unread words that say what must not happen: the rest of the words, read without them, may be
# just what the user forbade, so the robot proposes nothing ("Don't put anything in the left
# bin" must not become "Should I put the red cube in the left bin?").
_FORBIDS = frozenset({"not", "never", "no", "except", "without", "unless", "ignore", "neither",
                      "nor", "apart", "besides"}) | _ANY_PLACE | {"between"}
# ("between": which cube it picks out is its own; "put the cube between the red cubes in the
# right bin" proposed both red cubes)


def apply(result, reading: Reading, world: World, refusals) -> None:
    """Change ``result`` (a ``core.Analysis``) to what the robot may do: see the module.
    ``refusals(steps, world)`` says what of some steps cannot be done (``feasibility.impossible_steps``)."""
    result.exclusions = list(reading.exclusions)
    if reading.nothing and not reading.problems:
        result.nothing = True
        result.steps, result.clauses, result.clarifications = [], [], []
        result.problems = []
        return
    if reading.problems:
        result.problems = list(dict.fromkeys(reading.problems + result.problems))
        if reading.nothing:   # (only what not to do was said: no instruction is no problem)
            result.problems = list(reading.problems)
        if reading.whole:   # ("Should I ...?" of a whole tower: what else it found is moot)
            result.problems = list(reading.problems)
            result.proposal = reading.proposal
        result.steps, result.clarifications = [], []
        return
    said = tokenize(reading.text)
    cannot = _cannot_do(said)
    if cannot is not None:
        # (what else it found wrong follows from reading that place, or that lid, as a cube or
        # a bin: "... and close the lid" was a put that moved the cube again)
        result.problems = [cannot]
        result.steps, result.clarifications = [], []
        return
    if result.steps and any(w in ("stack", "pile") for w in said) and \
            not any(s.action in ("stack", "drop") for s in result.steps):
        # "stack the red cubes" read as two pickups: holding them is not stacking them
        result.problems = ["You said to stack, but I can't tell what goes on what: tell me "
                           "which cube goes on which"]
        result.steps, result.clarifications = [], []
        return
    hands = [e for e in reading.exclusions if e.hand]
    if hands and result.steps:
        _other_hand(result, hands[0], world, refusals)
    if result.steps:
        conflict = _conflicts(result.steps, reading, world)
        if conflict:
            result.problems.append(conflict)
            result.steps = []
            return
    unread = _unread_words(result)
    if unread and (result.steps or result.clarifications):
        words = ", ".join(repr(w) for w in unread[:3])
        if result.steps and not any(w in _FORBIDS or w.endswith("n't") for w in unread) and \
                _proposable(result) and not _unknown_describes(result):
            result.proposal = plan_sentence(result.steps, world)
            question = f"I don't know what {words} means here. Should I {result.proposal}?"
        else:
            question = (f"I don't know what {words} means here, so I won't guess: tell me "
                        f"again in other words")
        result.problems = [p for p in result.problems if not p.startswith("I don't know the "
                                                                          "word")]
        result.problems.insert(0, question)
        result.steps, result.clarifications = [], []
    if reading.kept_before_retraction and result.steps:
        result.proposal = plan_sentence(result.steps, world)
        result.problems = [f"You took part of that back. Should I {result.proposal}?"]
        result.steps, result.clarifications = [], []
    accounted = {c for e in reading.exclusions for c in e.cubes} | set(reading.hidden)
    missed = (left_out(reading.text, result.steps, world, accounted)
              if result.steps else [])
    if missed:
        names = " and ".join(describe(world, c) for c in missed[:3])
        result.proposal = plan_sentence(result.steps, world)
        result.problems = [f"I'm not sure what to do with {names}. Should I "
                           f"{result.proposal}?"]
        result.steps, result.clarifications = [], []
    if not result.steps and not result.clarifications and not result.problems:
        result.problems.append("I could not find anything to pick up, drop or stack in the "
                               "instruction")


def _other_hand(result, exclusion, world: World, refusals) -> None:
    """Plan again with the other hand, unless a clause named the excluded one."""
    other = "left" if exclusion.hand == "right" else "right"
    if any(clause.hand == exclusion.hand for clause in result.clauses):
        result.problems.append(f"you told me to use my {exclusion.hand} hand and also "
                               f"{exclusion.phrase!r}: which hand should I use?")
        result.steps = []
        return
    for clause in result.clauses:
        clause.hand = other
    steps = build_steps(result.clauses, world)
    if any(step.arm == exclusion.hand for step in steps) or refusals(steps, world):
        result.problems.append(f"I can't do it all with my {other} hand alone, and you said "
                               f"{exclusion.phrase!r}")
        result.steps = []
        return
    result.steps = steps


def _conflicts(steps, reading: Reading, world: World) -> str | None:
    for exclusion in reading.exclusions:
        for step in steps:
            if step.action == "pickup" and step.object in exclusion.cubes:
                return (f"you said {exclusion.phrase!r}, but to do the rest I would have to "
                        f"pick up {describe(world, step.object)}: tell me again what to do")
            if step.action == "drop" and step.object in exclusion.bins:
                return (f"you said {exclusion.phrase!r}, but to do the rest I would have to "
                        f"drop a cube in {describe(world, step.object)}: tell me again what to "
                        f"do")
            if step.action == "stack" and step.object in exclusion.onto:
                return (f"you said {exclusion.phrase!r}, but to do the rest I would have to "
                        f"put a cube on {describe(world, step.object)}: tell me again what to "
                        f"do")
            if exclusion.hand is not None and step.arm == exclusion.hand:
                return f"you said {exclusion.phrase!r}, but I would need my {step.arm} hand"
    return None


def _guessed(token) -> bool:
    """A word the robot took for another by its ending alone: a plural whose stem it only
    spelled its way to ("oops" read as "tops" of "top") is a word it does not know."""
    return token.how == "suffix" and token.tags == ["NNS"] and token.canonical != \
        token.text[:-1] and not token.text[:-1].startswith(token.canonical)


def _cannot_do(said: list[str]) -> str | None:
    """What the robot says of a thing asked that no step of its does: a place other than on a
    cube or in a bin ("under the blue cube"), a lid to open or close; or None."""
    relation = unsupported_place(said)
    if relation is not None:
        return (f"I can only put a cube on another cube or into a bin, not {relation}: tell me "
                f"where it should go")
    lid = _lid_handled(said)
    if lid is not None:
        return (f"I can't {lid} a bin's lid: the lids open and close by themselves, and I wait "
                f"for them. Tell me just where the cubes go")
    return None


def _lid_handled(said: list[str]) -> str | None:
    """"open" or "close" as what the robot is told to do to a lid or a bin ("open the right
    bin and ...", "... and close the lid"), or None ("wait for the right bin to open" is
    waiting, read before)."""
    for k, w in enumerate(said):
        if w in ("open", "close", "shut") and (k == 0 or said[k - 1] in _BEFORE_A_VERB) and \
                any(t in ("lid", "lids", "cover") or t in BIN_NOUNS or t == "bins"
                    for t in said[k + 1:k + 5]):
            return "close" if w == "shut" else w
    return None


def _proposable(result) -> bool:
    """Whether the steps may be proposed as what was meant: every cube they pick up was named
    by a noun phrase with a noun, a colour or a pronoun (in "put the blue cube in whichever bin
    opens first" the "first" grounded to a cube, and "Should I ..., then pick up the red
    cube?" proposed what nobody asked for), and no phrase naming one cube ("the red cube",
    with an unknown verb before it) stands for several."""
    picked = {s.object for s in result.steps if s.action == "pickup"}
    named = {o for o, words, _ in result.mentions
             if any(w in _NOUNS or w in COLOR_WORDS or w in _NAMING for w in words)}
    by_phrase: dict[int, set[str]] = {}
    for o, words, node in result.mentions:
        if o in picked and any(w in CUBE_NOUNS for w in words) and \
                not any(w in _NAMING or w.endswith("s") for w in words):
            by_phrase.setdefault(id(node), set()).add(o)
    return picked <= named and all(len(cubes) == 1 for cubes in by_phrase.values())


def _unknown_describes(result) -> bool:
    """Whether a word not known stands before a noun that nothing else in its phrase describes
    ("the navy cube": which cube it means is that word's; "Should I put the red cube in the
    right bin?" proposed a guess). With a colour or a place beside it ("the crimson cube on the
    left") the rest picks the cube out, and the robot may propose."""
    for tree in result.trees:
        leaves = [leaf.token for leaf in tree.leaves() if leaf.token is not None]
        for k, token in enumerate(leaves[:-1]):
            if token.how != "unknown" or leaves[k + 1].canonical not in _NOUNS:
                continue
            start = k
            while start > 0 and leaves[start - 1].canonical not in _ENDS_A_CLAUSE | {
                    "the", "a", "an", "this", "that"}:
                start -= 1
            end = k + 2
            while end < len(leaves) and leaves[end].canonical not in _ENDS_A_CLAUSE | {
                    "in", "into", "on", "onto", "to"}:
                end += 1
            said = [t.canonical for t in leaves[start:end] if t is not token]
            if not any(w in COLOR_WORDS or w in _SIDES_OF or w in ORDINALS or w.endswith("est")
                       or w.endswith("most") for w in said):
                return True
    return False


# Words that name a cube without its noun: "it", "the blue one", "them".
_NAMING = frozenset({"it", "them", "one", "ones", "cubes", "blocks", "everything", "all",
                     "both", "each", "rest", "others", "remaining"})


def _alternatives(leaves, k: int) -> bool:
    """Whether the "or" at ``leaves[k]`` offers things to do as alternatives: "put the red
    cube in the left bin or the blue cube in the right bin", "the red or the blue cube" (one of
    them, not both, as the grammar reads "or"); not "..., or the right bin", a bin either of
    which will do."""
    end = next((i for i in range(k + 1, len(leaves)) if leaves[i].canonical in _ENDS_A_CLAUSE
                and leaves[i].canonical != "and"), len(leaves))
    after = [t.canonical for t in leaves[k + 1:end]]
    return not (after and any(w in BIN_NOUNS for w in after) and all(
        w in BIN_NOUNS or w in ("the", "other", "left", "right", "one") for w in after))


def _unread_words(result) -> list[str]:
    """Words of the instruction the robot could not read and that may change what it does: a
    "not", an "except", a correction marker, or an unknown word where a verb would be (first in
    its clause, or before a noun phrase: "zorp the red cube"), one right before an object's noun
    ("the zorp cube": it may be what picks the object out), or one last in its clause ("...
    twice"). An unknown word elsewhere
    ("the second red block counting from your left") is said, but does not stop the robot."""
    out = []
    for tree in result.trees:
        leaves = [leaf.token for leaf in tree.leaves() if leaf.token is not None]
        for k, token in enumerate(leaves):
            if token.text in FILLERS:
                continue
            if token.canonical in _CHANGES_MEANING or token.text in _CHANGES_MEANING:
                out.append(token.text)
                continue
            before = leaves[k - 1].canonical if k else "."
            after = leaves[k + 1].canonical if k + 1 < len(leaves) else "."
            if token.canonical == "from" and [t.canonical for t in leaves[k + 2:k + 3]] == \
                    ["to"] and {leaves[k + 1].canonical, *(t.canonical for t in
                                                           leaves[k + 3:k + 4])} <= _SIDES_OF:
                # "put the cubes in the left bin from left to right": an order no step keeps
                out.append(" ".join(t.text for t in leaves[k:k + 4]))
                continue
            if token.canonical in _LID_VERBS and (before in ("that", "which") or
                                                  after == "first"):
                # "the first bin that opens", "whichever bin opens first": which bin that is
                # depends on when the lids open, which no step says
                out.append(" ".join(t.text for t in leaves[max(k - 1, 0):k + 2]
                                    if t.canonical not in _ENDS_A_CLAUSE))
                continue
            if token.canonical == "or" and _alternatives(leaves, k):
                out.append(token.text)
                continue
            if token.canonical == "back" and before not in _BEFORE_BACK and \
                    after in _ENDS_A_CLAUSE | {"again"}:
                # "... and then back", "put it back": back where it was, which no step says
                out.append(token.text)
                continue
            if token.how != "unknown" and not _guessed(token):
                continue
            if before in _BEFORE_A_VERB or after in _STARTS_A_PHRASE or after in _NOUNS or \
                    after in _ENDS_A_CLAUSE or \
                    token.text.endswith("n't"):
                out.append(token.text)
    return list(dict.fromkeys(out))
