r"""The environment's winning strategy (counter-strategy) as an explicit graph, like slugs'
``--counterStrategy``.

The dual of the system's fixpoint (Könighofer's thesis, Graz 2009; Bloem et al., JCSS 2012):

    Zc = mu Zc. \/_j nu Yc. /\_i mu Xc. ecpre( (~G_j \/ Zc') /\ Yc' /\ (A_i \/ Xc') )

with ``ecpre(Q) = exists inputs'. (env_trans /\ forall outputs'. (sys_trans -> Q))``. Its ranks
are kept: in rank ``k`` the environment keeps goal ``j`` from being met (a goal transition drops
to rank ``k - 1``), and it walks the layers of ``Xc`` to meet its assumptions in turn. A state of
the graph is a valuation with the blocked goal ``j`` and the index ``i`` of the assumption the
environment is heading for; from it the environment picks one move and the graph branches over
every system answer that its safety allows. A state without successors is one where the system
has no allowed answer.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from services.synth.cudd import cudd

from common.strategy import MAX_STATES, CounterStrategy, StrategyState
from services.synth.bdd_game import Game, let
from services.synth.deadline import Deadline
from services.synth.errors import StrategyTooLarge, SynthError
from services.synth.strategy import holds, unprimed


@dataclass
class GoalBlock:
    """Rank k, goal j: where the env can keep goal j unmet, and its layers towards each A_i."""

    Yc: cudd.Function
    escape: cudd.Function  # (~G_j \/ Zc_{k-1}')
    Xc: list[list[cudd.Function]]  # per assumption i: the mu iterates, first one first


@dataclass
class Rank:
    Zc: cudd.Function  # union of ranks up to this one
    blocks: list[GoalBlock]


def ecpre(game: Game, target: cudd.Function) -> cudd.Function:
    """States where the env has a move after which every allowed system answer is in target."""
    escape = cudd.and_exists(game.sys_trans, ~target, game.outputs_next)
    return cudd.and_exists(game.env_trans, ~escape, game.inputs_next)


def env_ranks(game: Game, deadline: Deadline) -> list[Rank]:
    """The ranks of the environment's winning region (their union is the complement of Z)."""
    Zc = game.bdd.false
    ranks: list[Rank] = []
    while True:
        escape_base = game.prime(Zc)
        blocks = []
        Zc_new = Zc
        for goal in game.sys_liveness:
            block = keep_goal_unmet(game, ~goal | escape_base, deadline)
            blocks.append(block)
            Zc_new |= block.Yc
        if Zc_new == Zc:
            return ranks
        ranks.append(Rank(Zc=Zc_new, blocks=blocks))
        Zc = Zc_new


def keep_goal_unmet(game: Game, escape: cudd.Function, deadline: Deadline) -> GoalBlock:
    """nu Yc: states where the env keeps every transition in ``escape`` and meets each A_i."""
    Yc = game.bdd.true
    while True:
        base = escape & game.prime(Yc)
        layers = [reach_assumption(game, base, A, deadline) for A in game.env_liveness]
        Yc_new = game.bdd.true
        for layer in layers:
            Yc_new &= layer[-1] if layer else game.bdd.false
        if Yc_new == Yc:
            return GoalBlock(Yc=Yc, escape=escape, Xc=layers)
        Yc = Yc_new


def reach_assumption(game: Game, base: cudd.Function, assumption: cudd.Function,
                     deadline: Deadline) -> list[cudd.Function]:
    """mu Xc, iterate by iterate: the env forces ``base`` until it meets ``assumption``."""
    Xc = game.bdd.false
    iterates: list[cudd.Function] = []
    while True:
        deadline.check("the counter-strategy fixpoint")
        Xc_new = ecpre(game, base & (assumption | game.prime(Xc)))
        if Xc_new == Xc:
            return iterates
        iterates.append(Xc_new)
        Xc = Xc_new


def extract_counterstrategy(game: Game, deadline: Deadline, *,
                            max_states: int = MAX_STATES) -> CounterStrategy:
    """The env's strategy from one env initial state that no system start wins."""
    bdd = game.bdd
    ranks = env_ranks(game, deadline)
    losing = ranks[-1].Zc if ranks else bdd.false
    # env initial states from which every system initial choice is losing (slugs' semantics)
    doomed = game.env_init & ~cudd.and_exists(game.sys_init, ~losing, game.outputs)
    start = bdd.pick(doomed, care_vars=set(game.inputs))
    if start is None:
        raise SynthError("no counter-strategy: every env initial state has a winning answer")
    n_assumptions = len(game.env_liveness)
    names = game.inputs + game.outputs
    ids: dict[tuple, int] = {}
    states: list[dict] = []
    queue: deque[int] = deque()

    def state_id(valuation: dict, j: int, i: int) -> int:
        key = (tuple(valuation.get(n, False) for n in names), len(valuation), j, i)
        if key not in ids:
            if len(states) >= max_states:
                raise StrategyTooLarge("counter-strategy", max_states)
            ids[key] = len(states)
            states.append({"valuation": valuation, "j": j, "i": i, "successors": []})
            queue.append(ids[key])
        return ids[key]

    def rank_of(valuation: dict) -> int:
        return next(k for k, rank in enumerate(ranks) if holds(game, rank.Zc, valuation))

    initial = []
    starts = list(bdd.pick_iter(let(bdd, start, game.sys_init), care_vars=set(game.outputs)))
    if not starts:
        initial.append(state_id(dict(start), -1, 0))  # no allowed system start at all
    for outputs in starts:
        valuation = {**start, **outputs}
        k = rank_of(valuation)
        j = next(j for j, b in enumerate(ranks[k].blocks) if holds(game, b.Yc, valuation))
        initial.append(state_id(valuation, j, 0))

    while queue:
        deadline.check("counter-strategy extraction")
        sid = queue.popleft()
        state = states[sid]
        valuation, j, i = state["valuation"], state["j"], state["i"]
        if j < 0:
            continue
        k = rank_of(valuation)
        if not holds(game, ranks[k].blocks[j].Yc, valuation):
            j = next(j for j, b in enumerate(ranks[k].blocks) if holds(game, b.Yc, valuation))
            state["j"] = j
        block = ranks[k].blocks[j]
        layers = block.Xc[i]
        m = next(m for m, X in enumerate(layers) if holds(game, X, valuation))
        closer = game.prime(layers[m - 1]) if m > 0 else bdd.false
        target = block.escape & game.prime(block.Yc) & (game.env_liveness[i] | closer)
        here_sys = let(bdd, valuation, game.sys_trans)
        bad_answers = cudd.and_exists(here_sys, ~let(bdd, valuation, target), game.outputs_next)
        env_moves = let(bdd, valuation, game.env_trans) & ~bad_answers
        env_move = bdd.pick(env_moves, care_vars=set(game.inputs_next))
        if env_move is None:
            raise SynthError("internal: the counter-strategy has no move")
        answers = let(bdd, env_move, here_sys)
        for sys_move in bdd.pick_iter(answers, care_vars=set(game.outputs_next)):
            step = {**env_move, **sys_move}
            successor = unprimed(step)
            met = let(bdd, {**valuation, **step}, game.env_liveness[i]) == bdd.true
            next_i = (i + 1) % n_assumptions if met else i
            state["successors"].append(state_id(successor, j, next_i))

    return CounterStrategy(
        inputs=list(game.inputs), outputs=list(game.outputs), initial=initial,
        states=[StrategyState(id=k, inputs={n: s["valuation"][n] for n in game.inputs},
                              outputs={n: s["valuation"][n] for n in game.outputs
                                       if n in s["valuation"]},
                              goal=s["i"], blocked_goal=max(s["j"], -1),
                              successors=s["successors"])
                for k, s in enumerate(states)])
