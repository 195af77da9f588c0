"""An explicit-state GR(1) solver and spec evaluator for the tests, independent of the BDD code.

It works on variable-level valuations (integers as integers within their declared range), reads
formulas with ``common.slugs_format`` only, and evaluates them by walking the tree. Solving is
the same transition-based fixpoint over Python sets; satisfiability is decided differently, by
strongly connected components of the joint transition graph.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator

from common.slugs_format import Node, conjunct_tree
from common.spec import Spec, Variable

State = tuple  # values of inputs then outputs, in spec order


class ExplicitGame:
    """All in-range states, the formulas as Python predicates, and the fixpoints."""

    def __init__(self, spec: Spec):
        self.spec = spec
        self.inputs = list(spec.inputs)
        self.outputs = list(spec.outputs)
        self.names = [v.name for v in self.inputs + self.outputs]
        self.input_values = list(itertools.product(*(_domain(v) for v in self.inputs)))
        self.output_values = list(itertools.product(*(_domain(v) for v in self.outputs)))
        self.states = [i + o for i in self.input_values for o in self.output_values]
        trees = {s: [] for s in ("env_init", "sys_init", "env_trans", "sys_trans",
                                 "env_liveness", "sys_liveness")}
        for conjunct in spec.conjuncts:
            trees[conjunct.section].append(conjunct_tree(spec, conjunct))
        self.trees = trees
        self.env_live = trees["env_liveness"] or [("const", True)]
        self.sys_live = trees["sys_liveness"] or [("const", True)]
        # env moves and system answers, per state, computed once
        self.env_moves: dict[State, list[tuple]] = {}
        self.answers: dict[tuple[State, tuple], list[State]] = {}
        for s in self.states:
            moves = [i for i in self.input_values
                     if self.all_hold("env_trans", s, i + self.output_values[0])]
            self.env_moves[s] = moves
            for i in moves:
                self.answers[(s, i)] = [i + o for o in self.output_values
                                        if self.all_hold("sys_trans", s, i + o)]

    def valuation(self, state: State) -> dict:
        return dict(zip(self.names, state))

    def holds(self, tree: Node, current: State, nxt: State | None = None) -> bool:
        return bool(evaluate(tree, self.valuation(current),
                             self.valuation(nxt) if nxt is not None else {}))

    def all_hold(self, section: str, current: State, nxt: State | None = None) -> bool:
        return all(self.holds(t, current, nxt) for t in self.trees[section])

    def cpre(self, target) -> set[State]:
        """States where every env move has a system answer with target(s, t)."""
        return {s for s in self.states
                if all(any(target(s, t) for t in self.answers[(s, i)])
                       for i in self.env_moves[s])}

    def winning(self) -> set[State]:
        Z = set(self.states)
        while True:
            Z_new = set(self.states)
            for goal in self.sys_live:
                Z_new &= self._reach(goal, Z)
            if Z_new == Z:
                return Z
            Z = Z_new

    def _reach(self, goal: Node, Z: set[State]) -> set[State]:
        Y: set[State] = set()
        while True:
            Y_new = set(Y)
            for assumption in self.env_live:
                X = set(self.states)
                while True:
                    X_new = self.cpre(lambda s, t: (t in Z and self.holds(goal, s, t)) or t in Y
                                      or (t in X and not self.holds(assumption, s, t)))
                    if X_new == X:
                        break
                    X = X_new
                Y_new |= X
            if Y_new == Y:
                return Y
            Y = Y_new

    def realizable(self) -> bool:
        Z = self.winning()
        for i in self.input_values:
            if not self.all_hold("env_init", i + self.output_values[0]):
                continue
            if not any(self.all_hold("sys_init", i + o) and i + o in Z
                       for o in self.output_values):
                return False
        return True

    def satisfiable(self) -> bool:
        """Some initial state reaches a cycle of joint moves meeting every liveness."""
        edges = {s: [t for i in self.env_moves[s] for t in self.answers[(s, i)]]
                 for s in self.states}
        start = [s for s in self.states if self.all_hold("env_init", s)
                 and self.all_hold("sys_init", s)]
        reachable = _reachable(start, edges)
        for component in _components(reachable, edges):
            inside = set(component)
            internal = [(s, t) for s in component for t in edges[s] if t in inside]
            if not internal:
                continue
            if all(any(self.holds(f, s, t) for s, t in internal)
                   for f in self.env_live + self.sys_live):
                return True
        return False

    def verdict(self) -> str:
        if self.realizable():
            return "realizable"
        return "unrealizable" if self.satisfiable() else "unsatisfiable"


def _domain(variable: Variable) -> range | tuple:
    return (False, True) if variable.kind == "bool" else range(variable.low, variable.high + 1)


def evaluate(node: Node, current: dict, nxt: dict, primed: bool = False, memory=None):
    """The value of a formula tree (bool, or int for arithmetic) at a pair of valuations."""
    kind = node[0]
    if kind in ("var", "int"):
        return (nxt if primed or node[2] else current)[node[1]]
    if kind in ("const", "num"):
        return node[1]
    if kind == "not":
        return not evaluate(node[1], current, nxt, primed, memory)
    if kind == "next":
        return evaluate(node[1], current, nxt, True, memory)
    if kind == "mem":
        buffer: list = []
        for part in node[1]:
            buffer.append(evaluate(part, current, nxt, primed, buffer))
        return buffer[-1]
    if kind == "ref":
        return memory[node[1]]
    a = evaluate(node[1 if kind != "cmp" else 2], current, nxt, primed, memory)
    b = evaluate(node[2 if kind != "cmp" else 3], current, nxt, primed, memory)
    if kind == "and":
        return a and b
    if kind == "or":
        return a or b
    if kind == "xor":
        return a != b
    if kind == "imp":
        return (not a) or b
    if kind == "iff":
        return a == b
    if kind == "add":
        return a + b
    if kind == "mul":
        return a * b
    op = node[1]
    return {"=": a == b, "!=": a != b, "<": a < b, "<=": a <= b, ">": a > b, ">=": a >= b}[op]


def _reachable(start: list[State], edges: dict) -> list[State]:
    seen = set(start)
    order = list(start)
    for s in order:
        for t in edges[s]:
            if t not in seen:
                seen.add(t)
                order.append(t)
    return order


def _components(nodes: list[State], edges: dict) -> Iterator[list[State]]:
    """Strongly connected components (Kosaraju) of the subgraph on ``nodes``."""
    inside = set(nodes)
    visited: set[State] = set()
    finish: list[State] = []
    for root in nodes:
        if root in visited:
            continue
        visited.add(root)
        stack = [(root, iter(edges[root]))]
        while stack:
            node, children = stack[-1]
            for child in children:
                if child in inside and child not in visited:
                    visited.add(child)
                    stack.append((child, iter(edges[child])))
                    break
            else:
                stack.pop()
                finish.append(node)
    reverse: dict[State, list[State]] = {s: [] for s in nodes}
    for s in nodes:
        for t in edges[s]:
            if t in inside:
                reverse[t].append(s)
    assigned: set[State] = set()
    for root in reversed(finish):
        if root in assigned:
            continue
        component, todo = [], [root]
        assigned.add(root)
        while todo:
            node = todo.pop()
            component.append(node)
            for parent in reverse[node]:
                if parent not in assigned:
                    assigned.add(parent)
                    todo.append(parent)
        yield component
