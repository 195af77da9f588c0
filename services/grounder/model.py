"""The V-DCG model: one factor per (phrase, candidate symbol), log-linear, grounded bottom-up.

Howard, Tellex and Roy, *A natural language planner interface for mobile manipulators* (ICRA
2014) for the Distributed Correspondence Graph; Boteanu et al. 2016/2017 for V-DCG's symbols.

For each phrase of the parse tree and each candidate symbol of the world's symbol space there is
a Boolean correspondence variable phi: does this phrase mean this symbol? Its probability is
log-linear, ``p(phi=1 | phrase, symbol, children's groundings, world) = sigmoid(w . f)`` with the
features of ``features.py``; ``training.py`` fits the weights on the corpus. Inference walks the tree bottom-up: each phrase combines the
N best solutions of its children (N=4, the paper's beam), evaluates every candidate, and keeps its
own N best solutions (the all-most-likely assignment and the ones that flip its least certain
correspondences).

Which kinds of symbol a phrase type can carry is learned from the corpus too (as DCG learns its
symbol constraints): a candidate is only generated for a phrase label if a symbol of the same
signature was annotated on such a phrase in training.
"""

from __future__ import annotations

import gzip
import heapq
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import msgspec

from services.grounder.cyk import Node
from services.grounder.discourse import DiscourseState
from services.grounder.features import (Children, NodeView, candidate_features,
                                        lexical_evidence, visible)
from services.grounder.symbols import Symbol, World, signature, symbol_space

BEAM = 4
GROUNDED_LABELS = ("NX", "NP", "NP-LOC", "PP", "PP-MNR", "PP-LOC", "ADJP", "VP")
MODEL_FILE = "model.json.gz"


@dataclass(frozen=True)
class Solution:
    """One grounding of a phrase: its true symbols, what its parent sees, and its log-probability."""

    symbols: frozenset
    visible: frozenset
    logp: float
    order: tuple = ()   # object ids in the order the words mention them
    # A noun phrase's belief in each object: (probability, object id), most likely first.
    scores: tuple = ()


EMPTY = Solution(frozenset(), frozenset(), 0.0)


@dataclass
class Grounded:
    """The result of grounding one parse tree: each phrase's beam, best first."""

    beams: dict[int, list[Solution]] = field(default_factory=dict)

    def best(self, node: Node) -> Solution:
        beam = self.beams.get(id(node))
        return beam[0] if beam else EMPTY


def node_view(node: Node, children: list[tuple[str, frozenset]],
              parent: Node | None = None) -> NodeView:
    leaves = [c for c in node.children if c.is_leaf]
    if node.antecedent is not None:
        # a gapped clause reads the verb it shares as its own ("[put] the blue cube in ...")
        leaves = node.verb_leaves() + leaves
    every = node.leaves()
    return NodeView(label=node.label,
                    ref_words=[leaf.token.canonical for leaf in referent_leaves(node)],
                    words=[leaf.token.canonical for leaf in leaves],
                    tags=[leaf.tag for leaf in leaves],
                    subtree_words=[leaf.token.canonical for leaf in every],
                    children=children,
                    grammar_tags=[leaf.label for leaf in leaves],
                    subtree_tags=[leaf.tag for leaf in every],
                    context=phrase_context(node, parent))


# Children whose words describe something else than the phrase's own referent.
_OTHER_REFERENT = ("PP", "PP-MNR", "VP", "S")


def referent_leaves(node: Node) -> list[Node]:
    """The leaves under a phrase that describe its own referent: not those of its regions
    ("on the green cube"), clauses, or, in a coordination, its conjuncts."""
    coordinated = node.label == "NP" and any(c.is_leaf and c.tag in ("CC", ",")
                                             for c in node.children)
    out: list[Node] = []
    for child in node.children:
        if child.is_leaf:
            out.append(child)
        elif child.label in _OTHER_REFERENT or (coordinated and child.label == "NP"):
            continue
        else:
            out.extend(referent_leaves(child))
    return out


def phrase_context(node: Node, parent: Node | None) -> str:
    """Where a phrase sits in the tree: its parent's label; a noun phrase inside a noun phrase is
    a conjunct ("the red cube and the blue cube") or the head a modifier narrows ("the red cube
    closest to you")."""
    if parent is None:
        return "top"
    if node.label == "NP" and parent.label == "NP":
        coordinated = any(c.is_leaf and c.tag in ("CC", ",") for c in parent.children)
        return "NP-conj" if coordinated else "NP-head"
    return parent.label


def head_verbs(node: Node) -> list[str]:
    if node.antecedent is not None:
        return [leaf.token.canonical for leaf in node.verb_leaves()]
    return [c.token.canonical for c in node.children if c.is_leaf and c.tag == "VB"]


def parent_map(root: Node) -> dict[int, Node]:
    parents: dict[int, Node] = {}
    for node in root.walk():
        for child in node.children:
            parents[id(child)] = node
    return parents


def clause_order(node: Node, symbols: frozenset, child_solutions: list[Solution]) -> tuple:
    """Objects of a solution in the order its children mention them."""
    order: list[str] = []
    for solution in child_solutions:
        for object_id in solution.order:
            if object_id not in order:
                order.append(object_id)
    for symbol in sorted(symbols):
        object_id = symbol[-1] if symbol[0] in ("obj", "region", "scope") else None
        if object_id is not None and object_id not in order:
            order.append(object_id)
    return tuple(order)


class Walker:
    """Shared traversal of a sentence tree for training (gold) and inference (beam)."""

    def __init__(self, model: "DCGModel", world: World):
        self.model, self.world = model, world
        self.space = symbol_space(world)
        self._candidates: dict[str, list[Symbol]] = {}

    def candidates(self, label: str) -> list[Symbol]:
        if label not in self._candidates:
            allowed = self.model.allowed.get(label, set())
            self._candidates[label] = [s for s in self.space
                                       if signature(self.world, s) in allowed]
        return self._candidates[label]

    def factor_features(self, node: Node, children: list[tuple[str, frozenset]],
                        state: DiscourseState, parent: Node | None = None
                        ) -> tuple[list[Symbol], list[list[str]]]:
        view = node_view(node, children, parent)
        lexical = lexical_evidence(view, self.world.task)
        kids = Children(view)
        verbs = head_verbs(node)
        for child in node.children:
            if child.label == "VP" and not verbs:
                verbs = head_verbs(child)
        symbols = self.candidates(node.label)
        return symbols, [candidate_features(self.world, s, lexical, kids, verbs, state)
                         for s in symbols]


class DCGModel:
    """Weights of the log-linear factors, the learned symbol constraints, and the beam width."""

    def __init__(self, weights: dict[str, float] | None = None,
                 allowed: dict[str, set] | None = None, beam: int = BEAM,
                 info: dict | None = None):
        self.weights = weights or {}
        self.allowed = allowed or {}
        self.beam = beam
        self.info = info or {}

    # ---- inference ---------------------------------------------------------------------------

    def score(self, features: list[str]) -> float:
        w = self.weights
        return sum(w.get(f, 0.0) for f in features)

    def ground_tree(self, root: Node, world: World, state: DiscourseState,
                    on_clause=None, walker: Walker | None = None,
                    on_noun_phrase=None) -> Grounded:
        """Ground one sentence bottom-up with a beam; ``state`` is updated as phrases complete.

        ``on_clause(node, solution, grounded)`` is called for every maximal VP once it is
        grounded; it updates the discourse state with what the clause does.
        ``on_noun_phrase(node, beam, state, grounded)`` may replace a noun phrase's beam before its parent
        reads it (an object the user chose when asked, one of several an indefinite fits).
        """
        walker = walker or Walker(self, world)
        parents = parent_map(root)
        grounded = Grounded()
        for node in root.walk():
            if node.is_leaf:
                continue
            child_beams = [grounded.beams.get(id(c), [EMPTY]) for c in node.children
                           if not c.is_leaf]
            child_nodes = [c for c in node.children if not c.is_leaf]
            if node.label not in GROUNDED_LABELS:
                merged = frozenset().union(*[b[0].visible for b in child_beams]) \
                    if child_beams else frozenset()
                order = clause_order(node, frozenset(), [b[0] for b in child_beams])
                grounded.beams[id(node)] = [Solution(frozenset(), merged, 0.0, order)]
                continue
            parent = parents.get(id(node))
            beam = self._ground_node(node, child_nodes, child_beams, walker, state, parent)
            if node.label == "NP" and on_noun_phrase is not None:
                beam = on_noun_phrase(node, beam, state, grounded)
            grounded.beams[id(node)] = beam
            best = beam[0]
            if node.label == "NP" and (parent is None or parent.label != "NP"):
                state.mention([o for o in best.order
                               if ("obj", o) in best.symbols])
            if node.label == "VP" and (parent is None or parent.label != "VP") and on_clause:
                on_clause(node, best, grounded)
        return grounded

    def _ground_node(self, node: Node, child_nodes: list[Node],
                     child_beams: list[list[Solution]], walker: Walker,
                     state: DiscourseState, parent: Node | None = None) -> list[Solution]:
        solutions: list[Solution] = []
        for combo_logp, combo in _best_combinations(child_beams, self.beam):
            children = [(c.label, s.visible) for c, s in zip(child_nodes, combo)]
            symbols, features = walker.factor_features(node, children, state, parent)
            probs = [_sigmoid(self.score(f)) for f in features]
            chosen = frozenset(s for s, p in zip(symbols, probs) if p > 0.5)
            if node.label == "NP" and not any(s[0] == "obj" for s in chosen):
                chosen = _most_likely_object(chosen, symbols, probs)
            confidence = [math.log(max(p, 1 - p, 1e-12)) for p in probs]
            total = combo_logp + sum(confidence)
            order = clause_order(node, chosen, list(combo))
            scores = ()
            if node.label == "NP":
                scores = tuple(sorted(((p, s[1]) for s, p in zip(symbols, probs)
                                       if s[0] == "obj"), reverse=True))
            solutions.append(Solution(chosen, visible(node.label, chosen, children), total,
                                      order, scores))
            # The alternatives: flip the least certain correspondences one at a time.
            margins = sorted(range(len(probs)), key=lambda i: abs(probs[i] - 0.5))
            for i in margins[:self.beam - 1]:
                p = probs[i]
                flipped = chosen ^ {symbols[i]}
                logp = total - confidence[i] + math.log(max(min(p, 1 - p), 1e-12))
                solutions.append(Solution(flipped, visible(node.label, flipped, children), logp,
                                          clause_order(node, flipped, list(combo)), scores))
        solutions.sort(key=lambda s: -s.logp)
        unique: list[Solution] = []
        seen: set = set()
        for solution in solutions:
            if solution.symbols not in seen:
                seen.add(solution.symbols)
                unique.append(solution)
            if len(unique) == self.beam:
                break
        return unique

    # ---- files -------------------------------------------------------------------------------

    def to_bytes(self) -> bytes:
        document = {"format": "specrepair-dcg/1", "beam": self.beam, "info": self.info,
                    "allowed": {label: sorted([list(s) for s in sigs])
                                for label, sigs in self.allowed.items()},
                    "weights": {k: round(v, 5) for k, v in sorted(self.weights.items())
                                if abs(v) >= 1e-4}}
        return gzip.compress(msgspec.json.encode(document), mtime=0)

    @classmethod
    def from_bytes(cls, data: bytes) -> "DCGModel":
        document = msgspec.json.decode(gzip.decompress(data))
        if document.get("format") != "specrepair-dcg/1":
            raise ValueError(f"not a specrepair DCG model file (format {document.get('format')!r})")
        allowed = {label: {tuple(s) for s in sigs} for label, sigs in document["allowed"].items()}
        return cls(document["weights"], allowed, document.get("beam", BEAM),
                   document.get("info", {}))

    def save(self, path: str | Path) -> None:
        Path(path).write_bytes(self.to_bytes())

    @classmethod
    def load(cls, path: str | Path) -> "DCGModel":
        return cls.from_bytes(Path(path).read_bytes())


# A noun phrase names something: when no object passes 0.5, the most likely one is taken if its
# probability reaches this floor ("the front red cube" with "front" never seen in training).
NP_OBJECT_FLOOR = 0.1


def _most_likely_object(chosen: frozenset, symbols: list[Symbol], probs: list[float]) -> frozenset:
    best = max(((p, s) for s, p in zip(symbols, probs) if s[0] == "obj"), default=None)
    if best is not None and best[0] >= NP_OBJECT_FLOOR:
        return chosen | {best[1]}
    return chosen


def _sigmoid(x: float) -> float:
    if x >= 0:
        return 1.0 / (1.0 + math.exp(-x))
    e = math.exp(x)
    return e / (1.0 + e)


def _best_combinations(beams: list[list[Solution]], n: int):
    """The ``n`` best combinations of one solution per child, by summed log-probability."""
    if not beams:
        yield 0.0, ()
        return
    if all(len(b) == 1 for b in beams):
        yield sum(b[0].logp for b in beams), tuple(b[0] for b in beams)
        return
    start = (0,) * len(beams)
    heap = [(-sum(b[0].logp for b in beams), start)]
    seen = {start}
    produced = 0
    while heap and produced < n:
        negative, index = heapq.heappop(heap)
        yield -negative, tuple(b[i] for b, i in zip(beams, index))
        produced += 1
        for k in range(len(beams)):
            if index[k] + 1 < len(beams[k]):
                nxt = index[:k] + (index[k] + 1,) + index[k + 1:]
                if nxt not in seen:
                    seen.add(nxt)
                    logp = sum(b[i].logp for b, i in zip(beams, nxt))
                    heapq.heappush(heap, (-logp, nxt))


# ---- the packaged model ----------------------------------------------------------------------

_DEFAULT: DCGModel | None = None


def packaged_model_path() -> Path:
    return Path(str(resources.files("services.grounder") / "data" / MODEL_FILE))


def default_model() -> DCGModel:
    """The model shipped in the package (``specrepair train grounder`` writes it), loaded once."""
    global _DEFAULT
    if _DEFAULT is None:
        path = packaged_model_path()
        if not path.is_file():
            raise FileNotFoundError(f"no grounder model at {path}: build it with "
                                    f"`specrepair train grounder`")
        _DEFAULT = DCGModel.load(path)
    return _DEFAULT
