"""Mining environment liveness assumptions ``[]<>(l1 & ... & lk)`` from a counter-strategy.

In the spirit of Alur, Moarref and Topcu, "Counter-strategy guided refinement of GR(1) temporal
logic specifications" (FMCAD 2013), simplified as Boteanu et al. (2017) use it:

1. The cycles of the counter-strategy (its non-trivial strongly connected components) are where
   the environment keeps the system from a goal forever while meeting its own assumptions.
2. A conjunction of sensor literals that no state of those cycles satisfies defeats that
   counter-strategy once ``[]<>`` of it is assumed: every play of it then breaks the new
   assumption. Conjunctions are tried with fewer literals first and over the sensors that guard
   the blocked goal (those its system safety conjuncts read) first.
3. Each candidate is checked by re-synthesis: does it make the spec realizable, or at least
   enlarge the system's winning region? When some candidates make progress only those are kept.
   A candidate is dropped when a weaker one (a subset of its literals) does at least as well.
4. They are returned ranked: repairing ones first, then enlarging ones, then the rest, weakest
   first within each group.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import dd.cudd as cudd

from common.slugs_format import conjunct_tree, node_variables
from common.spec import Assumption
from common.strategy import CounterStrategy
from services.synth import gr1
from services.synth.bdd_game import Game
from services.synth.deadline import Deadline

MAX_LITERALS = 3
MAX_CHECKS = 256


@dataclass(frozen=True)
class Candidate:
    literals: tuple[tuple[str, bool], ...]
    repairs: bool
    enlarges: bool
    guard_literals: int

    @property
    def formula(self) -> str:
        return " & ".join(name if value else f"!{name}" for name, value in self.literals)


def cycle_states(counter: CounterStrategy) -> list[int]:
    """States of the counter-strategy that lie on a cycle (Tarjan's SCCs, iteratively)."""
    successors = {s.id: s.successors for s in counter.states}
    index: dict[int, int] = {}
    low: dict[int, int] = {}
    on_stack: set[int] = set()
    stack: list[int] = []
    found: list[int] = []
    counter_index = 0
    for root in successors:
        if root in index:
            continue
        work = [(root, 0)]
        while work:
            node, child = work.pop()
            if child == 0:
                index[node] = low[node] = counter_index
                counter_index += 1
                stack.append(node)
                on_stack.add(node)
            recurse = False
            for k in range(child, len(successors[node])):
                nxt = successors[node][k]
                if nxt not in index:
                    work.append((node, k + 1))
                    work.append((nxt, 0))
                    recurse = True
                    break
                if nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
            if recurse:
                continue
            if low[node] == index[node]:
                component = []
                while True:
                    top = stack.pop()
                    on_stack.discard(top)
                    component.append(top)
                    if top == node:
                        break
                if len(component) > 1 or node in successors[node]:
                    found.extend(component)
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
    return found


def guard_sensors(game: Game, goals: set[int], sensors: list[str]) -> list[str]:
    """Sensors read by the system safety conjuncts that constrain the blocked goals' outputs."""
    spec = game.spec
    outputs = {v.name for v in spec.outputs}
    goal_outputs: set[str] = set()
    for j in goals:
        part = game.goal_parts[j] if 0 <= j < len(game.goal_parts) else None
        if part is not None and part.conjunct is not None:
            tree = conjunct_tree(spec, part.conjunct)
            goal_outputs |= {n for n, _ in node_variables(tree) if n in outputs}
    guards: set[str] = set()
    for part in game.parts:
        if part.conjunct is None or part.section != "sys_trans":
            continue
        names = {n for n, _ in node_variables(conjunct_tree(spec, part.conjunct))}
        if names & goal_outputs:
            guards |= names & set(sensors)
    return [s for s in sensors if s in guards]


def mine_assumptions(game: Game, counter: CounterStrategy, Z: cudd.Function, deadline: Deadline,
                     *, rejected: set[str] = frozenset(), max_literals: int = MAX_LITERALS,
                     max_checks: int = MAX_CHECKS) -> list[Assumption]:
    """Candidate env liveness assumptions that defeat ``counter``, ranked (see module doc)."""
    sensors = [v.name for v in game.spec.inputs if v.kind == "bool"]
    if any(v.role == "sensor" for v in game.spec.inputs):  # a robot spec: only real sensors
        sensors = [v.name for v in game.spec.inputs if v.kind == "bool" and v.role == "sensor"]
    on_cycles = [counter.states[k] for k in cycle_states(counter)]
    if not sensors or not on_cycles:
        return []  # the env wins by a safety violation in finitely many steps: no liveness helps
    valuations = {tuple(s.inputs[name] for name in sensors) for s in on_cycles}
    blocked = {s.blocked_goal for s in on_cycles}
    guards = guard_sensors(game, blocked, sensors)
    order = guards + [s for s in sensors if s not in guards]
    position = {name: k for k, name in enumerate(sensors)}
    checked: list[Candidate] = []
    for size in range(1, min(max_literals, len(order)) + 1):
        for names in itertools.combinations(order, size):
            for values in itertools.product((True, False), repeat=size):
                literals = tuple(sorted(zip(names, values), key=lambda nv: position[nv[0]]))
                if not _never_on_cycles(literals, valuations, position):
                    continue
                if any(c.repairs and set(c.literals) < set(literals) for c in checked):
                    continue  # a weaker candidate already repairs the spec
                formula = Candidate(literals, False, False, 0).formula
                if formula in rejected:
                    continue
                if len(checked) >= max_checks or deadline.expired():
                    break
                checked.append(_resynthesize(game, literals, Z, guards, deadline))
    progress = [c for c in checked if c.repairs or c.enlarges]
    kept = progress or checked
    kept = [c for c in kept if not any(
        set(d.literals) < set(c.literals) and (d.repairs, d.enlarges) >= (c.repairs, c.enlarges)
        for d in kept)]
    kept.sort(key=lambda c: (not c.repairs, not c.enlarges, len(c.literals), -c.guard_literals,
                             c.formula))
    goal_tags = [_goal_tag(game, j) for j in sorted(blocked)]
    return [Assumption(formula=c.formula, literals=dict(c.literals),
                       blocked_goal="; ".join(goal_tags)) for c in kept]


def _never_on_cycles(literals, valuations, position) -> bool:
    return not any(all(v[position[name]] == value for name, value in literals)
                   for v in valuations)


def _resynthesize(game: Game, literals, Z: cudd.Function, guards: list[str],
                  deadline: Deadline) -> Candidate:
    bdd = game.bdd
    assumption = bdd.true
    for name, value in literals:
        assumption &= bdd.var(name) if value else ~bdd.var(name)
    solution = gr1.solve(game.with_assumptions([assumption]), deadline)
    return Candidate(literals=literals, repairs=solution.realizable,
                     enlarges=solution.Z != Z,
                     guard_literals=sum(1 for name, _ in literals if name in guards))


def _goal_tag(game: Game, j: int) -> str:
    part = game.goal_parts[j] if 0 <= j < len(game.goal_parts) else None
    if part is None or part.conjunct is None:
        return f"goal {j}"
    return part.conjunct.source or part.conjunct.formula
