"""Minimal cores of the system's conjuncts, so that the dialog can name the phrases that conflict.

Deletion-based minimisation (as slugs' ``tools/findMinimalUnrealizableCore.py`` does it for
lines): drop one system conjunct at a time and keep it dropped when the spec stays
unsatisfiable (resp. unrealizable). Both properties are monotone in the set of system
conjuncts (fewer guarantees are easier to keep), so one pass leaves a core from which no single
conjunct can be removed: a minimal one. Range limits of integers are not conjuncts and always
stay. When the time runs out the pass stops and the core is returned as not minimal.
"""

from __future__ import annotations

from collections.abc import Callable

from common.spec import Conjunct
from services.synth import gr1
from services.synth.bdd_game import Game
from services.synth.deadline import Deadline
from services.synth.errors import SolveTimeout


def unsatisfiable_core(game: Game, deadline: Deadline) -> tuple[list[Conjunct], bool]:
    """A minimal set of system conjuncts that keeps the verdict unsatisfiable.

    That is: still unrealizable, and no cooperating environment lets them hold together. (Fewer
    guarantees may turn the spec realizable while still unsatisfiable in the cooperative sense,
    when the system can win by making the environment break an assumption.)
    """
    def still_unsatisfiable(g: Game) -> bool:
        return (not gr1.solve(g, deadline, stop_if_losing=True).realizable
                and not gr1.satisfiable(g, deadline))
    return _minimise(game, still_unsatisfiable, deadline)


def unrealizable_core(game: Game, deadline: Deadline) -> tuple[list[Conjunct], bool]:
    """A minimal set of system guarantees that is still unrealizable."""
    return _minimise(game, lambda g: not gr1.solve(g, deadline, stop_if_losing=True).realizable,
                     deadline)


def _minimise(game: Game, still_fails: Callable[[Game], bool], deadline: Deadline
              ) -> tuple[list[Conjunct], bool]:
    system = set(game.system_parts())
    core = sorted(system)
    minimal = True
    for index in list(core):
        trial = [k for k in core if k != index]
        keep = set(trial)
        parts = [p for k, p in enumerate(game.parts) if k not in system or k in keep]
        try:
            if still_fails(game.with_parts(parts)):
                core = trial
        except SolveTimeout:
            minimal = False
            break
    return [game.parts[k].conjunct for k in core], minimal
