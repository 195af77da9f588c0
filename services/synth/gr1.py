r"""GR(1) game solving on BDDs: the nested fixpoint and the cooperative (satisfiability) check.

References:

- N. Piterman, A. Pnueli, Y. Sa'ar, "Synthesis of Reactive(1) Designs", VMCAI 2006.
- R. Bloem, B. Jobstmann, N. Piterman, A. Pnueli, Y. Sa'ar, "Synthesis of Reactive(1) designs",
  Journal of Computer and System Sciences 78(3), 2012.
- R. Ehlers, V. Raman, "Slugs: Extensible GR(1) Synthesis", CAV 2016 — the transition-based form
  used here, so that goals and assumptions may contain primed variables:

      Z = nu Z. /\_j mu Y. \/_i nu X. cpre( (G_j /\ Z') \/ Y' \/ (~A_i /\ X') )

  with ``cpre(P) = forall inputs'. (env_trans -> exists outputs'. (sys_trans /\ P))``: the system
  sees the environment's next inputs before it moves (slugs' semantics).
- V. Raman, H. Kress-Gazit, "Explaining Impossible High-Level Robot Behaviors", IEEE T-RO 2013,
  for telling an unsatisfiable spec (no environment at all, not even a cooperating one, lets the
  system keep its guarantees) from an unrealizable one.

The iterates are named as in the papers. Three speed-ups keep the answers: the outer iterate is
narrowed after each goal (Gauss-Seidel order, as omega does), and each inner greatest fixpoint
starts from its value in the previous outer iteration, an upper bound because every iterate only
shrinks as ``Z`` does (the "fixed point recycling" of slugs' extensions). A goal is not solved
again in a ``Z`` it was solved in already (when the goals after it did not narrow ``Z``, the
next outer iteration would repeat them unchanged). With ``stop_if_losing``
the outer loop stops as soon as the initial condition fails, since ``Z`` only shrinks.

omega 0.4 (``omega.games.gr1``) implements the state-based fixpoint; it is not used here because
it rejects primed liveness, gives no early exit, and hides the per-layer iterates that strategy
extraction, counter-strategies and mining need. ``bench.py`` measures it beside this module.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from services.synth.cudd import cudd

from services.synth.bdd_game import Game
from services.synth.deadline import Deadline


@dataclass
class Layer:
    """One step r of the middle fixpoint for one goal: ``Y`` after it and each ``X`` of it."""

    Y: cudd.Function
    X: list[cudd.Function]


@dataclass
class Solution:
    """The system's winning region ``Z`` and, when complete, the layers of each goal."""

    Z: cudd.Function
    realizable: bool
    complete: bool  # False when stopped early: Z is then only an upper bound
    layers: list[list[Layer]] = field(default_factory=list)


def cpre(game: Game, target: cudd.Function) -> cudd.Function:
    """States from which the system can force a transition into ``target`` (a transition set)."""
    reachable = cudd.and_exists(game.sys_trans, target, game.outputs_next)
    return ~cudd.and_exists(game.env_trans, ~reachable, game.inputs_next)


def initially_winning(game: Game, Z: cudd.Function) -> bool:
    """slugs' initial condition: every env initial state has a system initial state in ``Z``."""
    good = cudd.and_exists(game.sys_init, Z, game.outputs)
    return cudd.and_exists(game.env_init, ~good, game.inputs) == game.bdd.false


def solve(game: Game, deadline: Deadline, *, stop_if_losing: bool = False) -> Solution:
    """The greatest fixpoint ``Z``, with the layers of its last iteration when it converged."""
    Z = game.bdd.true
    recycled: dict[tuple[int, int, int], cudd.Function] = {}
    solved: dict[int, tuple[cudd.Function, cudd.Function, list[Layer]]] = {}  # j: Z, Y, layers
    while True:
        Z_old = Z
        all_layers = []
        for j in range(len(game.sys_liveness)):
            if j in solved and solved[j][0] == Z:
                _, Y, layers = solved[j]  # solved in this same Z already: Y would be the same
            else:
                Y, layers = reach_goal(game, j, Z, deadline, recycled)
                solved[j] = (Z, Y, layers)
            Z &= Y
            all_layers.append(layers)
            if stop_if_losing and not initially_winning(game, Z):
                return Solution(Z=Z, realizable=False, complete=False)
        deadline.check("the outer fixpoint Z")
        if Z == Z_old:
            return Solution(Z=Z, realizable=initially_winning(game, Z), complete=True,
                            layers=all_layers)


def reach_goal(game: Game, j: int, Z: cudd.Function, deadline: Deadline,
               recycled: dict[tuple[int, int, int], cudd.Function]
               ) -> tuple[cudd.Function, list[Layer]]:
    """mu Y: states from which the system can force goal ``j`` into ``Z`` (or an env violation)."""
    to_goal = game.sys_liveness[j] & game.prime(Z)
    Y = game.bdd.false
    layers: list[Layer] = []
    r = 0
    while True:
        target = to_goal | game.prime(Y)
        Xs = []
        for i in range(len(game.env_liveness)):
            start = recycled.get((j, r, i), game.bdd.true)
            X = stay_unless(game, i, target, start, deadline)
            recycled[(j, r, i)] = X
            Xs.append(X)
        Y_new = Y
        for X in Xs:
            Y_new |= X
        if Y_new == Y:
            return Y, layers
        layers.append(Layer(Y=Y_new, X=Xs))
        Y = Y_new
        r += 1


def stay_unless(game: Game, i: int, target: cudd.Function, start: cudd.Function,
                deadline: Deadline) -> cudd.Function:
    """nu X: states from which the system can reach ``target`` or stay where ``A_i`` fails."""
    not_assumption = ~game.env_liveness[i]
    X = start
    while True:
        deadline.check("the inner fixpoint X")
        X_new = cpre(game, target | (not_assumption & game.prime(X)))
        if X_new == X:
            return X
        X = X_new


def epre(game: Game, target: cudd.Function) -> cudd.Function:
    """States with some joint move (both players cooperating) into ``target``."""
    step = cudd.and_exists(game.sys_trans, target, game.outputs_next)
    return cudd.and_exists(game.env_trans, step, game.inputs_next)


def fair_states(game: Game, deadline: Deadline) -> cudd.Function:
    """States with a joint run that keeps both safeties and meets every liveness, env and sys.

    Emerson-Lei: ``nu Z. /\\_F mu Y. epre((F /\\ Z') \\/ Y')`` over transition-based F.
    """
    fairness = [*game.env_liveness, *game.sys_liveness]
    Z = game.bdd.true
    while True:
        Z_old = Z
        for F in fairness:
            to_fair = F & game.prime(Z)
            Y = game.bdd.false
            while True:
                deadline.check("the satisfiability fixpoint")
                Y_new = Y | epre(game, to_fair | game.prime(Y))
                if Y_new == Y:
                    break
                Y = Y_new
            Z &= Y
        if Z == Z_old:
            return Z


def satisfiable(game: Game, deadline: Deadline) -> bool:
    """Raman and Kress-Gazit's satisfiability: some initial state starts a fair joint run."""
    start = game.env_init & game.sys_init
    if start == game.bdd.false:
        return False
    return (start & fair_states(game, deadline)) != game.bdd.false
