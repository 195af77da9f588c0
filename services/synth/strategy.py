"""Extraction of an explicit controller (a Mealy machine with the goal counter in its states).

From the layers of the last outer iteration (``gr1.Solution.layers``): in a state working
towards goal ``j``, of rank ``r`` (first layer whose ``Y`` holds it) and first ``i`` whose ``X``
holds it, the system answers each allowed env move with, in this order of preference, a
transition that meets goal ``j`` into ``Z`` (the counter then moves to ``j + 1``), one into the
layer below, or one that stays in that ``X`` while assumption ``i`` fails. Before the layer below
comes a move into a state of ``Z`` that itself meets goal ``j`` (when the goal names no next
values): from there the goal is met on the next move; and a move that meets goal ``j`` goes,
when it can, into a state that meets goal ``j + 1``. Taking the first such
``i`` makes the index non-increasing within a rank, which is what makes the strategy winning
(Bloem et al., JCSS 2012, section 5).
"""

from __future__ import annotations

from collections import deque

from services.synth.cudd import cudd

from common.strategy import MAX_STATES, Controller, StrategyState
from services.synth.bdd_game import Game, let
from services.synth.errors import StrategyTooLarge, SynthError
from services.synth.gr1 import Solution
from services.synth.deadline import Deadline

Valuation = dict[str, bool]


def holds(game: Game, u: cudd.Function, valuation: Valuation) -> bool:
    """Whether the state predicate ``u`` is true at a full valuation."""
    return let(game.bdd, valuation, u) == game.bdd.true


def primed(valuation: Valuation) -> Valuation:
    return {name + "'": value for name, value in valuation.items()}


def unprimed(valuation: Valuation) -> Valuation:
    return {name[:-1]: value for name, value in valuation.items()}


def read_inputs(game: Game, solution: Solution) -> list[str]:
    """The inputs that the moves, the goals or the winning region depend on.

    An input that only the env's initial condition names (the perceived place of a cube no
    clause is about) changes nothing the controller does: it is left out of the controller,
    which would otherwise hold a copy of every state for each of its values (2^n for n such
    sensors). The executor reads only the inputs a controller lists."""
    parts = [game.env_trans, game.sys_trans, game.sys_init, solution.Z,
             *game.env_liveness, *game.sys_liveness]
    support: set[str] = set()
    for u in parts:
        support |= game.bdd.support(u)
    return [n for n in game.inputs if n in support or n + "'" in support]


def extract_controller(game: Game, solution: Solution, deadline: Deadline, *,
                       max_states: int = MAX_STATES) -> Controller:
    """The explicit controller from every env initial state; ``StrategyTooLarge`` past the bound."""
    if not (solution.complete and solution.realizable):
        raise SynthError("a controller exists only for a realizable spec")
    bdd = game.bdd
    inputs = read_inputs(game, solution)
    unread = [n for n in game.inputs if n not in inputs]
    env_init = bdd.exist(unread, game.env_init) if unread else game.env_init
    inputs_next = [n + "'" for n in inputs]
    Z_next = game.prime(solution.Z)
    n_goals = len(game.sys_liveness)
    option_cache: dict[tuple[int, int, int], list[tuple[cudd.Function, bool]]] = {}

    def options(j: int, r: int, i: int) -> list[tuple[cudd.Function, bool]]:
        """Transition sets in order of preference, each with 'meets goal j'."""
        key = (j, r, i)
        if key not in option_cache:
            layers = solution.layers[j]
            goal = game.sys_liveness[j]
            following = game.sys_liveness[(j + 1) % n_goals]
            found = []
            primed_names = set(game.inputs_next + game.outputs_next)
            if not (bdd.support(following) & primed_names):
                # Meeting goal j into a state that meets goal j + 1 as well (the pickup's
                # move straight into the drop), so that no step is spent idle in between.
                found.append((goal & game.prime(following) & Z_next, True))
            found.append((goal & Z_next, True))
            if not (bdd.support(goal) & primed_names):
                # Into a state of Z that meets goal j (met by the move after): progress beyond
                # any layer, so preferred to waiting in X while an assumption fails, which is
                # winning too but leaves, say, a held cube in the gripper for as long as the
                # environment does not show it (it cannot while held).
                found.append((game.prime(goal) & Z_next, False))
            if r > 0:
                found.append((game.prime(layers[r - 1].Y), False))
            found.append((~game.env_liveness[i] & game.prime(layers[r].X[i]), False))
            option_cache[key] = [(game.sys_trans & u, meets) for u, meets in found]
        return option_cache[key]

    # A state is its valuation, its goal counter, and the goal its entering move met (-1 for
    # none): with one goal the counter never changes, so only the last tells the executor that
    # the goal was reached.
    ids: dict[tuple[tuple[bool, ...], int, int], int] = {}
    states: list[dict] = []
    queue: deque[int] = deque()
    names = inputs + game.outputs

    def state_id(valuation: Valuation, goal: int, met: int = -1) -> int:
        key = (tuple(valuation[n] for n in names), goal, met)
        if key not in ids:
            if len(states) >= max_states:
                raise StrategyTooLarge("controller", max_states)
            ids[key] = len(states)
            states.append({"valuation": valuation, "goal": goal, "met": met, "successors": []})
            queue.append(ids[key])
        return ids[key]

    initial = []
    good_start = game.sys_init & solution.Z
    for start in bdd.pick_iter(env_init, care_vars=set(inputs)):
        choice = let(bdd, dict(start), good_start)
        outputs = bdd.pick(choice, care_vars=set(game.outputs))
        if outputs is None:
            raise SynthError("internal: an env initial state has no winning system start")
        initial.append(state_id({**start, **outputs}, 0))

    while queue:
        deadline.check("controller extraction")
        sid = queue.popleft()
        state = states[sid]
        valuation, j = state["valuation"], state["goal"]
        layers = solution.layers[j]
        r = next(k for k, layer in enumerate(layers) if holds(game, layer.Y, valuation))
        i = next(k for k, X in enumerate(layers[r].X) if holds(game, X, valuation))
        here = [(let(bdd, valuation, u), meets) for u, meets in options(j, r, i)]
        moves = let(bdd, valuation, game.env_trans)
        for env_move in bdd.pick_iter(moves, care_vars=set(inputs_next)):
            for u, meets in here:
                answer = let(bdd, env_move, u)
                if answer != bdd.false:
                    break
            else:
                raise SynthError("internal: the strategy has no answer to an env move")
            sys_move = bdd.pick(answer, care_vars=set(game.outputs_next))
            successor = unprimed({**env_move, **sys_move})
            goal = (j + 1) % n_goals if meets else j
            state["successors"].append(state_id(successor, goal, j if meets else -1))

    return Controller(
        inputs=inputs, outputs=list(game.outputs), initial=initial, goals=n_goals,
        states=[StrategyState(id=k, inputs={n: s["valuation"][n] for n in inputs},
                              outputs={n: s["valuation"][n] for n in game.outputs},
                              goal=s["goal"], meets_goal=s["met"], successors=s["successors"])
                for k, s in enumerate(states)])
