"""Training the V-DCG model on the annotated corpus.

Training maximizes the conditional log-likelihood of the annotated correspondences, with the
children's annotated groundings as evidence, plus an L2 penalty (L-BFGS,
``scipy.optimize.minimize``); the symbol constraints (which kinds of symbol a phrase label can
carry) are read off the annotations too. Inference (``model.py``) never imports this module:
the grounder runs on the packaged model file that ``specrepair train grounder`` writes.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np

from common.scenes import Scene
from services.grounder.corpus import CorpusEntry, corpus_scene, gold_of
from services.grounder.cyk import Node
from services.grounder.discourse import DiscourseState
from services.grounder.features import visible
from services.grounder.model import GROUNDED_LABELS, DCGModel, Walker, parent_map
from services.grounder.parsing import parse_text
from services.grounder.symbols import World, signature

log = logging.getLogger(__name__)

# Chosen once by 5-fold CV on the first (130-instruction) corpus, 0.01-2.0 tried; that choice was
# not nested, so it saw those folds. It has been kept fixed since: nothing is tuned on the folds
# of the present evaluation.
DEFAULT_L2 = 0.1


@dataclass
class Example:
    """One annotated instruction as training needs it: parsed sentences, gold symbols per phrase,
    the world, and a function that plays the gold clauses into the discourse state."""

    trees: list[Node]
    gold: dict[tuple[str, int, int], frozenset]
    world: World
    on_clause: object   # callable(state, node, symbols) -> None


def learn_constraints(examples: list[Example]) -> dict[str, set]:
    """Symbol signatures annotated on each phrase label anywhere in the training data."""
    allowed: dict[str, set] = {}
    for example in examples:
        for (label, _, _), symbols in example.gold.items():
            for symbol in symbols:
                allowed.setdefault(label, set()).add(signature(example.world, symbol))
    return allowed


def gold_factors(model: DCGModel, example: Example):
    """Every factor of one example: (features, label) with the gold children as evidence."""
    walker = Walker(model, example.world)
    state = DiscourseState()
    for root in example.trees:
        parents = parent_map(root)
        gold_visible: dict[int, frozenset] = {}
        orders: dict[int, tuple] = {}
        for node in root.walk():
            if node.is_leaf:
                continue
            child_nodes = [c for c in node.children if not c.is_leaf]
            children = [(c.label, gold_visible.get(id(c), frozenset())) for c in child_nodes]
            symbols = example.gold.get((node.label, node.start, node.end), frozenset())
            orders[id(node)] = gold_order(symbols, child_nodes, orders)
            if node.label not in GROUNDED_LABELS:
                gold_visible[id(node)] = frozenset().union(*[v for _, v in children]) \
                    if children else frozenset()
                continue
            candidates, features = walker.factor_features(node, children, state,
                                                          parents.get(id(node)))
            for symbol, feats in zip(candidates, features):
                yield feats, symbol in symbols
            gold_visible[id(node)] = visible(node.label, symbols, children)
            parent = parents.get(id(node))
            if node.label == "NP" and (parent is None or parent.label != "NP"):
                state.mention([o for o in orders[id(node)] if ("obj", o) in symbols])
            if node.label == "VP" and (parent is None or parent.label != "VP"):
                example.on_clause(state, node, symbols)


def gold_order(symbols: frozenset, child_nodes: list[Node], orders: dict) -> tuple:
    """The objects of a phrase's gold symbols in the order its words mention them: its
    children's orders (``orders`` by node id), then its own symbols' objects."""
    order: list[str] = []
    for child in child_nodes:
        for object_id in orders.get(id(child), ()):
            if object_id not in order:
                order.append(object_id)
    for symbol in sorted(symbols):
        if symbol[0] in ("obj", "region", "scope") and symbol[-1] not in order:
            order.append(symbol[-1])
    return tuple(order)


def train(examples: list[Example], l2: float = DEFAULT_L2, max_iter: int = 300) -> DCGModel:
    """Fit the weights by L-BFGS on the conditional log-likelihood with an L2 penalty."""
    from scipy import sparse
    from scipy.optimize import minimize

    started = time.perf_counter()
    model = DCGModel(allowed=learn_constraints(examples))
    index: dict[str, int] = {}
    rows: list[int] = []
    cols: list[int] = []
    labels: list[float] = []
    for example in examples:
        for features, label in gold_factors(model, example):
            row = len(labels)
            for feature in sorted(set(features)):  # columns in one order whatever the hash seed
                col = index.setdefault(feature, len(index))
                rows.append(row)
                cols.append(col)
            labels.append(1.0 if label else 0.0)
    X = sparse.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(len(labels), len(index)))
    y = np.asarray(labels)
    sign = 2 * y - 1
    extracted = time.perf_counter()

    def objective(w: np.ndarray) -> tuple[float, np.ndarray]:
        margin = sign * (X @ w)
        loss = np.logaddexp(0.0, -margin).sum() + 0.5 * l2 * (w @ w)
        grad_margin = -sign * _expit(-margin)
        return loss, X.T @ grad_margin + l2 * w

    result = minimize(objective, np.zeros(len(index)), jac=True, method="L-BFGS-B",
                      options={"maxiter": max_iter})
    names = list(index)
    model.weights = {names[i]: float(v) for i, v in enumerate(result.x) if abs(v) >= 1e-4}
    model.info = {"factors": len(labels), "features": len(index),
                  "positives": int(y.sum()), "examples": len(examples),
                  "l2": l2, "iterations": int(result.nit),
                  "extract_seconds": round(extracted - started, 3),
                  "optimize_seconds": round(time.perf_counter() - extracted, 3)}
    log.info("trained DCG: %s", model.info)
    return model


def _expit(x: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * x))


# ---- the corpus as training examples -------------------------------------------------------

def _gold_on_clause(state: DiscourseState, node: Node, symbols: frozenset) -> None:
    state.act([(s[1], s[2]) for s in symbols if s[0] == "scope"])


def training_examples(entries: list[CorpusEntry],
                      scenes: dict[str, Scene] | None = None) -> list[Example]:
    """The entries as training examples (each re-parsed; the gold symbols from the file)."""
    scenes = scenes if scenes is not None else {}
    examples = []
    for entry in entries:
        if entry.problems:
            continue   # a mistake has no groundings to learn: the validation says what is wrong
        scene = scenes.get(entry.scene) or corpus_scene(entry.scene)
        scenes[entry.scene] = scene
        parsed = parse_text(entry.text)
        examples.append(Example(parsed.trees, gold_of(entry), World(scene), _gold_on_clause))
    return examples
