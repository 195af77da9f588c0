"""Mining environment liveness assumptions ``[]<>(l1 & ... & lk)`` from a counter-strategy.

In the spirit of Alur, Moarref and Topcu, "Counter-strategy guided refinement of GR(1) temporal
logic specifications" (FMCAD 2013), simplified as Boteanu et al. (2017) use it:

1. The cycles of the counter-strategy (its non-trivial strongly connected components) are where
   the environment keeps the system from a goal forever while meeting its own assumptions; the
   goals they block are the ones to repair.
2. Literals come from the system safety, not from names: a sensor literal *enables* a goal when
   setting the sensor so lets the goal be met under strictly more values of the other sensors
   (``enabling_literals``). ``!understack_cube_red`` enables a pickup of the red cube,
   ``understack_cube_red`` never does, and the blue cube's sensors do not touch it. Candidates
   are conjunctions of up to 3 enabling literals (of any goal, at least one of a blocked goal),
   fewer literals first; only when none of those makes progress, those of any goal, and then any
   sensor literals that no state on a cycle satisfies (Alur et al.'s test, for specs whose goals
   the sensors do not guard).
3. Each candidate is checked by re-synthesis and kept only if it makes progress: it makes the
   spec realizable, or enlarges the system's winning region ``Z``, or enlarges the states from
   which the system can force a blocked goal once (the ``Y`` of that goal with ``Z`` true). The
   last measure matters when ``Z`` is empty and stays so until several assumptions are in (a
   pickup then a stack: the pickup's assumption leaves the stack blocked). A candidate that does
   not change any of them is never offered, and one is dropped when a weaker one (a subset of
   its literals) does at least as well.
4. They are returned ranked: repairing ones first, then enlarging ones, then those that help
   every goal of the blocked goal's phrase (the pickup and the drop of "put the red cube in the
   left bin", so that a two-cube sort asks about each cube with its bin), then those that help a
   blocked goal, weakest first within each group.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

from services.synth.cudd import cudd

from common.graphs import strongly_connected
from common.slugs_format import Roles, conjunct_tree, node_variables
from common.spec import Assumption
from common.strategy import CounterStrategy
from services.synth import gr1
from services.synth.bdd_game import Game, let
from services.synth.deadline import Deadline

MAX_LITERALS = 3
MAX_CHECKS = 256


@dataclass(frozen=True)
class Candidate:
    literals: tuple[tuple[str, bool], ...]
    repairs: bool       # the spec becomes realizable
    enlarges: bool      # the system's winning region Z grows
    helps_goal: bool    # the states that can force a blocked goal once grow
    guard_literals: int = 0
    # The states that can force a goal once grow for every goal of the blocked goals' phrases
    # ("put the red cube in the left bin": its pickup and its drop), so one question covers
    # what that phrase needs.
    completes_phrase: bool = False

    @property
    def progress(self) -> tuple[bool, bool, bool, bool]:
        return (self.repairs, self.enlarges, self.completes_phrase, self.helps_goal)

    @property
    def formula(self) -> str:
        return " & ".join(name if value else f"!{name}" for name, value in self.literals)


def cycle_states(counter: CounterStrategy) -> list[int]:
    """States of the counter-strategy that lie on a cycle: in a strongly connected component of
    two or more states, or with a move to themselves."""
    successors = {s.id: s.successors for s in counter.states}
    return [state for component in strongly_connected(successors) for state in component
            if len(component) > 1 or state in successors[state]]


def guard_sensors(game: Game, goals: set[int], sensors: list[str]) -> list[str]:
    """Sensors read by the system safety conjuncts that constrain the blocked goals' outputs."""
    spec = game.spec
    roles = Roles(spec)
    outputs = {v.name for v in spec.outputs}
    goal_outputs: set[str] = set()
    for j in goals:
        part = game.goal_parts[j] if 0 <= j < len(game.goal_parts) else None
        if part is not None and part.conjunct is not None:
            tree = conjunct_tree(spec, part.conjunct, roles=roles)
            goal_outputs |= {n for n, _ in node_variables(tree) if n in outputs}
    guards: set[str] = set()
    for part in game.parts:
        if part.conjunct is None or part.section != "sys_trans":
            continue
        names = {n for n, _ in node_variables(conjunct_tree(spec, part.conjunct, roles=roles))}
        if names & goal_outputs:
            guards |= names & set(sensors)
    return [s for s in sensors if s in guards]


def enabling_literals(game: Game, goals: set[int], sensors: list[str]) -> list[tuple[str, bool]]:
    """Sensor literals that help the system meet one of ``goals``, read from its safety.

    For goal ``j`` the projection ``E`` of ``sys_trans & G_j`` (next copy) onto the next sensor
    values says under which sensor values the goal can be met at all. ``s`` (or ``!s``) enables
    it when setting ``s`` so allows strictly more than the opposite value: the guard
    ``!observed_cube_red' | understack_cube_red' -> !pickup_right'`` makes ``observed_cube_red``
    and ``!understack_cube_red`` enabling, and ``understack_cube_red`` never. A sensor that the
    goal's safety does not read gives no literal.
    """
    bdd = game.bdd
    sensor_bits = {name + "'" for name in sensors}
    found: list[tuple[str, bool]] = []
    for j in sorted(goals):
        if not 0 <= j < len(game.sys_liveness):
            continue
        goal = game.sys_liveness[j]
        if not any(name.endswith("'") for name in bdd.support(goal)):
            goal = game.prime(goal)  # a state goal: met by the state the move leads into
        moves = game.sys_trans & goal
        others = [name for name in bdd.support(moves) if name not in sensor_bits]
        enabled = bdd.exist(others, moves)
        for name in sensors:
            on = let(bdd, {name + "'": True}, enabled)
            off = let(bdd, {name + "'": False}, enabled)
            if on == off:
                continue
            # on == off was ruled out, so "less implies more" means strictly more; a sensor that
            # is neither (it helps in some valuations, hinders in others) gives both literals.
            only_on = (on & ~off) != bdd.false
            only_off = (off & ~on) != bdd.false
            for literal, allowed in (((name, True), only_on), ((name, False), only_off)):
                if allowed and literal not in found:
                    found.append(literal)
    return found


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
    position = {name: k for k, name in enumerate(sensors)}
    reach = {j: _reach_once(game, j, deadline) for j in sorted(blocked)
             if 0 <= j < len(game.sys_liveness)}
    phrase = _phrase_goals(game, set(reach))
    phrase_reach = {j: reach[j] if j in reach else _reach_once(game, j, deadline)
                    for j in phrase}
    for_blocked = enabling_literals(game, blocked, sensors)
    for_any_goal = enabling_literals(game, set(range(len(game.sys_liveness))), sensors)
    # Tiers, each tried only when the one before offers nothing that makes progress: conjunctions
    # of literals that enable some goal with at least one that enables a blocked goal (so that
    # "the blue cube in reach and the right bin open" can repair a pickup-and-drop in one
    # question), those of any goal's enabling literals, then any sensor literals that no state
    # on a cycle of the counter-strategy satisfies.
    tiers = [(for_blocked + [l for l in for_any_goal if l not in for_blocked], set(for_blocked),
              False),
             (for_any_goal, set(), False),
             ([(name, value) for name in guards + [s for s in sensors if s not in guards]
               for value in (True, False)], set(), True)]
    tried: set[str] = set()
    checks = 0
    kept: list[Candidate] = []
    for pool, needed, on_cycles_only in tiers:
        checked: list[Candidate] = []
        for size in range(1, min(max_literals, len({n for n, _ in pool})) + 1):
            for chosen in itertools.combinations(pool, size):
                if len({name for name, _ in chosen}) < size:
                    continue  # a sensor and its negation
                literals = tuple(sorted(chosen, key=lambda nv: position[nv[0]]))
                formula = Candidate(literals, False, False, False).formula
                if formula in tried or formula in rejected:
                    continue
                if needed and not needed & set(literals):
                    continue
                if on_cycles_only and not _never_on_cycles(literals, valuations, position):
                    continue
                if any(c.repairs and set(c.literals) < set(literals) for c in checked):
                    continue  # a weaker candidate already repairs the spec
                if checks >= max_checks or deadline.expired():
                    break
                tried.add(formula)
                checks += 1
                checked.append(_resynthesize(game, literals, Z, reach, phrase_reach, guards,
                                             deadline))
        kept = [c for c in checked if c.repairs or c.enlarges or c.helps_goal]
        if kept:
            break
    # A candidate that does no more than a weaker one asks the user for more than is needed.
    kept = [c for c in kept if not any(
        set(d.literals) < set(c.literals) and d.progress >= c.progress for d in kept)]
    kept.sort(key=lambda c: (not c.repairs, not c.enlarges, not c.completes_phrase,
                             not c.helps_goal, len(c.literals), -c.guard_literals, c.formula))
    goal_tags = [_goal_tag(game, j) for j in sorted(blocked)]
    return [Assumption(formula=c.formula, literals=dict(c.literals),
                       blocked_goal="; ".join(goal_tags)) for c in kept]


def _never_on_cycles(literals, valuations, position) -> bool:
    return not any(all(v[position[name]] == value for name, value in literals)
                   for v in valuations)


def _reach_once(game: Game, j: int, deadline: Deadline) -> cudd.Function:
    """States from which the system can force one visit of goal ``j`` (or an env violation)."""
    return gr1.reach_goal(game, j, game.bdd.true, deadline, {})[0]


def _phrase_goals(game: Game, goals: set[int]) -> set[int]:
    """The goals that come from the same phrases as ``goals`` (when there are more of them)."""
    sources = {_goal_tag(game, j) for j in goals}
    same = {j for j in range(len(game.sys_liveness)) if _goal_tag(game, j) in sources}
    return same if same > goals else set()


def _resynthesize(game: Game, literals, Z: cudd.Function, reach: dict[int, cudd.Function],
                  phrase_reach: dict[int, cudd.Function], guards: list[str],
                  deadline: Deadline) -> Candidate:
    bdd = game.bdd
    assumption = bdd.true
    for name, value in literals:
        assumption &= bdd.var(name) if value else ~bdd.var(name)
    assumed = game.with_assumptions([assumption])
    solution = gr1.solve(assumed, deadline)
    after = {j: _reach_once(assumed, j, deadline) for j in {*reach, *phrase_reach}}
    return Candidate(literals=literals, repairs=solution.realizable,
                     enlarges=solution.Z != Z,
                     helps_goal=any(after[j] != before for j, before in reach.items()),
                     guard_literals=sum(1 for name, _ in literals if name in guards),
                     completes_phrase=bool(phrase_reach) and all(
                         after[j] != before for j, before in phrase_reach.items()))


def _goal_tag(game: Game, j: int) -> str:
    part = game.goal_parts[j] if 0 <= j < len(game.goal_parts) else None
    if part is None or part.conjunct is None:
        return f"goal {j}"
    return part.conjunct.source or part.conjunct.formula
