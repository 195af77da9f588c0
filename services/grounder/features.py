"""Features of the DCG factors: (phrase, candidate symbol, children's groundings, world).

Every feature is a conjunction of a descriptor of the candidate symbol ("scope=drop|bin") with a
piece of evidence: a word or tag of the phrase ("v=put", "p=into"), a relation between the
candidate and the children's groundings ("cobj=same", "ccolor=mismatch"), a spatial relation
computed from the world's geometry ("rel=leftmost|True"), or the discourse state ("d=other|m=True").
The model learns one weight per conjunction; nothing here says what a word means.
"""

from __future__ import annotations

from dataclasses import dataclass

from services.grounder.discourse import DISCOURSE_WORDS, PLURAL_WORDS, DiscourseState
from services.grounder.lexicon import ORDINALS, WORD_CLASS
from services.grounder.symbols import Symbol, World, holds

PROPERTY_KINDS = ("type", "color", "rel")
# Relations of an object's place computed from the scene's geometry for the class features.
GEOMETRIC_RELATIONS = ("left", "right", "center", "leftmost", "rightmost", "innermost",
                       "outermost", "front", "back", "top", "bottom", "above")
# The lexicon's classes of words about places (``lexicon.WORD_CLASS``).
SPATIAL_CLASSES = frozenset({"NEAR", "FAR", "MID", "OUT", "TOP", "BOTTOM", "LEFT", "RIGHT"})
# Phrases whose groundings carry their children's properties up (see ``visible``).
CARRYING_LABELS = ("NP", "NP-LOC", "PP-LOC", "ADJP")


@dataclass
class NodeView:
    """What the features of one phrase read: its label, its own words, its children."""

    label: str
    words: list[str]          # canonical words of the phrase's own leaves (not its children's)
    tags: list[str]           # Penn Treebank tags of those leaves
    subtree_words: list[str]  # canonical words of every leaf under the phrase
    children: list[tuple[str, frozenset]]  # (label, visible symbols) of child phrases
    grammar_tags: list[str] = ()   # the grammar's tags of the own leaves (``VB-PUT``, ``NN-LOC``)
    subtree_tags: list[str] = ()   # Penn Treebank tags of every leaf under the phrase
    context: str = ""              # where the phrase sits: its parent's label, and for a noun
    #                                phrase inside one whether it is a conjunct or is modified
    ref_words: list[str] = ()      # canonical words that describe the phrase's own referent:
    #                                the subtree without its regions, clauses and conjuncts


def lexical_evidence(view: NodeView, task: str) -> list[str]:
    """Candidate-independent evidence of a phrase: its label, words, verb, prepositions."""
    out = [f"L={view.label}"]
    if view.context:
        out.append(f"P={view.context}")
    for word, tag, gtag in zip(view.words, view.tags, view.grammar_tags or view.tags):
        out.append(f"w={word}")
        out.append(f"w={word}|{task}")
        word_class = WORD_CLASS.get(word)
        if word_class is not None:
            # the lexicon's class shares weights among near-synonyms ("nearest", "closest")
            out.append(f"k={word_class}")
            out.append(f"k={word_class}|{gtag}")
        if gtag != tag:
            out.append(f"g={gtag}")
        if tag == "VB":
            out.append(f"v={word}")
        elif tag in ("IN", "TO"):
            out.append(f"p={word}")
        elif tag == "RP":
            out.append(f"prt={word}")
    if view.tags and view.tags[0] == "PRP":
        out.append("pron")
    for label, symbols in view.children:
        out.append(f"C={label}")
        for symbol in symbols:
            if symbol[0] == "rel":
                out.append(f"crel={symbol[1]}")
            elif symbol[0] == "region" and symbol[1] == "with":
                out.append("chand")
    if "top" in view.words and "of" in view.words:
        out.append("p=on_top_of")
    return out


class Children:
    """The children's groundings, split by kind, for the relational features."""

    def __init__(self, view: NodeView):
        self.types: set[str] = set()
        self.colors: set[str] = set()
        self.rels: list[str] = []
        self.objs: set[str] = set()
        self.np_objs: set[str] = set()
        self.regions: list[tuple[str, str]] = []
        self.loc_rels: list[str] = []
        self.scopes: set[tuple[str, str]] = set()
        # a coordination ("the red cube and the blue cube") means every conjunct's objects
        self.coordinated = (sum(1 for label, _ in view.children if label == "NP") > 1
                            and any(t in ("CC", ",") for t in view.tags))
        for label, symbols in view.children:
            for symbol in symbols:
                kind = symbol[0]
                if self.coordinated and label == "NP" and kind in PROPERTY_KINDS:
                    continue   # each conjunct has resolved its own description
                if kind == "type":
                    self.types.add(symbol[1])
                elif kind == "color":
                    self.colors.add(symbol[1])
                elif kind == "rel":
                    self.rels.append(symbol[1])
                    if label == "PP-LOC":
                        self.loc_rels.append(symbol[1])
                elif kind == "obj":
                    self.objs.add(symbol[1])
                    if label == "NP":
                        self.np_objs.add(symbol[1])
                elif kind == "region":
                    self.regions.append((symbol[1], symbol[2]))
                elif kind == "scope":
                    self.scopes.add((symbol[1], symbol[2]))
        self.discourse_words = [w for w in view.subtree_words if w in DISCOURSE_WORDS]
        self.plural = (any(w in PLURAL_WORDS for w in view.subtree_words)
                       or "NNS" in view.subtree_tags)
        # the words of the phrase's own noun phrase and their classes, for geometry features
        own = view.ref_words or view.subtree_words
        self.word_classes = sorted({WORD_CLASS[w] for w in own if w in WORD_CLASS})
        # "the third red cube from the right": the rank asked for, and from which side
        ordinals = [ORDINALS[w] for w in own if w in ORDINALS]
        self.ordinal = ordinals[0] if ordinals else None
        direction = [WORD_CLASS[w] for w in own if WORD_CLASS.get(w) in _ORDER_KEYS]
        self.direction = direction[0] if direction else "LEFT"


def _true_relations(world: World, object_id: str, pool: list[str]) -> list[str]:
    """The geometric relations that hold of an object among ``pool`` (cached on the world)."""
    cache = world.__dict__.setdefault("_relation_cache", {})
    key = (object_id, tuple(pool))
    if key not in cache:
        cache[key] = [r for r in GEOMETRIC_RELATIONS if holds(world, r, object_id, pool)]
    return cache[key]


# How an ordinal counts, by the class of the side word with it: "from the left" (the
# default: "the fourth blue block" counts as one reads, from the robot's left), "from the
# right", "closest" (from the robot), "farthest".
_ORDER_KEYS = {"LEFT": lambda p: -p[1], "RIGHT": lambda p: p[1], "NEAR": lambda p: p[0],
               "FAR": lambda p: -p[0]}
# Relations that hold of an object alone; a superlative beside them compares only the objects
# they hold of ("the nearest blue cube on your right": the right ones, then the nearest).
_ABSOLUTE = ("left", "right", "center", "top", "bottom", "above")


def rank_of(world: World, object_id: str, pool: list[str], direction: str) -> int | None:
    """The 1-based place of an object among ``pool`` counted from ``direction``."""
    placed = [i for i in pool if world.position(i) is not None]
    if object_id not in placed:
        return None
    key = _ORDER_KEYS[direction]
    ordered = sorted(placed, key=lambda i: (key(world.position(i)), i))
    return ordered.index(object_id) + 1


def _object_evidence(world: World, object_id: str, kids: Children,
                     state: DiscourseState) -> list[str]:
    """Evidence that an object is what the children's properties and the discourse describe."""
    out: list[str] = []
    otype = world.type_of(object_id)
    color = world.color_of(object_id)
    if kids.types:
        out.append("ctype=match" if otype in kids.types else "ctype=mismatch")
    else:
        out.append("ctype=none")
    if kids.colors:
        out.append("ccolor=match" if color in kids.colors else "ccolor=mismatch")
    else:
        out.append("ccolor=none")
    pool = [i for i in world.ids if world.type_of(i) == otype
            and (not kids.colors or world.color_of(i) in kids.colors)]
    absolute = [r for r in kids.rels if r in _ABSOLUTE]
    narrowed = [i for i in pool if all(holds(world, r, i, pool) for r in absolute)] \
        if absolute and len(absolute) < len(kids.rels) else pool
    for relation in kids.rels:
        if kids.ordinal is not None and relation in ("left", "right"):
            continue   # the side an ordinal counts from, not where the object is
        among = pool if relation in _ABSOLUTE else narrowed
        out.append(f"rel={relation}|{holds(world, relation, object_id, among)}")
        if relation in ("left", "right"):
            most = "leftmost" if relation == "left" else "rightmost"
            out.append(f"relx={relation}|{holds(world, most, object_id, pool)}")
    if kids.ordinal is not None:
        rank = rank_of(world, object_id, pool, kids.direction)
        out.append(f"ord|match={rank == kids.ordinal}")
        out.append(f"ord={kids.direction}|match={rank == kids.ordinal}")
    # Geometry read straight from the words' lexical classes: which relations hold of the
    # object among those of its kind and color, crossed with each class in the phrase. The
    # model learns which class goes with which relation ("NEAR" with front).
    if kids.word_classes and world.position(object_id) is not None:
        true_relations = _true_relations(world, object_id, narrowed)
        for word_class in kids.word_classes:
            if word_class in SPATIAL_CLASSES and not (kids.ordinal is not None
                                                      and word_class in _ORDER_KEYS):
                for relation in true_relations:
                    out.append(f"wk={word_class}|{relation}")
    consistent = ((not kids.types or otype in kids.types)
                  and (not kids.colors or color in kids.colors))
    out.append(f"consistent={consistent}|n={min(len(pool), 3)}")
    if kids.objs:
        out.append("cobj=same" if object_id in kids.objs else "cobj=other")
        out.append(f"cobj={object_id in kids.objs}|coord={kids.coordinated}")
    for region, other in kids.regions:
        if region == "on":
            out.append(f"creg=on|{world.rests_on(object_id) == other}")
    mentioned = object_id in state.mentioned
    if otype == "cube":
        recent = state.recent(set(world.cubes)) == object_id
        held = object_id in state.held
        picked = object_id in state.picked
        words = kids.discourse_words or ["none"]
        for word in words:
            out.append(f"d={word}|m={mentioned}")
            out.append(f"d={word}|r={recent}")
            out.append(f"d={word}|h={held}")
            out.append(f"d={word}|p={picked}")
        for word_class in {WORD_CLASS[w] for w in kids.discourse_words if w in WORD_CLASS}:
            out.append(f"dk={word_class}|m={mentioned}")
            out.append(f"dk={word_class}|r={recent}")
            out.append(f"dk={word_class}|h={held}")
            out.append(f"dk={word_class}|p={picked}")
        if kids.plural:
            out.append(f"plural|consistent={consistent}")
            out.append(f"plural|consistent={consistent}|n={min(len(pool), 3)}")
            out.append(f"plural|h={held}")
            out.append(f"plural|m={mentioned}")
        else:
            out.append(f"singular|consistent={consistent}")
    elif otype == "bin":
        # "drop the cube in it" after "wait for the right bin to open": a bin talked about
        recent = state.recent(set(world.of_type("bin"))) == object_id
        for word in kids.discourse_words or ["none"]:
            out.append(f"bin|d={word}|m={mentioned}")
            out.append(f"bin|d={word}|r={recent}")
    return out


def _scope_evidence(world: World, action: str, object_id: str, kids: Children,
                    verbs: list[str], state: DiscourseState) -> list[str]:
    out: list[str] = []
    in_np = object_id in kids.np_objs
    out.append(f"o_np={in_np}")
    verb_classes = [WORD_CLASS.get(v, "none") for v in verbs] or ["none"]
    for verb in verbs or ["none"]:
        out.append(f"v={verb}|o_np={in_np}")
    for verb_class in verb_classes:
        out.append(f"vk={verb_class}|o_np={in_np}")
    found_region = False
    for region, other in kids.regions:
        if other == object_id:
            found_region = True
            out.append(f"o_reg={region}")
            for verb in verbs or ["none"]:
                out.append(f"v={verb}|o_reg={region}")
            for verb_class in verb_classes:
                out.append(f"vk={verb_class}|o_reg={region}")
    if not found_region:
        out.append("o_reg=none")
    for relation in kids.loc_rels:
        pool = world.of_type(world.type_of(object_id))
        out.append(f"o_locrel={relation}|{holds(world, relation, object_id, pool)}")
    if kids.scopes:
        out.append(f"cscope={(action, object_id) in kids.scopes}")
        for verb in verbs or ["none"]:
            out.append(f"v={verb}|cscope={(action, object_id) in kids.scopes}")
        for verb_class in verb_classes:
            out.append(f"vk={verb_class}|cscope={(action, object_id) in kids.scopes}")
    out.append(f"held={object_id in state.held}")
    return out


def candidate_features(world: World, symbol: Symbol, lexical: list[str], kids: Children,
                       verbs: list[str], state: DiscourseState) -> list[str]:
    """All features of one factor: every symbol descriptor crossed with every piece of evidence."""
    kind = symbol[0]
    if kind in PROPERTY_KINDS:
        descriptors = [f"{kind}={symbol[1]}"]
        relational = []
        if kind == "rel" and symbol[1] in kids.rels:
            relational.append("crel_same")
        if kind == "type" and symbol[1] in kids.types:
            relational.append("ctype_same")
        if kind == "color" and symbol[1] in kids.colors:
            relational.append("ccolor_same")
    elif kind == "obj":
        otype = world.type_of(symbol[1])
        descriptors = ["obj", f"obj|{otype}"]
        relational = _object_evidence(world, symbol[1], kids, state)
    elif kind == "region":
        otype = world.type_of(symbol[2])
        descriptors = [f"region={symbol[1]}", f"region={symbol[1]}|{otype}"]
        relational = _object_evidence(world, symbol[2], kids, state)
    elif kind == "action":
        descriptors = [f"action={symbol[1]}"]
        relational = []
    else:  # scope
        otype = world.type_of(symbol[2])
        descriptors = [f"scope={symbol[1]}", f"scope={symbol[1]}|{otype}"]
        relational = _scope_evidence(world, symbol[1], symbol[2], kids, verbs, state)
    evidence = lexical + relational
    out = [f"{d}^{e}" for d in descriptors for e in evidence]
    out.extend(f"{d}^bias" for d in descriptors)
    return out


def visible(label: str, symbols: frozenset, children: list[tuple[str, frozenset]]) -> frozenset:
    """What a phrase's parent sees of it: its symbols, plus, for a noun phrase or a spatial
    phrase, the properties (type, color, relations) its own children expressed."""
    if label not in CARRYING_LABELS:
        return symbols
    carried = {s for _, syms in children for s in syms if s[0] in PROPERTY_KINDS}
    return symbols | frozenset(carried)
