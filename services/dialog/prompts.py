"""What the robot says: questions about assumptions, explanations of conflicts, and the
sentences of a session (starting, done, failed, refused, a service out of reach).

Questions follow the paper's section "Conveying assumptions through natural language": one
template per sensor type, filled with the user's own words for the object the sensor is about
(the grounder's ``references``), and one question for a whole conjunction:

- ``observed_<o>``: "Will the blue block remain within reach?"
- ``understack_<o>`` negated: "will you remove the block on top of the red cube?", or, when
  nothing is on it now, "will the green cube stay clear?" ("Will the green cube remain within
  reach and stay clear?" with its ``observed_<o>``)
- ``<side>_bin_clear``: "Will the lid of the right bin be open?"

When a phrase fits several objects the grounder sends a ``Clarification`` and the robot asks
which one is meant, before anything else, from the candidates' ``distinct`` and ``description``
(taken, like ``references``, to be in the user's voice and said back from the robot's side):

- ``ambiguous``, ``still_ambiguous``: "Which blue cube do you mean: the one on my left or the
  one on my right?"
- ``no_referent``: "Which cube do you mean by 'the other one': the red cube on my left or the
  blue cube on my right?"
- ``fits_none``: "Sorry, 'the green one' is none of them. Which blue cube do you mean: ...?"

Explanations of an unsatisfiable instruction name the phrases that conflict, taken from the
provenance tags of synth's core: "I can't drop it in the right bin: you asked me to hold it in my
left hand."
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from common import tasks
from common.messages import Clarification
from common import scene_words
from common.propositions import token_to_object
from common.scenes import Scene, SceneError
from common.spec import Assumption, Conjunct

# The words a user uses for the robot's services when one cannot be reached.
SERVICE_NAMES = {"synth": "planner", "grounder": "grounder", "robot": "robot",
                 "perception": "camera"}

_DETERMINERS = {"the", "this", "that", "these", "those", "my", "your", "its", "his", "her",
                "their", "our", "each", "both", "every"}
_INDEFINITE = {"a": "the", "an": "the", "any": "the", "some": "the", "another": "the other"}
_PRONOUNS = {"it", "them", "one", "this", "that", "they", "these", "those", "ones"}
# Second person in the user's mouth is first person in the robot's.
_PERSON = {"your": "my", "yours": "mine", "yourself": "myself", "you": "me", "my": "your",
           "me": "you", "mine": "yours", "myself": "yourself", "i": "you", "im": "you're",
           "i'm": "you're", "we": "you", "our": "your", "us": "you"}
_LEADING = {"and", "then", "please", "also", "now", "first", "finally", "next", "afterwards",
            "lastly", "so", "just", "okay", "ok", "robot", "baxter"}
_REQUEST_OPENERS = ("i want you to", "i would like you to", "i'd like you to", "can you",
                    "could you", "would you", "will you", "you should", "you must", "you need to",
                    "i need you to", "go ahead and", "try to")


# ---------------------------------------------------------------------------------------------
# Words for things
# ---------------------------------------------------------------------------------------------

def to_robot_person(phrase: str) -> str:
    """The user's phrase as the robot says it back: "your left hand" -> "my left hand"."""
    def swap(match: re.Match[str]) -> str:
        word = match.group(0)
        swapped = _PERSON.get(word.lower(), word)
        return swapped.capitalize() if word[0].isupper() and word.lower() != "i" else swapped
    return re.sub(r"[A-Za-z']+", swap, phrase)


def tidy(phrase: str) -> str:
    """One line, no surrounding quotes or closing punctuation."""
    phrase = " ".join(phrase.split())
    while len(phrase) >= 2 and phrase[0] in "\"'“‘" and phrase[-1] in "\"'”’":
        phrase = phrase[1:-1].strip()
    return phrase.rstrip(".,;:!?").strip()


def object_phrase(object_id: str, world: Scene | None, references: Mapping[str, str]) -> str:
    """How the robot names an object: the user's own words when it has them ("the blue
    block"), made definite; otherwise its color and type ("the blue cube", "the left bin")."""
    words = tidy(references.get(object_id, ""))
    if words and words.lower() not in _PRONOUNS:
        first, _, rest = words.partition(" ")
        if first.lower() in _INDEFINITE and rest:
            words = f"{_INDEFINITE[first.lower()]} {rest}"
        elif first.lower() not in _DETERMINERS and not first.isdigit():
            words = f"the {words}"
        return to_robot_person(words)
    return default_phrase(object_id, world)


def default_phrase(object_id: str, world: Scene | None) -> str:
    """The plain description of an object of ``world`` (or of its id when it is not there)."""
    obj = None
    if world is not None:
        try:
            obj = world.get(object_id)
        except SceneError:
            obj = None
    if obj is None:
        named = re.match(rf"^cube_({'|'.join(tasks.all_colors())})(?:_\d+)?$", object_id)
        if named:
            return f"the {named.group(1)} cube"
        side = re.match(r"^bin_(left|right)$", object_id)
        return f"the {side.group(1)} bin" if side else "the " + object_id.replace("_", " ")
    if obj.type == "bin":
        return f"the {obj.side} bin" if obj.side else "the bin"
    plain = f"the {obj.color} cube" if obj.color else "the cube"
    same = [c for c in world.cubes if c.color == obj.color]
    if len(same) < 2:
        return plain
    # One of several of its colour: say where it is, or, when another is there too, which of
    # them it is from left to right.
    where = _where(world, obj)
    if sum(1 for c in same if _where(world, c) == where) == 1:
        return f"{plain} {where}"
    ys = sorted((world.table_position(c.id)[1], c.id) for c in same
                if world.table_position(c.id) is not None)
    if ys and ys[-1][1] == obj.id:
        return f"the leftmost {obj.color} cube"
    if ys and ys[0][1] == obj.id:
        return f"the rightmost {obj.color} cube"
    return f"{plain} {where}"


# Beyond this distance from the midline (metres) a cube is on a side, as the grounder reads it.
_CENTER_BAND = 0.06


def _where(world: Scene, cube) -> str:
    """Where a cube is, in the words the grounder reads: on a cube, in a bin, or on the table
    on the robot's left, right or in the middle."""
    if cube.on is not None:
        return f"on {default_phrase(cube.on, world)}"
    if cube.in_ is not None:
        return f"in {default_phrase(cube.in_, world)}"
    y = world.table_position(cube.id)[1]
    return "on the left" if y > _CENTER_BAND else "on the right" if y < -_CENTER_BAND \
        else "in the middle"


# ---------------------------------------------------------------------------------------------
# Questions about assumptions
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Clause:
    """One sensor literal in words: as a question and as a statement ("X remains within
    reach"), ordered by sensor type as in the paper's example."""

    order: int
    question: str
    statement: str
    # For a clause about an object that the one before it is about too: the object and the verb
    # phrases alone, so that "will the green cube remain within reach and stay clear" needs no
    # second "will the green cube".
    subject: str = ""
    verb: str = ""
    verb_s: str = ""


_SENSOR = re.compile(r"^(?:(?P<kind>observed|understack)_(?P<token>.+)|(?P<side>left|right)_bin_clear)$")


def _object_of_token(token: str, world: Scene | None) -> str:
    if world is not None:
        try:
            return token_to_object(world, token)
        except KeyError:
            pass
    return token


def clause(name: str, value: bool, world: Scene | None, references: Mapping[str, str]) -> Clause:
    """The words for one literal of an assumption."""
    match = _SENSOR.match(name)
    if match is None:
        words = name.replace("_", " ")
        return Clause(9, f"will {words} be {'true' if value else 'false'}",
                      f"{words} is {'true' if value else 'false'}")
    if match.group("side"):
        side = match.group("side")
        bin_ = world.bin_on_side(side) if world is not None else None
        thing = (object_phrase(bin_.id, world, references) if bin_ is not None
                 else f"the {side} bin")
        state = "open" if value else "closed"
        return Clause(2, f"will the lid of {thing} be {state}", f"the lid of {thing} is {state}")
    thing = object_phrase(_object_of_token(match.group("token"), world), world, references)
    if match.group("kind") == "observed":
        if value:
            return Clause(0, f"will {thing} remain within reach", f"{thing} remains within reach",
                          thing, "remain within reach", "remains within reach")
        return Clause(0, f"will {thing} be taken out of reach", f"{thing} is taken out of reach")
    if value:
        return Clause(1, f"will you put a block on top of {thing}",
                      f"you put a block on top of {thing}")
    object_id = _object_of_token(match.group("token"), world)
    if world is not None and any(o.id == object_id for o in world.objects) \
            and world.resting_on(object_id) is None:
        # Nothing is on it now: there is no block to remove, only the cube to keep free.
        return Clause(1, f"will {thing} stay clear", f"{thing} stays clear",
                      thing, "stay clear", "stays clear")
    blocks = "the block"
    if world is not None and any(o.id == object_id for o in world.objects):
        above, top = 0, world.resting_on(object_id)
        while top is not None and above < len(world.objects):
            above, top = above + 1, world.resting_on(top.id)
        blocks = "the blocks" if above > 1 else "the block"
    return Clause(1, f"will you remove {blocks} on top of {thing}",
                  f"you remove {blocks} on top of {thing}")


def clauses(assumption: Assumption, world: Scene | None,
            references: Mapping[str, str]) -> list[Clause]:
    """The literals of an assumption in words, in the paper's order (reach, stacks, lids)."""
    references = _telling_apart(references)
    found = [clause(name, value, world, references) for name, value in assumption.literals.items()]
    return sorted(found, key=lambda c: c.order)


def _telling_apart(references: Mapping[str, str]) -> dict[str, str]:
    """The references less those that name two objects alike ("the red cubes" said of both):
    those objects are described afresh, each as itself."""
    objects: dict[str, list[str]] = {}
    for object_id, words in references.items():
        objects.setdefault(tidy(words).lower(), []).append(object_id)
    alike = {o for ids in objects.values() if len(ids) > 1 for o in ids}
    return {o: words for o, words in references.items() if o not in alike}


def question(assumption: Assumption, world: Scene | None, references: Mapping[str, str]) -> str:
    """One yes/no question for the whole conjunction: "Will the red cube remain within reach
    and will you remove the block on top of the red cube?"."""
    return sentence(_joined(clauses(assumption, world, references), question=True), "?")


def statement(assumption: Assumption, world: Scene | None, references: Mapping[str, str]) -> str:
    """The assumption as a statement, without closing punctuation."""
    return _joined(clauses(assumption, world, references), question=False)


def _joined(found: Sequence[Clause], *, question: bool) -> str:
    """The clauses joined by "and": clauses with one verb phrase about several objects share it
    ("will the red cube and the blue cube remain within reach"), and a clause about the same
    object as the single one before it is said by its verb phrase alone ("... and stay clear")."""
    parts: list[str] = []
    k, grouped = 0, False
    while k < len(found):
        c = found[k]
        group = [c]
        while (c.verb and k + len(group) < len(found) and found[k + len(group)].verb == c.verb
               and found[k + len(group)].subject not in {g.subject for g in group}):
            group.append(found[k + len(group)])
        before = found[k - 1] if k else None
        if len(group) > 1:
            subjects = _join([g.subject for g in group])
            parts.append(f"will {subjects} {c.verb}" if question else f"{subjects} {c.verb}")
        elif (before is not None and not grouped and c.subject and c.subject == before.subject
              and before.verb):
            parts.append(c.verb if question else c.verb_s)
        else:
            parts.append(c.question if question else c.statement)
        grouped = len(group) > 1
        k += len(group)
    return " and ".join(parts)


def ask_again(text: str) -> str:
    return f"Sorry, I need a yes or a no. {text}"


TAKEN_AS_NO = "I'll take that as a no."


# ---------------------------------------------------------------------------------------------
# Questions about which object a phrase means
# ---------------------------------------------------------------------------------------------

def which_question(clarification: Clarification, *, by_phrase: bool | None = None) -> str:
    """The question that asks which candidate a phrase means. ``by_phrase``: name the phrase
    and describe each candidate whole, as for a phrase with no referent ("Which cube do you
    mean by 'the other one': ..."); by default so for ``no_referent`` only, but a question
    asked again about such a phrase (``fits_none``, ``still_ambiguous``) keeps that form."""
    if by_phrase is None:
        by_phrase = clarification.reason == "no_referent"
    kind = to_robot_person(tidy(clarification.kind)) or "one"
    if by_phrase:
        options = [_definite(to_robot_person(tidy(c.description))) or _the_one(c.distinct)
                   for c in clarification.candidates]
        asked = f"Which {kind} do you mean by '{_quoted(clarification.span.words)}'"
    else:
        options = [_the_one(c.distinct) or _definite(to_robot_person(tidy(c.description)))
                   for c in clarification.candidates]
        asked = f"Which {kind} do you mean"
    text = sentence(f"{asked}: {_join(options, 'or')}" if options else asked, "?")
    if clarification.reason == "fits_none":
        said = _quoted(clarification.answer)
        sorry = f"Sorry, '{said}' is none of them." if said else "Sorry, that is none of them."
        return f"{sorry} {text}"
    return text


def _the_one(distinct: str) -> str:
    """"on your left" -> "the one on my left" (a ``distinct`` already "the one ..." kept)."""
    words = to_robot_person(tidy(distinct))
    if not words:
        return ""
    if words.lower().startswith(("the one ", "the ones ")):
        return words
    return f"the one {words}"


def _definite(words: str) -> str:
    first = words.partition(" ")[0].lower()
    if not words or first in _DETERMINERS:
        return words
    if first in _INDEFINITE:
        return f"{_INDEFINITE[first]} {words.partition(' ')[2]}"
    return f"the {words}"


def _quoted(words: str) -> str:
    """The user's words to quote, said from the robot's side ("my cube" -> "your cube")."""
    return to_robot_person(tidy(words))


def unclear_phrase(clarification: Clarification) -> str:
    """Why the session cannot go on when the answers never told the candidates apart."""
    kind = to_robot_person(tidy(clarification.kind)) or "one"
    return f"I couldn't tell which {kind} you mean by '{_quoted(clarification.span.words)}'"


CANCELLED = "All right, I won't do anything, then."


# ---------------------------------------------------------------------------------------------
# Phrases of the instruction, from provenance tags
# ---------------------------------------------------------------------------------------------

def _normal(text: str) -> str:
    return " ".join(re.sub(r"[^a-z0-9']+", " ", text.lower()).split())


_UNSET_MEMORY = re.compile(r"memory (left|right)_gripper: set on nothing")


def instruction_phrase(source: str, instruction: str) -> str | None:
    """The user's phrase a provenance tag points at, if the tag quotes (or is) words of the
    instruction; None for the robot's own rules ("one right-arm action at a time")."""
    quoted = re.findall(r"[\"“]([^\"”]+)[\"”]", source)
    target = _normal(instruction)
    for candidate in [*quoted, source]:
        words = _normal(candidate)
        if words and f" {words} " in f" {target} ":
            return tidy(candidate)
    return None


def as_action(phrase: str) -> str:
    """An instruction phrase as something the robot does: leading connectives and polite
    openers dropped, persons swapped ("Then put it in your right bin" -> "put it in my right
    bin")."""
    words = tidy(phrase)
    changed = True
    while changed and words:
        changed = False
        first, _, rest = words.partition(" ")
        if first.lower().strip(",") in _LEADING and rest:
            words, changed = rest.strip(" ,"), True
        for opener in _REQUEST_OPENERS:
            if words.lower().startswith(opener + " "):
                words, changed = words[len(opener) + 1:], True
    if words and not words.startswith("I "):
        words = words[0].lower() + words[1:]
    return to_robot_person(words)


def _position(phrase: str, instruction: str) -> int:
    at = _normal(instruction).find(_normal(phrase))
    return at if at >= 0 else len(instruction)


_HAND_WORDS = {"hand", "hands", "arm", "arms", "gripper", "grippers", "claw"}


def explain_unsatisfiable(core: Sequence[Conjunct], instruction: str) -> str:
    """Why no environment lets the robot do what it was asked, naming the phrases that
    conflict: "I can't drop it in the right bin: you asked me to hold it in my left hand."."""
    phrases: list[tuple[str, bool]] = []  # (phrase, is a goal)
    rules: list[str] = []
    empty_hands: list[str] = []
    for conjunct in core:
        # The grounder tags a gripper memory that no pickup ever sets "set on nothing": the
        # paper's "drop action without a corresponding pickup".
        unset = _UNSET_MEMORY.search(conjunct.source)
        if unset:
            empty_hands.append(unset.group(1))
        phrase = instruction_phrase(conjunct.source, instruction)
        if phrase is None:
            if conjunct.source and not conjunct.source.startswith("assumption:"):
                rules.append(tidy(conjunct.source))
            continue
        if all(_normal(phrase) != _normal(p) for p, _ in phrases):
            phrases.append((phrase, conjunct.section == "sys_liveness"))
    phrases.sort(key=lambda p: _position(p[0], instruction))
    if not phrases:
        if rules:
            return sentence(f"I can't do that: it conflicts with {_join(_unique(rules))}")
        return "I can't do that: what you asked for contradicts itself."
    goals = [p for p, goal in phrases if goal]
    blocked = goals[-1] if goals else phrases[-1][0]
    others = [p for p, _ in phrases if p != blocked]
    if empty_hands and not others:
        if not _HAND_WORDS & set(_normal(instruction).split()):
            # the user named no hand: the arm is the robot's choice, not theirs to hear about
            return sentence(f"I can't {as_action(blocked)}: you didn't ask me to pick anything "
                            f"up first")
        hands = _join([f"my {side} hand" for side in _unique(empty_hands)], "or")
        return sentence(f"I can't {as_action(blocked)}: you didn't ask me to pick anything up "
                        f"with {hands} first")
    if others:
        asked = _join([as_action(p) for p in others], "and to")
        return sentence(f"I can't {as_action(blocked)}: you asked me to {asked}")
    if rules:
        return sentence(f"I can't {as_action(blocked)}: it conflicts with {_join(_unique(rules))}")
    return sentence(f"I can't {as_action(blocked)} in any situation")


def goal_words(assumptions: Sequence[Assumption], core: Sequence[Conjunct],
               instruction: str) -> str | None:
    """The user's phrase for the goal that the environment can keep the robot from: from the
    refused candidates' ``blocked_goal``, else from an unrealizable core."""
    for source in [a.blocked_goal for a in assumptions] + [c.source for c in core
                                                           if c.section == "sys_liveness"]:
        phrase = instruction_phrase(source, instruction) if source else None
        if phrase:
            return as_action(phrase)
    return None


def refusal(refused: Sequence[Assumption], statements: Sequence[str], goal: str | None) -> str:
    """What the robot says when it cannot guarantee the task because every assumption it could
    propose was refused (or there was none to propose)."""
    what = f"that I can {goal}" if goal else "the task"
    if not statements:
        return sentence(f"I can't guarantee {what}, and I found nothing to ask you that would "
                        f"make it possible, so I won't start")
    others = len(statements) - 1
    also = (" (nor would the other thing I asked about)" if others == 1 else
            f" (nor would the {others} other things I asked about)" if others > 1 else "")
    return sentence(f"I can't guarantee {what} unless {statements[0]}, and you said that "
                    f"won't happen{also}, so I won't start")


# ---------------------------------------------------------------------------------------------
# The session's sentences
# ---------------------------------------------------------------------------------------------

def starting(plan: str) -> str:
    """"Okay, I'll put the blue cube in the right bin." — from the grounding's own words for its
    steps (``GroundReply.plan``), never from what the user typed."""
    if not tidy(plan):
        return "Okay, I'm starting."
    return sentence("Okay, I'll " + tidy(plan))   # (the robot's words already: "my hand")


NOTHING_TO_DO = "Okay, I won't do anything."
NOT_THAT = "Then I didn't understand what you want"


def guaranteed_not_executed() -> str:
    return "I have a plan that guarantees the task. I won't run it, as you asked."


FINISHED = "Done: the task is complete."


def finished(world: Scene | None) -> str:
    """"Done: the task is complete. The blue cube is on the green cube and ..."."""
    where = where_things_are(world) if world is not None else ""
    return f"{FINISHED} {where}" if where else FINISHED


STOPPED = "Stopped. I left the arm where it was."
NOTHING_RUNNING = "Nothing is running."


def stopped(world: Scene | None) -> str:
    """What the robot says when the person stopped its run (never "Done"): "Stopped. I left
    the arm where it was. The red cube is in the left bin."."""
    where = where_things_are(world) if world is not None else ""
    return f"{STOPPED} {where}" if where else STOPPED


def where_things_are(world: Scene) -> str:
    """Where the cubes that are not simply on the table ended: "The blue cube is on the green
    cube and the red cube is in the left bin."; "" when every cube is on the table."""
    placed = []
    for cube in world.cubes:
        if cube.in_ is not None:
            placed.append(f"{default_phrase(cube.id, world)} is in "
                          f"{default_phrase(cube.in_, world)}")
        elif cube.on is not None:
            placed.append(f"{default_phrase(cube.id, world)} is on "
                          f"{default_phrase(cube.on, world)}")
    return sentence(_join(placed)) if placed else ""


def failed(state: str, message: str) -> str:
    """What the robot says when an execution ends badly (``state`` from RobotStatus)."""
    detail = f": {tidy(message)}" if message.strip() else ""
    if state == "violated":
        return sentence("I had to stop: something happened that we assumed would not" + detail)
    if state == "timeout":
        return sentence("I ran out of time before the task was done" + detail)
    if state == "stale_plan":
        return sentence("The table keeps changing before I can start" + detail)
    return sentence("I couldn't finish the task" + detail)


def replanning() -> str:
    """When the table changed between the plan and the run."""
    return "The table changed before I could start, so I'm planning again from what I see now."


def cannot_execute(reason: str) -> str:
    return sentence("The robot refused to run the plan" + (f": {tidy(reason)}" if reason else ""))


def cant_reach(service: str, *, answered: bool = False) -> str:
    """A service that does not answer, or (``answered``) answers that it is not ready yet: a
    camera whose every frame is rejected is reached, and not ready."""
    name = SERVICE_NAMES.get(service, service)
    if answered:
        return f"The {name} isn't ready yet, trying again."
    return f"I can't reach the {name}, trying again."


def did_you_say(text: str) -> str:
    """Confirming which of a recognizer's hypotheses the user said."""
    return f"Did you say: {text}?"


def heard_wrong(text: str) -> str:
    """None of what the recognizer heard made sense as an instruction."""
    return f"I heard '{text}' — could you say that again?"


def busy() -> str:
    """A new session turned away while the robot is busy with others' (a flood of them)."""
    return "I'm busy with other instructions right now; please say that again in a moment."


def too_long(limit: int) -> str:
    """What the robot says to an instruction or answer longer than it takes."""
    return (f"That's too long for me: please say it in fewer than {limit:,} characters.")


def lost(service: str) -> str:
    """What the robot says when a service it was waiting for went off the bus."""
    return f"I lost the {SERVICE_NAMES.get(service, service)}: it stopped responding."


def reached_again(service: str) -> str:
    return f"The {SERVICE_NAMES.get(service, service)} is back; continuing."


def gave_up(service: str, *, answered: bool = False) -> str:
    name = SERVICE_NAMES.get(service, service)
    if answered:
        return f"The {name} still isn't ready, so I'm stopping this session."
    return f"I still can't reach the {name}, so I'm stopping this session."


def service_failed(service: str, message: str) -> str:
    return sentence(f"The {SERVICE_NAMES.get(service, service)} failed: {tidy(message)}")


def not_implemented(service: str) -> str:
    return f"The {SERVICE_NAMES.get(service, service)} is not implemented yet, so I can't go on."


def not_understood(problems: Sequence[str], *, ask_again: bool = True) -> str:
    """What went wrong with an instruction, in the grounder's sentences ("I don't see a green
    cube", "The red cube is on my left, not my right"), or that it was not understood."""
    said = [sentence(p[:1].upper() + p[1:]) for p in (tidy(p) for p in problems) if p]
    text = " ".join(["Sorry.", *said] if said else ["Sorry, I didn't understand that."])
    return f"{text} Please tell me again what to do." if ask_again else text


def partly_understood(problems: Sequence[str]) -> str:
    """What the grounder could not read in an instruction it still understood enough of ("I
    don't know the word 'build'"), said before going on with the rest."""
    said = [sentence(p[:1].upper() + p[1:]) for p in (tidy(p) for p in problems[:3]) if p]
    return " ".join([*said, "I'll go by the rest of what you said."])


def nothing_heard(*, yes_or_no: bool = False) -> str:
    """``yes_or_no``: a yes/no question waits, so a plain answer is asked for (a person who
    said "it won't" and was not heard would say "it won't" again, whose "n't" other voices
    swallow)."""
    if yes_or_no:
        return "Sorry, I didn't catch that. Please answer yes or no."
    return "Sorry, I didn't catch that. Please say it again."


NO_QUESTION_PENDING = "I haven't asked you anything yet; I'm still working on your instruction."
NOT_STARTED = "There is no question to answer yet: tell me what to do first."
SESSION_OVER = "This session is over. Start a new session for a new task."
BUSY = "I'm still working on your instruction; please wait."
EXECUTING = "I'm carrying out the task now; please wait until I'm done."
NO_SCENE_TO_RESET = ("I can't start over: this conversation has no scene of its own to go back "
                     "to. Tell me what to do.")


def seen(world: Scene, *, again: bool = False) -> str:
    """What the robot says it sees (when a conversation opens, or starts over)."""
    said = scene_words.seen(world)
    return f"I've set the table up again. {said}" if again else said


# ---------------------------------------------------------------------------------------------

def sentence(text: str, end: str = ".") -> str:
    """Capitalized, with one closing mark."""
    text = text.strip()
    if not text:
        return text
    text = text[0].upper() + text[1:]
    return text if text[-1] in ".?!" else text + end


def _join(items: Sequence[str], word: str = "and") -> str:
    items = list(items)
    if len(items) <= 1:
        return "".join(items)
    return ", ".join(items[:-1]) + f" {word} " + items[-1]


def _unique(items: Sequence[str]) -> list[str]:
    return list(dict.fromkeys(items))


# --- the robot's lease and its line (``lease.py``) ---------------------------------------------

def in_line(place: int, robots: int = 1) -> str:
    """A conversation waiting for a cell (``robots`` of them up now)."""
    from services.dialog.lease import place_words
    if robots == 0:
        return f"No robot is up right now; you are {place_words(place)} for one."
    return f"All robots are busy; you are {place_words(place)}."


YOUR_TURN = "The robot is free now; it's your turn."

# A new conversation from a client that holds a robot or waits for one already.
ALREADY_HAVE = ("You already have a conversation with the robot; finish that one before you "
                "start another.")


def idle_warning(left_s: float) -> str:
    return (f"Are you still there? I'll let the robot go in {_duration(left_s)} unless "
            f"you say something.")


def let_go(idle_s: float) -> str:
    return (f"I've let the robot go: nothing happened for {_duration(idle_s)}. Say an "
            f"instruction to wait for it again.")


def _duration(seconds: float) -> str:
    if seconds >= 120 and seconds % 60 < 1:
        return f"{seconds / 60:.0f} minutes"
    return f"{max(1, round(seconds))} seconds" if round(seconds) != 1 else "1 second"
