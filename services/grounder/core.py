"""The grounder's one entry point: an instruction and a world to a Grounding Set and a GR(1) spec.

``ground(text, world)`` parses the text (grammar + CYK), grounds every phrase with the DCG model
(bottom-up, beam N=4, discourse across sentences), turns the clauses' scopes into ordered steps
with arms, and the steps into the task's formula templates. It never raises on what a user may
type: what it could not understand is said in ``problems`` ("I don't see a yellow cube", "I don't
know the word 'zorp'"), and the work is bounded (10,000 characters, 400 words, 40 words a
sentence).
"""

from __future__ import annotations

import logging

import msgspec

from common import tasks
from common.grounding import (ActionSymbol, GroundingSet, ObjectSymbol, RegionSymbol, Scope,
                              ScopeSymbol, SensorSymbol, Span)
from common.messages import Choice, Clarification, GroundReply
from common.propositions import bin_clear, object_token, observed, understack
from common.scenes import Scene, SceneError
from services.grounder.carrying import (carry_to_destinations,
                                        destinations_after_sources, onto_cubes)
from services.grounder.clarify import Resolver, pronouns_of_nothing
from services.grounder.clause_lacks import (action_the_task_lacks, pick_of_nothing, put_nowhere,
                                            releases_what)
from services.grounder.cyk import Node
from services.grounder.discourse import DiscourseState
from services.grounder import exclusions, meaning, understood, whole_tower
from services.grounder.lexicon import BIN_NOUNS, COLOR_WORDS, CUBE_NOUNS, WORD_CLASS
from services.grounder.model import DCGModel, Walker, default_model
from services.grounder.parsing import maximal, parse_text
from services.grounder.feasibility import impossible_steps
from services.grounder.hands import one_cube_in_two_hands
from services.grounder.plan import (Clause, Step, build_steps, clause_hand, clause_scopes,
                                    releases_any)
from services.grounder.references import referring_expressions
from services.grounder.symbols import World
from services.grounder.tagger import MAX_CHARS
from services.grounder.telling import plan_sentence
from services.grounder.templates import build_spec, foreign_propositions, write_spec

log = logging.getLogger(__name__)

_PRONOUNS = {"it", "them", "that", "this", "one"}

NO_WORDS = "I did not get any instruction: there are no words in it"
NOTHING_TO_DO = "I could not find anything to pick up, drop or stack in the instruction"


class Analysis:
    """Everything ``ground`` worked out, for the reply and for evaluation."""

    def __init__(self):
        self.clauses: list[Clause] = []
        self.steps: list[Step] = []
        self.mentions: list[tuple[str, list[str], Node]] = []   # object, words, NP node
        self.regions: list[tuple[str, str, Node]] = []
        self.problems: list[str] = []
        self.trees: list[Node] = []
        self.clarifications: list[Clarification] = []
        self.exclusions: list = []      # meaning.Exclusion: what the user said not to do
        self.nothing = False            # the instruction said only what not to do
        self.proposal = ""              # what it would do, when it asks "Should I ...?" first
        self.guessed: list[str] = []    # destinations read one way of two ("to the green cube")


def analyze(text: str, scene: Scene, model: DCGModel | None = None,
            choices: list[Choice] | tuple = ()) -> Analysis:
    """Parse and ground ``text`` in ``scene``; the steps, what went wrong, and what to ask.

    ``choices`` are the user's answers to earlier clarification questions about its phrases."""
    model = model or default_model()
    if len(text) > MAX_CHARS:
        result = _grounded(text, scene, model, list(choices))
        return result
    world = World(scene)
    reading = meaning.read(text, world, lambda words: _objects_of(words, scene, model))
    result = _grounded(reading.text, _without(scene, reading.hidden), model, list(choices))
    understood.apply(result, reading, world, impossible_steps)
    if result.guessed and result.steps and not result.problems:
        # ("move the blue cube to the green cube": on it, or next to it?)
        result.proposal = plan_sentence(result.steps, world)
        result.problems = [f"By '{result.guessed[0]}' do you mean on it? Should I "
                           f"{result.proposal}?"]
        result.steps, result.clauses = [], []
    if reading.problems and NO_WORDS in result.problems:
        # what the reading took out it has said why ("I'm not sure what ... corrects")
        result.problems.remove(NO_WORDS)
    elif NO_WORDS in result.problems and any(c.isalnum() for c in text):
        # the reading took out all there was, words that ask for nothing ("there is a blue
        # cube.")
        result.problems[result.problems.index(NO_WORDS)] = NOTHING_TO_DO
    if reading.proposed and not _grounds_as(reading.proposal, reading.proposed, scene, model):
        # (a yes would ground the proposal: it must come out as the steps it says)
        result.proposal = ""
        result.problems = [whole_tower.UNSURE]
    return result


def _grounds_as(text: str, stacks: list[tuple[str, str]], scene: Scene,
                model: DCGModel) -> bool:
    steps = analyze(text, scene, model).steps
    picked = [s.object for s in steps if s.action == "pickup"]
    onto = [s.object for s in steps if s.action == "stack"]
    return len(steps) == 2 * len(stacks) and list(zip(picked, onto)) == stacks


def _grounded(text: str, scene: Scene, model: DCGModel, choices: list[Choice]) -> Analysis:
    result = _analyze(text, scene, model, choices)
    refined = _refinement_choices(result, scene)
    if refined:
        # "Take the cube nearest the left bin. It's the blue one.": the later sentence answers
        # what the earlier one left open.
        result = _analyze(text, scene, model, choices + refined)
    return result


def _objects_of(words: list[str], scene: Scene, model: DCGModel) -> list[str]:
    """The objects a noun phrase may mean (all of them when it fits several; none when the
    grounder finds no such thing: "the purple cube" is not the red one it fits best)."""
    result = _analyze("pick up " + " ".join(words), scene, model, [])
    if any(p.startswith("I don't see ") for p in result.problems):
        return []
    found = [o for o, _, _ in result.mentions]
    for clarification in result.clarifications:
        found += [c.object for c in clarification.candidates]
    return list(dict.fromkeys(found))


def _without(scene: Scene, hidden: list[str]) -> Scene:
    """The scene without the cubes a selection took out ("everything except the red cubes"),
    for reading what is left; a cube something rests on stays."""
    resting = {o.on for o in scene.objects if getattr(o, "on", None)}
    gone = {o for o in hidden if o not in resting}
    if not gone:
        return scene
    try:
        return msgspec.structs.replace(
            scene, objects=[o for o in scene.objects if o.id not in gone],
            events=[e for e in scene.events
                    if not {getattr(e, "target", None), getattr(e, "onto", None)} & gone])
    except SceneError:   # (a scene the reduced one breaks: read in the whole scene instead)
        return scene


def _analyze(text: str, scene: Scene, model: DCGModel, choices: list[Choice]) -> Analysis:
    world = World(scene)
    result = Analysis()
    if len(text) > MAX_CHARS:
        result.problems.append(f"the instruction is {len(text)} characters long; I read only "
                               f"the first {MAX_CHARS}")
        text = text[:MAX_CHARS]
    parsed = parse_text(text)
    bins_empty = not any(o.in_ for o in scene.objects)
    guessed: list[str] = []   # "to the green cube" read as "onto": asked first
    for tree in parsed.trees:
        destinations_after_sources(tree, bins_empty)
        carry_to_destinations(tree, bins_empty)
        if tasks.get(scene.task).releases_onto("cube"):
            guessed += onto_cubes(tree)
    result.trees = parsed.trees
    content = [t for t in parsed.tokens if t.how != "punctuation"]
    if not content:
        # words that ask for nothing ("thank you very much", "one at a time") are words
        result.problems.append(NOTHING_TO_DO if any(c.isalnum() for c in text) else NO_WORDS)
        return result
    unknown = list(dict.fromkeys(t.text for t in content if t.how == "unknown"))
    if len(unknown) == len(content):
        result.problems.append("I could not understand the instruction: I know none of its "
                               "words")
        return result
    for word in unknown[:10]:
        result.problems.append(f"I don't know the word {word!r}")
    if len(unknown) > 10:
        result.problems.append(f"... and {len(unknown) - 10} more words I don't know")

    state = DiscourseState()
    walker = Walker(model, world)
    resolver = Resolver(world, choices)
    flagged: set[tuple[int, int]] = set()
    for index, problem in pronouns_of_nothing(parsed.tokens):
        if problem not in result.problems:
            result.problems.append(problem)
        flagged.add((index, index + 1))
    repeated: set[int] = set()   # the clauses that are "do the same with ...", by index
    said_hand: str | None = None  # "use your left hand, pick up ...": the hand for the rest
    unplaced: list[tuple[int, str, tuple[int, int]]] = []  # puts that said nowhere: clause index
    for tree in parsed.trees:
        flagged |= _absent_objects(tree, world, result.problems)
        parents = {id(c): n for n in tree.walk() for c in n.children}
        resolver.parents = parents
        swapped: dict[str, str] = {}

        def on_clause(node: Node, best, grounded) -> None:
            nonlocal said_hand
            symbols_of = (lambda n: grounded.best(n).symbols)
            scopes = clause_scopes(best.symbols, best.order)
            if any(node.start <= s and e <= node.end for s, e in flagged):
                return
            verbs = [leaf.token.canonical for leaf in node.verb_leaves()]
            if verbs[:1] == ["go"]:
                side = next((leaf.token.canonical for leaf in node.leaves()
                             if leaf.token.canonical in ("left", "right")), None)
                resolver.focus_side = side or resolver.focus_side
                return
            same = verbs[:1] == ["do"] and any(leaf.token.canonical == "same"
                                               for leaf in node.leaves())
            again = (_the_same_with(node, grounded, result.clauses, world)
                     if same or (verbs[:1] == ["do"] and _does_that(node)) else None)
            if same and again is None:
                result.problems.append("I don't know what to do the same as: say what to "
                                       "pick up and where to put it")
                flagged.add((node.start, node.end))
                return
            if again is not None:
                # "do the same with the blue cube", "do that with ...", "repeat it for ..."
                scopes = again
                repeated.add(len(result.clauses))
            elif len(result.clauses) - 1 in repeated and (
                    _is_gerund(node) or _right_after(result.clauses[-1], node, parsed.tokens)):
                # "do the same with the other blue cube, putting it on the green cube" (or
                # "..., put it on the green cube"): the repeated steps go where this says
                placed = _put_elsewhere(result.clauses[-1].scopes, scopes)
                if placed is not None:
                    previous = result.clauses.pop()
                    words = " ".join(leaf.token.text for leaf in node.leaves())
                    result.clauses.append(Clause(placed, previous.hand,
                                                 f"{previous.phrase}, {words}",
                                                 (previous.span[0], node.end)))
                    return   # (the discourse has the cube picked and released already)
            if not scopes and WORD_CLASS.get(verbs[0] if verbs else "") != "WAIT":
                # a verb phrase around another inherits its scopes ("you want to remove ...")
                scopes = _inner_scopes(node, grounded)
            scopes = _not_onto_itself(scopes, resolver, swapped)
            missing = action_the_task_lacks(node, symbols_of, world)
            asked = any(node.start <= c.span.start and c.span.end <= node.end
                        for c in resolver.clarifications)
            if missing is None and not asked and not any(a == "pickup" for a, _ in scopes):
                missing = pick_of_nothing(node)
            if missing is not None:
                result.problems.append(missing)
                flagged.add((node.start, node.end))
                return
            scopes = scopes + _into_the_bin_said(verbs, scopes, state, world)
            nowhere = put_nowhere(node, verbs, scopes, world)
            if nowhere is not None and not asked:
                # unless a later clause puts it somewhere ("put the red piece and place it on
                # the blue one", as "lift" may be heard)
                unplaced.append((len(result.clauses), nowhere, (node.start, node.end)))
            hand = clause_hand(node, symbols_of) or _fronted_hand(node, parents, grounded)
            if verbs[:1] == ["use"] and not scopes and hand is not None:
                said_hand = hand   # a clause of its own, the "to" left out or misheard
            hand = hand or said_hand
            words = " ".join(leaf.token.text for leaf in node.leaves())
            result.clauses.append(Clause(scopes, hand, words, (node.start, node.end)))
            state.act(scopes)

        grounded = model.ground_tree(tree, world, state, on_clause=on_clause, walker=walker,
                                     on_noun_phrase=resolver)
        for node in tree.walk():
            if node.is_leaf:
                continue
            best = grounded.best(node)
            if maximal(node, parents, "NP"):
                words = [leaf.token.word for leaf in node.leaves()]
                for symbol in best.symbols:
                    if symbol[0] == "obj":
                        result.mentions.append((swapped.get(symbol[1], symbol[1]), words,
                                                node))
            if node.label in ("PP", "PP-MNR"):
                for symbol in best.symbols:
                    if symbol[0] == "region":
                        result.regions.append((symbol[1], symbol[2], node))
    for index, problem, span in unplaced:
        if not any(releases_what(clause.scopes, result.clauses[index].scopes)
                   for clause in result.clauses[index + 1:]):
            result.problems.append(problem)
            flagged.add(span)
    contradictions = _contradicted_sides(result.mentions, world)
    if flagged or contradictions:
        # Something the instruction needs is not on the table, or not where the user says: say
        # so, and do none of it.
        result.problems += contradictions
        result.clauses = []
    result.trees = parsed.trees
    seen: set = set()
    for clarification in resolver.clarifications:
        span = (clarification.span.start, clarification.span.end)
        if span not in seen:
            seen.add(span)
            result.clarifications.append(clarification)
    if result.clarifications and not result.problems:
        result.clauses = []   # ask first; act on nothing until it is clear
        return result
    result.clarifications = []
    result.steps = build_steps(result.clauses, world)
    refusals = impossible_steps(result.steps, world)
    two_hands = one_cube_in_two_hands([t.text for t in parsed.tokens], result.steps, world)
    refusals += [two_hands] if two_hands else []
    if refusals:
        result.problems += refusals
        result.steps = []
        return result
    result.guessed = guessed
    if not result.steps and not flagged and not contradictions:
        result.problems.append(NOTHING_TO_DO)
    return result


def _inner_scopes(clause: Node, grounded) -> list[tuple[str, str]]:
    for node in clause.walk():
        if node is not clause and not node.is_leaf and node.label == "VP":
            best = grounded.best(node)
            scopes = clause_scopes(best.symbols, best.order)
            if scopes:
                return scopes
    return []


def _not_onto_itself(scopes: list[tuple[str, str]], resolver: Resolver,
                     swapped: dict[str, str]) -> list[tuple[str, str]]:
    """A cube an indefinite picked out is never the one its clause puts it on: "put a green
    cube on the far green cube" takes the other green cube."""
    targets = {o for a, o in scopes if a in ("stack", "drop")}
    out = []
    for action, object_id in scopes:
        if action == "pickup" and object_id in targets and resolver.alternatives.get(object_id):
            other = next(o for o in resolver.alternatives[object_id] if o not in targets)
            swapped[object_id] = other
            object_id = other
        out.append((action, object_id))
    return out


def _the_same_with(clause: Node, grounded, clauses: list[Clause], world: World
                   ) -> list[tuple[str, str]] | None:
    """"Do the same with the blue cube": the clause before, with its cubes replaced by the
    cubes of that phrase ("put the blue cubes in the right bin and the red cube too": the red
    cube in their place, not in the place of one of them, the other moved twice)."""
    if not clauses:
        return None
    phrase = next((n for n in clause.walk() if not n.is_leaf and n.label == "NP"
                   and any(s[0] == "obj" and world.type_of(s[1]) == "cube"
                           for s in grounded.best(n).symbols)
                   and not any(leaf.token.canonical == "same" for leaf in n.leaves())
                   and not _is_that(n)), None)
    before = clauses[-1].scopes
    if phrase is None or not any(a == "pickup" for a, _ in before):
        return None
    new = sorted({s[1] for s in grounded.best(phrase).symbols
                  if s[0] == "obj" and world.type_of(s[1]) == "cube"})
    return [("pickup", cube) for cube in new] + [(a, o) for a, o in before if a != "pickup"]


def _into_the_bin_said(verbs: list[str], scopes: list[tuple[str, str]], state: DiscourseState,
                       world: World) -> list[tuple[str, str]]:
    """A verb of putting with no destination, in a scene with bins to drop into, after a bin was
    talked about ("when the left bin opens, drop it in"): the drop into that bin; nothing
    otherwise."""
    if (not tasks.get(world.task).releases_onto("bin") or not verbs or WORD_CLASS.get(verbs[0]) != "PUT"
            or releases_any(scopes)):
        return []
    bin_id = state.recent(set(world.of_type("bin")))
    return [("drop", bin_id)] if bin_id is not None else []


def _does_that(clause: Node) -> bool:
    """Whether the clause's object is "that", "this" or "it" ("do that with the red cube")."""
    return any(_is_that(n) for n in clause.walk())


def _is_that(node: Node) -> bool:
    return (not node.is_leaf and node.label == "NP" and len(node.leaves()) == 1
            and node.leaves()[0].token.canonical in ("that", "this", "it"))


def _is_gerund(clause: Node) -> bool:
    """A clause whose verb is a participle ("putting it on the green cube")."""
    verbs = clause.verb_leaves()
    return bool(verbs) and verbs[0].token.word.endswith("ing")


def _right_after(before: Clause, clause: Node, tokens) -> bool:
    """Whether ``clause`` follows the clause ``before`` with nothing but a comma or colon
    between them (not "then", "and", "after that", nor a new sentence)."""
    between = [t for t in tokens if before.span[1] <= t.index < clause.start]
    return all(t.how == "punctuation" and t.text in (",", ":", "-") for t in between)


def _put_elsewhere(repeated: list[tuple[str, str]], scopes: list[tuple[str, str]]
                   ) -> list[tuple[str, str]] | None:
    """A repeated clause's pickups with the releases of ``scopes`` instead of its own, when
    ``scopes`` moves the same cube (or only says where it goes); None otherwise."""
    pickups = [(a, o) for a, o in repeated if a == "pickup"]
    releases = [(a, o) for a, o in scopes if a in ("drop", "stack")]
    moved = [o for a, o in scopes if a == "pickup"]
    if len(pickups) != 1 or not releases or moved not in ([], [pickups[0][1]]):
        return None
    return pickups + releases


def _fronted_hand(clause: Node, parents: dict[int, Node], grounded) -> str | None:
    """A hand named before the clause, at the sentence's start ("With your left hand, ...")."""
    node = parents.get(id(clause))
    while node is not None:
        for child in node.children:
            if child.label == "PP-MNR":
                for symbol in grounded.best(child).symbols:
                    if symbol[0] == "region" and symbol[2].startswith("gripper_"):
                        return symbol[2].split("_", 1)[1]
        node = parents.get(id(node))
    return None


def _copula(tree: Node) -> tuple[Node, Node] | None:
    """The subject and the predicate of a sentence "it is the blue one", or None."""
    node = tree
    while node.children and len(node.children) <= 2 and node.label in ("ROOT", "S") \
            and not (len(node.children) == 3):
        inner = [c for c in node.children if not c.is_leaf]
        if len(inner) != 1:
            break
        node = inner[0]
    kids = node.children
    if (node.label == "S" and len(kids) == 3 and kids[0].label == "NP" and kids[1].is_leaf
            and kids[1].tag == "VBZ" and kids[2].label == "NP"):
        return kids[0], kids[2]
    return None


def _refinement_choices(result: Analysis, scene: Scene) -> list[Choice]:
    """Choices that a later sentence "it's the blue one" makes for an earlier unclear phrase."""
    out = []
    for tree in result.trees:
        parts = _copula(tree)
        if parts is None:
            continue
        subject, predicate = parts
        if [leaf.token.canonical for leaf in subject.leaves()] not in (["it"], ["that"]):
            continue
        words = " ".join(leaf.token.text for leaf in predicate.leaves())
        earlier = [c for c in result.clarifications if c.span.end <= subject.start]
        if earlier:
            asked = earlier[-1]
            out.append(Choice(start=asked.span.start, end=asked.span.end, answer=words,
                              candidates=[c.object for c in asked.candidates]))
            continue
        # a phrase the grounder settled on its own: the later words narrow it ("the cube
        # nearest the left bin" that is blue), every cube is a candidate again
        cubes = {o.id for o in scene.cubes}
        said = [node for object_id, _, node in result.mentions
                if node.end <= subject.start and object_id in cubes]
        outer = [n for n in said if not any(m is not n and m.start <= n.start and n.end <= m.end
                                            for m in said)]
        if outer:
            phrase = outer[-1]
            out.append(Choice(start=phrase.start, end=phrase.end, answer=words,
                              candidates=sorted(cubes)))
    return out


def _absent_objects(tree: Node, world: World, problems: list[str]) -> set[tuple[int, int]]:
    """Noun phrases that ask for a kind of object the table does not have; reported and
    returned as spans so that the clauses that use them are not acted on."""
    flagged: set[tuple[int, int]] = set()
    parents = {id(c): n for n in tree.walk() for c in n.children}
    for node in tree.walk():
        if node.is_leaf or not maximal(node, parents, "NP"):
            continue
        words = [leaf.token.word for leaf in node.leaves()]
        if any(w in _PRONOUNS for w in words) and len(words) == 1:
            continue
        colors = [w for w in words if w in COLOR_WORDS]
        cube_noun = any(w in CUBE_NOUNS for w in words)
        bin_noun = any(w in BIN_NOUNS for w in words)
        wanted_type = "cube" if cube_noun else "bin" if bin_noun else None
        missing = None
        if colors:
            color = colors[0]
            if color not in tasks.all_colors() or not any(world.color_of(c) == color
                                                     for c in world.cubes):
                noun = next((w for w in words if w in CUBE_NOUNS), "cube")
                missing = f"{'an' if color[0] in 'aeiou' else 'a'} {color} {noun}"
        if missing is None and wanted_type == "bin" and not world.bins:
            missing = f"a {next(w for w in words if w in BIN_NOUNS)}"
        if missing is None and wanted_type == "cube" and not world.cubes:
            missing = f"a {next(w for w in words if w in CUBE_NOUNS)}"
        if missing is not None:
            problems.append(f"I don't see {missing} (you said {' '.join(words)!r})")
            flagged.add((node.start, node.end))
    return flagged


def _contradicted_sides(mentions: list[tuple[str, list[str], Node]], world: World) -> list[str]:
    """Noun phrases whose side word is false of the object they must mean.

    "The red cube on your right" when the only red cube is on the robot's left, and "the middle
    bin" when the bins stand at the sides. Only a phrase about one object is judged (none with a
    second noun or a hand in it), a cube only when it is the one cube of its kind, so that
    "right" cannot be comparing candidates; "rightmost" always compares, and is never judged.
    """
    problems = []
    for object_id, _, node in mentions:
        words = [leaf.token.canonical for leaf in node.leaves()]
        nouns = [w for w in words if w in CUBE_NOUNS or w in BIN_NOUNS]
        if len(nouns) != 1 or any(WORD_CLASS.get(w) == "HAND" for w in words):
            continue
        said = " ".join(leaf.token.word for leaf in node.leaves())
        if world.type_of(object_id) == "bin":
            middle = next((w for w in words if WORD_CLASS.get(w) == "MID"), None)
            if middle is not None:
                problems.append(f"I don't see a {middle} {nouns[0]} (you said {said!r}): the "
                                f"bins are on my left and my right")
            continue
        side = next((w for w in words if w in ("left", "right")), None)
        color = next((w for w in words if w in COLOR_WORDS), None)
        kind = [c for c in world.cubes if color is None or world.color_of(c) == color]
        actual = world.side_of(object_id)
        if side is None or kind != [object_id] or actual not in ("left", "right") or actual == side:
            continue
        what = f"{color} {nouns[0]}" if color else nouns[0]
        problems.append(f"The {what} is on my {actual}, not my {side} (you said {said!r})")
    return problems


class GroundingFailed(RuntimeError):
    """The grounder itself failed (a bug, not the instruction's fault): a failure of the
    system, which the service answers as an ``internal`` error and the command line with
    status 1, never as an instruction not understood."""


def ground(text: str, world: Scene, model: DCGModel | None = None,
           choices: list[Choice] | tuple = ()) -> GroundReply:
    """Ground an instruction in a world: scopes, formulas, spec, Grounding Set, references;
    or, when a phrase fits several objects, the clarification questions to ask first.
    GroundingFailed when the grounder itself fails."""
    try:
        result = analyze(text, world, model, choices)
    except Exception as exc:
        log.exception("grounding failed")
        raise GroundingFailed(f"internal error while grounding: {exc}") from exc
    if result.clarifications:
        return GroundReply(task=world.task, clarifications=result.clarifications[:64])
    w = World(world)
    if result.nothing:
        return GroundReply(task=world.task, nothing_to_do=True,
                           plan=exclusions.nothing_sentence(result.exclusions, w)[:2000])
    scopes = [Scope(action=s.action, gripper=s.arm, object=s.object) for s in result.steps]
    spec = build_spec(result.steps, world, name=f"{world.name}: {' '.join(text.split())[:200]}") \
        if result.steps else None
    if spec is not None and result.exclusions:
        spec = exclusions.with_exclusions(spec, result.exclusions, world)
    if spec is not None and (foreign := foreign_propositions(spec, world)):
        # Never send a spec over variables the scene's sensors do not define.
        log.error("spec names propositions that are not sensors of %s: %s", world.name, foreign)
        raise GroundingFailed(f"internal error: the spec names propositions that are not "
                              f"sensors of the scene: {', '.join(foreign)}")
    formulas = [c for c in spec.conjuncts if c.section != "sys_init"] if spec else []
    mention_pairs = [(o, words) for o, words, _ in result.mentions]
    references = referring_expressions(w, mention_pairs)
    for step in result.steps:
        for object_id in (step.object, step.carried):
            if object_id is not None and object_id not in references:
                references.update(referring_expressions(w, [(object_id, [])]))
    grounding = _grounding_set(result, w, world, spec)
    problems = list(dict.fromkeys(result.problems))
    return GroundReply(task=world.task, scopes=scopes, formulas=formulas,
                       spec=spec if spec is not None else GroundReply(task=world.task).spec,
                       spec_text=write_spec(spec) if spec is not None else "",
                       grounding=grounding, references=references, problems=problems[:50],
                       plan=plan_sentence(result.steps, w)[:2000],
                       proposal="" if result.steps else result.proposal[:2000])


def _span(node: Node) -> Span:
    words = " ".join(leaf.token.text for leaf in node.leaves())
    return Span(start=node.start, end=node.end, words=words[:1000])


def _grounding_set(result: Analysis, world: World, scene: Scene, spec) -> GroundingSet:
    objects = []
    for object_id, _, node in result.mentions:
        relations = sorted({r for r in _relations_under(node)})
        color = world.color_of(object_id)
        objects.append(ObjectSymbol(id=object_id, type=world.type_of(object_id), color=color,
                                    relations=relations, span=_span(node)))
    # The hand a phrase names ("with your left hand") is in the scopes' grippers; common's
    # RegionType has no "with", so hand regions stay inside the grounder.
    regions = [RegionSymbol(region=r, object=o, span=_span(n)) for r, o, n in result.regions
               if r != "with"]
    action_names = {}
    if spec is not None:
        action_names = {v.name for v in spec.outputs if v.role == "action"}
    scope_symbols = []
    names = _step_names(result.steps, scene)
    for step, name in zip(result.steps, names):
        sensors = _sensors(step, scene)
        objects_of_action = [step.object] + ([step.carried] if step.carried else [])
        scope_symbols.append(ScopeSymbol(
            scope=Scope(action=step.action, gripper=step.arm, object=step.object),
            action=ActionSymbol(type=step.action, proposition=name if name in action_names
                                else f"{step.action}_{step.arm}", gripper=step.arm,
                                objects=objects_of_action),
            sensors=sensors,
            span=Span(start=step.span[0], end=step.span[1], words=step.phrase[:1000])))
    return GroundingSet(objects=objects, regions=regions, scopes=scope_symbols)


def _step_names(steps: list[Step], scene: Scene) -> list[str]:
    from services.grounder.templates import _Names
    names = _Names(steps, scene)
    return [names.action(s) for s in steps]


def _sensors(step: Step, scene: Scene) -> list[SensorSymbol]:
    if step.action == "drop":
        side = scene.get(step.object).side
        return [SensorSymbol(type="bin_clear", proposition=bin_clear(side),
                             objects=[step.object])]
    token = object_token(scene, step.object)
    families = tasks.get(scene.task).step(step.action).sensors()
    out = [SensorSymbol(type="observed", proposition=observed(token), objects=[step.object])]
    if "understack" in families:
        out.append(SensorSymbol(type="understack", proposition=understack(token),
                                objects=[step.object]))
    return out


def _relations_under(node: Node) -> list[str]:
    from services.grounder.lexicon import RELATION_WORDS
    return [RELATION_WORDS[leaf.token.canonical] for leaf in node.leaves()
            if leaf.token.canonical in RELATION_WORDS]
