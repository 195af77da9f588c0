"""Phrases the robot cannot decide alone: find them, ask about them, and read the answers.

A noun phrase that is an argument of a clause (what is picked up, where it goes) names one object
when it is singular. When its description — the type, colour and relations the model grounded,
and the object it rests on — fits several objects of the world and nothing in the discourse
decides (one of them mentioned before, one on the side the user sent the robot to: "go left and
get the red block"), a definite phrase ("the blue cube") is *ambiguous*: the grounder returns the
candidates and the robot asks. An indefinite one ("a blue cube", "one red") may be any of them: the
most likely one is taken, but never the cube the same clause puts it on ("put a green cube on the
far green cube" takes the other green cube). A phrase that points back at nothing ("the other one",
"it" before anything was mentioned) has *no referent*: the robot asks too.

The user's answer ("the one on your left", "the second one", "the red one", "the one nearest
you") is read against the candidates only (``which_answers``); an answer that fits several
narrows the candidates and the robot asks again, one that fits none is said and the question
repeated (``Clarification.reason``), and the next answer is read, not the old one again.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from common.grounding import Span
from common.messages import Choice, Clarification
from services.grounder.cyk import Node
from services.grounder.discourse import PLURAL_WORDS, DiscourseState
from services.grounder.features import rank_of
from services.grounder.lexicon import BIN_NOUNS, COLOR_WORDS, CUBE_NOUNS, ORDINALS, WORD_CLASS
from services.grounder.model import Solution, referent_leaves
from services.grounder.symbols import World, extremes, holds
from services.grounder.tagger import Token

from services.grounder.which_answers import (_BACKWARD, _FAR_WORDS, _NEAR_WORDS, _RELATION_OF,
                                             _SAME_DISTANCE, _ABSOLUTE_RELATIONS, distinguish,
                                             ordered, resolve_answer)

_INDEFINITE = {"a", "an", "any", "some", "another", "one", "1"}
# a count says plural too, when asking which objects a phrase names
_PLURAL_WORDS = PLURAL_WORDS | {"two", "three", "four", "2", "3", "4"}


def is_plural(node: Node) -> bool:
    words = [leaf.token.canonical for leaf in referent_leaves(node)]
    tags = [leaf.tag for leaf in referent_leaves(node)]
    coordinated = any(c.is_leaf and c.tag in ("CC", ",") for c in node.children)
    return coordinated or "NNS" in tags or any(w in _PLURAL_WORDS for w in words)


def _pronoun(node: Node) -> bool:
    """A noun phrase that is a pronoun: the user or the robot ("can you ...", "I want ..."),
    or "it", which the discourse resolves (and with nothing before it, the spec explains)."""
    return all(leaf.tag == "PRP" and leaf.token.canonical != "one" for leaf in node.leaves())


# Words that stand for things said before ("put them in the left bin") ...
_PLURAL_PRONOUNS = frozenset({"them", "those", "these"})
# ... and the words that say them: with none of these before it, "them" stands for nothing.
_ANTECEDENTS = CUBE_NOUNS | BIN_NOUNS | COLOR_WORDS | {"everything", "anything", "one", "ones",
                                                         "cubes", "blocks", "bins"}


def pronouns_of_nothing(tokens: Sequence[Token]) -> list[tuple[int, str]]:
    """The plural pronouns with nothing said before them that they could stand for, each with
    what to say: "put them in the right bin", "put all of them in the left bin". The model
    would ground such a "them" to one cube or none, and the robot would do another task than
    the one meant; it asks instead. "those" and "these" before a noun are no pronouns ("put
    those cubes ...")."""
    out = []
    for k, token in enumerate(tokens):
        if token.canonical not in _PLURAL_PRONOUNS:
            continue
        after = next((t for t in tokens[k + 1:] if t.how != "punctuation"), None)
        if token.canonical != "them" and after is not None and after.canonical in _ANTECEDENTS:
            continue
        # ("one of them": its "one" is the pronoun's part, not a thing said before it)
        if not any(t.canonical in _ANTECEDENTS and not (
                t.canonical == "one" and j + 1 < k and tokens[j + 1].canonical == "of")
                for j, t in enumerate(tokens[:k])):
            out.append((token.index, f"I can't tell which cubes you mean by {token.text!r}: "
                                     f"say which"))
    return out


# Noun phrases that name no object on the table: the robot spoken to ("hey robot, ..."), a
# demonstrative standing for what was just done ("after that, ..."), and "do the same".
_NOT_AN_OBJECT = frozenset({"robot", "that", "this", "same"})


def _names_no_object(node: Node) -> bool:
    if all(leaf.token.canonical in _NOT_AN_OBJECT or leaf.tag in ("DT", ",")
           for leaf in node.leaves()):
        return True
    # "that for the other blue cube" ("do that for ..."): what was done, not an object
    head, *rest = node.children or [node]
    return (len(rest) == 1 and head.label == "NP" and _names_no_object(head)
            and rest[0].label in ("PP", "PP-MNR")
            and rest[0].leaves()[0].token.canonical in ("for", "with"))


def is_indefinite(node: Node) -> bool:
    first = node.leaves()[0].token.canonical
    return first in _INDEFINITE


def is_argument(node: Node, parents: dict[int, Node]) -> bool:
    """Whether a noun phrase is what a clause acts on or where it puts it (not a description
    inside another noun phrase, which that phrase's own reference settles)."""
    parent = parents.get(id(node))
    while parent is not None and parent.label == "NP" and any(
            c.is_leaf and c.tag in ("CC", ",") for c in parent.children):
        node, parent = parent, parents.get(id(parent))
    if parent is None:
        return False
    if parent.label in ("VP", "S"):
        return True
    if parent.label in ("PP",):
        grand = parents.get(id(parent))
        return grand is not None and grand.label == "VP"
    return False


def _is_place(pp: Node) -> bool:
    """A prepositional phrase about a place, not an object ("on left side", "in the middle")."""
    leaves = [leaf for leaf in pp.leaves()]
    return (any(leaf.label == "NN-LOC" for leaf in leaves)
            and not any(leaf.token.canonical in CUBE_NOUNS or leaf.token.canonical in BIN_NOUNS
                        or leaf.token.canonical in ("box", "one") for leaf in leaves)
            and not any(leaf.token.canonical == "of" for leaf in leaves))


def _measured_from_another(node: Node) -> bool:
    """Whether a superlative in the phrase is measured from another object ("the cube nearest
    the left bin", "closest to the red one"), not from the robot."""
    for n in node.walk():
        if n.is_leaf or n.label != "ADJP":
            continue
        for child in n.children:
            if not child.is_leaf and child.label in ("PP", "NP"):
                inner = [leaf.token.canonical for leaf in child.leaves()]
                if not any(w in ("you", "me", "robot") for w in inner):
                    return True
    return False




def landmark_of(node: Node) -> tuple[Node, Node, str] | None:
    """``(head, landmark, way)`` of a phrase placed by its distance to another object: "the cube
    nearest the left bin" is (the cube, the left bin, "near"); "the blue cube farthest from the
    red cube" is (the blue cube, the red cube, "far"). None for any other phrase, and for one
    measured from the robot ("closest to you")."""
    children = [c for c in node.children if not c.is_leaf]
    if len(children) < 2 or children[0].label != "NP":
        return None
    head = children[0]
    for child in children[1:]:
        if child.label not in ("ADJP", "PP"):
            continue
        words = [leaf.token.canonical for leaf in child.leaves()]
        way = "near" if words[0] in _NEAR_WORDS else "far" if words[0] in _FAR_WORDS else None
        if way is None:
            continue
        inner = [n for n in child.walk() if not n.is_leaf and n.label == "NP"]
        if not inner or all(leaf.tag == "PRP" for leaf in inner[-1].leaves()):
            return None
        return head, inner[-1], way
    return None


def resting_phrase(node: Node) -> tuple[Node, Node] | None:
    """``(head, below)`` of a phrase that names a cube by what it rests on: "the cube which is
    sitting on the green one" is (the cube, the green one); None for any other phrase."""
    children = [c for c in node.children if not c.is_leaf]
    if len(children) < 2 or children[0].label != "NP":
        return None
    for child in children[1:]:
        if child.label != "PP" or child.children[0].token is None:
            continue
        if child.children[0].token.canonical not in ("on", "onto", "atop", "upon"):
            continue
        inner = [c for c in child.children if not c.is_leaf and c.label == "NP"]
        if len(inner) == 1 and not _is_place(child):
            return children[0], inner[0]
    return None


def _described_by_clause(node: Node, parents: dict[int, Node]) -> list[Node]:
    """Places attached to the clause of a picking verb that describe its object ("remove one
    red block on left side")."""
    parent = parents.get(id(node))
    if parent is None or parent.label != "VP":
        return []
    verbs = [c.token.canonical for c in parent.children if c.is_leaf and c.tag == "VB"]
    clause = parent
    while not verbs and parents.get(id(clause)) is not None \
            and parents[id(clause)].label == "VP":
        clause = parents[id(clause)]
        verbs = [c.token.canonical for c in clause.children if c.is_leaf and c.tag == "VB"]
    if not verbs or WORD_CLASS.get(verbs[0]) != "PICK":
        return []
    out = []
    node_up: Node | None = parent
    while node_up is not None and node_up.label == "VP":
        out += [c for c in node_up.children if not c.is_leaf and c.label == "PP-LOC"]
        node_up = parents.get(id(node_up))
    return out


def fitting(world: World, pool: list[str], relations: list[str], ordinal: int | None = None,
            direction: str = "LEFT", resting_on: list[str] = ()) -> list[str]:
    """The objects of ``pool`` a description fits: every relation holds (a side word among
    several on that side means the one farthest that way: "the left red cube"), the ordinal's
    rank, and resting on one of ``resting_on``."""
    out = list(pool)
    if resting_on:
        out = [o for o in out if world.rests_on(o) in resting_on]
    # where things are first, then which of those is the most so: "the nearest blue cube on
    # your right" is the nearest of the right ones
    absolute = [r for r in relations if r in _ABSOLUTE_RELATIONS]
    compared = [r for r in relations if r not in _ABSOLUTE_RELATIONS]
    for relation in absolute + compared:
        if ordinal is not None and relation in ("left", "right"):
            continue
        if relation in ("left", "right"):
            most = "leftmost" if relation == "left" else "rightmost"
            side = [o for o in out if holds(world, relation, o, out)]
            out = side if len(side) <= 1 or compared \
                else [o for o in side if holds(world, most, o, side)]
        elif relation == "center":
            middle = [o for o in out if holds(world, "center", o, out)]
            out = middle or [o for o in out if holds(world, "innermost", o, out)]
        elif relation in _ABSOLUTE_RELATIONS:
            out = [o for o in out if holds(world, relation, o, out)]
        elif len(out) > 1:
            # (a superlative of one object is that object: the one red cube is the rightmost;
            # of several at one distance, all of them, to ask about)
            out = extremes(world, relation, out)
    if ordinal is not None:
        out = [o for o in out if rank_of(world, o, out, direction) == ordinal]
    return out


@dataclass
class _Description:
    """What a noun phrase says of its referent, read from its grounding and its words."""

    types: set
    colors: set
    relations: list
    ordinal: int | None
    direction: str
    resting_on: list
    backward: bool      # "the other one", "it": points at something said before
    last: bool = False  # "the last blue block": the one left, once others were dealt with
    one: bool = False   # "the other one": the noun is the one said before
    same: bool = False  # "the same bin": the one said before

    relative: bool = False   # "nearest the left bin": measured from another object

    @classmethod
    def of(cls, node: Node, solution: Solution, children: list[Solution],
           extra: list[Node] = ()) -> "_Description":
        """From the phrase's own words (and ``extra`` phrases that describe it, such as a
        place after the verb: "remove one red block on left side"), with the annotation's
        meaning of each relation word; types and colours also from the model's grounding."""
        leaves = referent_leaves(node) + [leaf for n in extra for leaf in referent_leaves(n)]
        words = [leaf.token.canonical for leaf in leaves]
        types = {s[1] for s in solution.visible if s[0] == "type"}
        for w in words:
            if w in CUBE_NOUNS:
                types.add("cube")
            elif w in BIN_NOUNS:
                types.add("bin")
        colors = {s[1] for s in solution.visible if s[0] == "color"}
        colors |= {w for w in (leaf.token.word for leaf in leaves) if w in COLOR_WORDS}
        relations = list(dict.fromkeys(_RELATION_OF[w] for w in words if w in _RELATION_OF))
        ordinals = [ORDINALS[w] for w in words if w in ORDINALS]
        sides = [WORD_CLASS[w] for w in words if WORD_CLASS.get(w) in ("LEFT", "RIGHT", "NEAR",
                                                                        "FAR")]
        # "the cube on the red one"; "the cube off (from) the red one" is on it until moved
        resting = [s[2] for child in children for s in child.symbols
                   if s[0] == "region" and s[1] in ("on", "from")]
        # "the other one" needs one said before; a bare "it" with none is left to the spec
        # (a drop of nothing picked up is the paper's unsatisfiable instruction)
        backward = any(w in _BACKWARD for w in words)
        relative = any(_measured_from_another(n) for n in [node, *extra]) \
            or landmark_of(node) is not None
        last = not ordinals and any(w in ("last", "final") for w in words)
        return cls(types, colors, relations, ordinals[0] if ordinals else None,
                   sides[0] if sides else "LEFT", resting, backward, relative=relative,
                   last=last, one="one" in words, same="same" in words)

    def pool(self, world: World, type_hint: str | None) -> list[str]:
        types = self.types or ({type_hint} if type_hint else {"cube"})
        return [o for o in world.ids if world.type_of(o) in types and world.type_of(o) != "gripper"
                and (not self.colors or world.color_of(o) in self.colors)]


@dataclass
class Resolver:
    """The noun-phrase hook of ``DCGModel.ground_tree``: applies the user's choices, settles
    indefinites, and collects what must be asked."""

    world: World
    choices: list[Choice] = field(default_factory=list)
    parents: dict[int, Node] = field(default_factory=dict)
    child_solutions: dict[int, list[Solution]] = field(default_factory=dict)
    clarifications: list[Clarification] = field(default_factory=list)
    # Indefinites settled to one of several objects: the object -> the others it could be.
    alternatives: dict[str, list[str]] = field(default_factory=dict)
    focus_side: str | None = None

    def __call__(self, node: Node, beam: list[Solution], state: DiscourseState,
                 grounded=None) -> list[Solution]:
        if grounded is not None:
            self.child_solutions[id(node)] = [grounded.best(c) for c in node.children
                                              if not c.is_leaf]
        best = beam[0]
        objects = [s[1] for s in best.symbols if s[0] == "obj"]
        if not is_argument(node, self.parents) or is_plural(node) or _pronoun(node) \
                or _names_no_object(node):
            return beam
        if objects and all(self.world.type_of(o) == "gripper" for o in objects):
            return beam
        places = [c for c in node.children if c.label == "PP" and _is_place(c)]
        description = _Description.of(node, best, self._children(node),
                                      _described_by_clause(node, self.parents) + places)
        type_hint = self.world.type_of(objects[0]) if objects else None
        pool = description.pool(self.world, type_hint)
        mine = [c for c in self.choices if (c.start, c.end) == (node.start, node.end)]
        if mine:
            return self._apply_choices(node, beam, mine, description, grounded)
        earlier = [o for o in state.mentioned + state.picked if o in pool]
        said_last = state.recent(pool) if description.same else None
        if said_last is not None:
            # "the same bin": the one of its kind talked about last
            return [_only(best, said_last)] + beam[1:]
        if (description.backward or description.last) and earlier:
            # "the other one", "the last blue block": one of those not dealt with yet
            left = [o for o in pool if o not in earlier]
            if len(left) > 1 and not description.colors and description.one:
                # "the other one" after "the blue cube": the other blue cube
                same = [o for o in left if self.world.color_of(o) ==
                        self.world.color_of(earlier[-1])]
                left = same or left
            if len(left) == 1 and not description.relations:
                return [_only(best, left[0])] + beam[1:]
            if len(left) > 1 and description.one and not description.relations:
                # "the other one" after "the red cubes", with two blue cubes left: one of them,
                # which is not said (the model took both)
                self._ask(node, "no_referent", left)
            return beam
        if description.backward:
            if not pool:
                return beam
            if len(pool) == 1:
                return [_only(best, pool[0])]
            self._ask(node, "no_referent", pool)
            return beam
        if description.relative:
            return self._by_distance(node, beam, grounded) or beam
        fits = fitting(self.world, pool, description.relations, description.ordinal,
                       description.direction, description.resting_on)
        if not fits and (joint := self._on_one_of(node, pool, grounded)) is not None:
            # what it rests on is one of several ("the cube sitting on the green one" with two
            # green cubes): the cubes resting on any of them
            fits = joint
            if len(fits) == 1:
                return [_only(best, fits[0])] + beam[1:]
        if not fits and description.relations:
            # the words' place is false of every candidate: when only one object has the
            # phrase's kind, it is the one meant, and the grounder says the place is wrong
            # ("the red cube on your right" when the one red cube is on the left)
            kind = fitting(self.world, pool, [], None, "LEFT", description.resting_on)
            if len(kind) == 1:
                return [_only(best, kind[0])] + beam[1:]
        if not objects and not fits and pool and description.types == {"bin"}:
            # a bin the model settled on none of: its likeliest, so that what is wrong with
            # the words can be said ("the middle bin": the bins are at the sides)
            likeliest = next((o for _, o in best.scores if o in pool), pool[0])
            return [_only(best, likeliest)] + beam[1:]
        if len(fits) < 2:
            if len(fits) == 1 and objects != fits:
                # the words pick out one object: that one ("the fourth blue block")
                return [_only(best, fits[0])] + beam[1:]
            return beam
        decided = self._decided(fits, state)
        if decided is not None:
            return [_only(best, decided)] + beam[1:]
        possible = self._possible_destinations(node, fits, state)
        if len(possible) == 1:  # the others rest on the cube being moved
            return [_only(best, possible[0])] + beam[1:]
        if is_indefinite(node):
            chosen = next((o for _, o in best.scores if o in fits), fits[0])
            self.alternatives[chosen] = [o for o in fits if o != chosen]
            return [_only(best, chosen)] + beam[1:]
        self._ask(node, "ambiguous", fits)
        return beam

    def _possible_destinations(self, node: Node, fits: list[str], state: DiscourseState
                               ) -> list[str]:
        """When ``node`` is where a clause puts a cube ("... on the blue cube"), the ``fits``
        it can be put on: not the cube itself, nor one resting on it (directly or up its
        tower) — "put the red cube on the blue cube" when one blue cube sits on the red one
        means the other. Otherwise ``fits`` as they are."""
        parent = self.parents.get(id(node))
        if parent is None or parent.label != "PP" or not any(
                c.is_leaf and c.token.canonical in ("on", "onto", "atop", "upon")
                for c in parent.children):
            return fits
        moved = state.recent(set(self.world.of_type("cube")) - set(fits))
        if moved is None:
            return fits

        def above_moved(cube: str) -> bool:
            seen = set()
            while cube is not None and cube not in seen:
                if cube == moved:
                    return True
                seen.add(cube)
                cube = self.world.rests_on(cube)
            return False
        return [o for o in fits if not above_moved(o)]

    def _by_distance(self, node: Node, beam: list[Solution], grounded) -> list[Solution] | None:
        """The one object of the head's kind nearest (farthest from) the landmark; a question
        when several are equally near; None when the phrase is not of that form."""
        winners = self._nearest(node, grounded)
        if winners is None:
            return None
        if len(winners) == 1 or is_indefinite(node):
            return [_only(beam[0], winners[0])] + beam[1:]
        self._ask(node, "ambiguous", winners)
        return beam

    def _nearest(self, node: Node, grounded, among: list[str] | None = None
                 ) -> list[str] | None:
        """The objects of the head's kind (of ``among``, if given) nearest the phrase's landmark
        (farthest from it), equally near; None when the phrase has no landmark."""
        mark = landmark_of(node)
        if mark is None or grounded is None:
            return None
        head, inner, way = mark
        landmarks = [s[1] for s in grounded.best(inner).symbols if s[0] == "obj"]
        if len(landmarks) != 1 or self.world.position(landmarks[0]) is None:
            return None
        here = self.world.position(landmarks[0])
        words = [leaf.token.canonical for leaf in referent_leaves(head)]
        kind = "bin" if any(w in BIN_NOUNS for w in words) else "cube"
        colors = {leaf.token.word for leaf in referent_leaves(head)} & COLOR_WORDS
        pool = [o for o in (among if among is not None else self.world.ids)
                if self.world.type_of(o) == kind and o != landmarks[0]
                and self.world.position(o) is not None
                and (not colors or self.world.color_of(o) in colors)]
        if not pool:
            return None
        sign = 1.0 if way == "near" else -1.0

        def distance(o: str) -> float:
            x, y = self.world.position(o)
            return sign * ((x - here[0]) ** 2 + (y - here[1]) ** 2) ** 0.5

        best_distance = min(distance(o) for o in pool)
        return [o for o in pool if distance(o) - best_distance < _SAME_DISTANCE]

    def _on_one_of(self, node: Node, pool: list[str], grounded) -> list[str] | None:
        parts = resting_phrase(node)
        if parts is None or grounded is None:
            return None
        head, below = parts
        below_description = _Description.of(below, grounded.best(below), [])
        under = fitting(self.world, below_description.pool(self.world, "cube"),
                        below_description.relations, below_description.ordinal,
                        below_description.direction)
        head_colors = {leaf.token.word for leaf in referent_leaves(head)} & COLOR_WORDS
        return [o for o in pool if self.world.rests_on(o) in under
                and (not head_colors or self.world.color_of(o) in head_colors)] or None

    def _children(self, node: Node) -> list[Solution]:
        return self.child_solutions.get(id(node), [])

    def _decided(self, fits: list[str], state: DiscourseState) -> str | None:
        """The one of ``fits`` that the discourse points at: mentioned before, or alone on the
        side the user sent the robot to."""
        mentioned = [o for o in fits if o in state.mentioned]
        if len(mentioned) == 1:
            return mentioned[0]
        if self.focus_side is not None:
            side = [o for o in fits if self.world.side_of(o) == self.focus_side]
            if len(side) == 1:
                return side[0]
        return None

    def _apply_choices(self, node: Node, beam: list[Solution], mine: list[Choice],
                       description: "_Description", grounded=None) -> list[Solution]:
        remaining: list[str] = []
        taken: list[str] = []
        for choice in mine:
            offered = [o for o in choice.candidates if o in self.world.ids]
            remaining = [o for o in (remaining or offered) if o in offered] or offered
            if taken and len(remaining) == 1:
                remaining = offered   # a later answer about the same phrase: "not that one"
            picked = resolve_answer(self.world, choice.answer, remaining, taken)
            if len(picked) == 1:
                taken = remaining = picked
                continue
            if not picked and choice is not mine[-1]:
                continue   # an answer that fitted none was asked again: the next one answers
            if not picked:
                self._ask(node, "fits_none", remaining, answer=choice.answer)
                return beam
            remaining = picked
        if len(remaining) > 1:
            # the answer and the phrase's own words together ("the cube nearest the left bin"
            # and "it's the blue one": the blue cube nearest the left bin)
            both = self._nearest(node, grounded, remaining)
            if both is None and (description.relations or description.ordinal is not None):
                both = fitting(self.world, remaining, description.relations,
                               description.ordinal, description.direction,
                               description.resting_on)
            remaining = both if both else remaining
        if len(remaining) == 1:
            return [_only(beam[0], remaining[0])]
        self._ask(node, "still_ambiguous", remaining)
        return beam

    def _ask(self, node: Node, reason: str, candidates: list[str], answer: str = "") -> None:
        words = " ".join(leaf.token.text for leaf in node.leaves())
        in_order = ordered(self.world, candidates)
        self.clarifications.append(Clarification(
            reason=reason, span=Span(start=node.start, end=node.end, words=words[:1000]),
            kind=kind_words(self.world, node, in_order), answer=answer[:2000],
            candidates=distinguish(self.world, in_order)))


def _only(solution: Solution, object_id: str) -> Solution:
    """The solution with ``object_id`` as its one object."""
    others = {s for s in solution.symbols if s[0] == "obj" and s[1] != object_id}
    symbols = (solution.symbols - others) | {("obj", object_id)}
    visible = (solution.visible - others) | {("obj", object_id)}
    order = tuple(o for o in solution.order if ("obj", o) not in others)
    if object_id not in order:
        order = order + (object_id,)
    return Solution(frozenset(symbols), frozenset(visible), solution.logp, order,
                    solution.scores)


def kind_words(world: World, node: Node, candidates: list[str]) -> str:
    """What the candidates all are, in the user's noun where they used one: "blue block"."""
    from services.grounder.references import NOUNS
    words = [leaf.token.word for leaf in node.leaves()]
    noun = next((w for w in words if w in NOUNS and w != "one"), None)
    types = {world.type_of(o) for o in candidates}
    colors = {world.color_of(o) for o in candidates}
    kind = types.pop() if len(types) == 1 else "object"
    noun = noun or kind
    if len(colors) == 1 and None not in colors:
        return f"{colors.pop()} {noun}"
    return noun
