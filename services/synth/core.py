"""The synth service's one entry point: a spec in, a verdict and what goes with it out.

``synthesize`` answers one request (the service adapter and ``specrepair synth`` call it);
``repair`` runs the paper's loop greedily for ``specrepair synth --repair``: accept the first
ranked candidate, re-synthesize, mine again, until realizable or nothing is left to propose.
Both are pure: no bus, no files. Errors are typed (``services.synth.errors``).
"""

from __future__ import annotations

from collections.abc import Collection, Mapping

import msgspec

from common.spec import Assumption, Conjunct, Spec, SpecError
from common.strategy import MAX_STATES
from common.synthesis import SynthOutcome, Verdict
from services.synth import gr1
from services.synth.bdd_game import MAX_BITS, Game, encode
from services.synth.cudd import cudd
from services.synth.deadline import Deadline

# Strategies, counter-strategies, mining and cores are imported where they are needed: a
# verdict alone needs none of them (and `specrepair synth` starts faster without).

__all__ = ["synthesize", "repair", "verdict_of", "MAX_STATES", "MAX_BITS"]


def synthesize(spec: Spec, *, init_state: Mapping[str, bool] | None = None,
               want_strategy: bool = False, want_counterstrategy: bool = False,
               mine: bool = False, rejected: Collection[str] = (), want_core: bool = True,
               time_limit_s: float = 60.0, max_states: int = MAX_STATES,
               max_bits: int = MAX_BITS, deadline: Deadline | None = None) -> SynthOutcome:
    """Decide ``spec`` (with the env initial state ``init_state`` added, if given).

    Realizable: the controller if ``want_strategy``. Unrealizable: the counter-strategy if
    ``want_counterstrategy``, mined candidates if ``mine`` (never one in ``rejected``), and a
    minimal unrealizable core if ``want_core``. Unsatisfiable: a minimal unsatisfiable core if
    ``want_core``. The time limit covers encoding (parsing each formula, building its BDD);
    a ``deadline`` given instead, already running, also covers what came before (reading).
    Raises SpecError, SpecTooLarge, SolveTimeout or StrategyTooLarge.
    """
    deadline = deadline or Deadline(time_limit_s)
    game = _game(spec, init_state, max_bits, deadline)
    return _decide(game, deadline, want_strategy=want_strategy,
                   want_counterstrategy=want_counterstrategy, mine=mine,
                   rejected=set(rejected), want_core=want_core, max_states=max_states)


def verdict_of(spec: Spec, *, time_limit_s: float = 60.0, max_bits: int = MAX_BITS) -> Verdict:
    """Only the verdict, with the early exit of the outer fixpoint (the benchmark's measure)."""
    return synthesize(spec, want_core=False, time_limit_s=time_limit_s,
                      max_bits=max_bits).verdict


def repair(spec: Spec, *, init_state: Mapping[str, bool] | None = None,
           rejected: Collection[str] = (), want_strategy: bool = False, want_core: bool = True,
           time_limit_s: float = 60.0, max_states: int = MAX_STATES,
           max_bits: int = MAX_BITS, deadline: Deadline | None = None) -> SynthOutcome:
    """Accept every first-ranked candidate in turn until realizable or none is left.

    The outcome's ``verdict`` and ``core`` (if ``want_core``) are those of ``spec`` itself;
    ``assumptions`` are the accepted ones in order and ``repaired_verdict`` the verdict with all
    of them added.
    """
    deadline = deadline or Deadline(time_limit_s)
    refused = set(rejected)
    first = _decide(_game(spec, init_state, max_bits, deadline), deadline,
                    want_strategy=want_strategy, want_counterstrategy=False, mine=True,
                    rejected=refused, want_core=want_core, max_states=max_states)
    accepted = []
    current = first
    while current.verdict == "unrealizable" and current.candidates:
        choice = current.candidates[0]
        accepted.append(choice)
        refused.add(choice.formula)
        repaired = spec.with_conjuncts([assumed(a) for a in accepted])
        current = _decide(_game(repaired, init_state, max_bits, deadline), deadline,
                          want_strategy=want_strategy, want_counterstrategy=False, mine=True,
                          rejected=refused, want_core=False, max_states=max_states)
    return SynthOutcome(
        verdict=first.verdict, seconds=deadline.elapsed(), core=first.core,
        core_minimal=first.core_minimal, controller=current.controller,
        candidates=current.candidates, assumptions=accepted, repaired_verdict=current.verdict)


def assumed(assumption: Assumption) -> Conjunct:
    """An accepted assumption as a conjunct in slugs' prefix notation, which reads any declared
    name (a slugsin spec's names need not fit the infix syntax: ``X``, ``1a``, ``a-b``)."""
    literals = [name if value else f"! {name}" for name, value in assumption.literals.items()]
    formula = "& " * (len(literals) - 1) + " ".join(literals)
    return msgspec.structs.replace(assumption.conjunct(), formula=formula)


def _game(spec: Spec, init_state: Mapping[str, bool] | None, max_bits: int,
          deadline: Deadline) -> Game:
    game = encode(spec, max_bits=max_bits, check=deadline.check)
    if init_state:
        game = game.with_env_init(initial_state(game, init_state))
    return game


def initial_state(game: Game, valuation: Mapping[str, bool]) -> cudd.Function:
    """The env initial-state formula of a perceived valuation of (Boolean) inputs."""
    u = game.bdd.true
    for name, value in valuation.items():
        if name not in game.inputs:
            kind = "an output" if name in game.outputs else "unknown"
            raise SpecError(f"initial state names {name!r}, which is {kind}, not an input")
        if not isinstance(value, bool):
            raise SpecError(f"initial state gives {name!r} the non-Boolean value {value!r}")
        u &= game.bdd.var(name) if value else ~game.bdd.var(name)
    return u


def _decide(game: Game, deadline: Deadline, *, want_strategy: bool, want_counterstrategy: bool,
            mine: bool, rejected: set[str], want_core: bool, max_states: int) -> SynthOutcome:
    full = want_strategy or want_counterstrategy or mine
    solution = gr1.solve(game, deadline, stop_if_losing=not full)
    if solution.realizable:
        controller = None
        if want_strategy:
            from services.synth.strategy import extract_controller
            controller = extract_controller(game, solution, deadline, max_states=max_states)
        return SynthOutcome(verdict="realizable", seconds=deadline.elapsed(),
                            controller=controller)
    if not gr1.satisfiable(game, deadline):
        core, minimal = _core(game, deadline, "unsatisfiable") if want_core else ([], True)
        return SynthOutcome(verdict="unsatisfiable", seconds=deadline.elapsed(), core=core,
                            core_minimal=minimal)
    counter = None
    candidates = []
    if want_counterstrategy or mine:
        from services.synth.counterstrategy import extract_counterstrategy
        counter = extract_counterstrategy(game, deadline, max_states=max_states)
    if mine:
        from services.synth.mining import mine_assumptions
        candidates = mine_assumptions(game, counter, solution.Z, deadline, rejected=rejected)
    core, minimal = _core(game, deadline, "unrealizable") if want_core else ([], True)
    return SynthOutcome(verdict="unrealizable", seconds=deadline.elapsed(),
                        counterstrategy=counter if want_counterstrategy else None,
                        candidates=candidates, core=core, core_minimal=minimal)


def _core(game: Game, deadline: Deadline, verdict: Verdict):
    """A minimal core of the system's conjuncts for ``verdict``, and whether it is minimal."""
    from services.synth import cores
    if verdict == "unsatisfiable":
        return cores.unsatisfiable_core(game, deadline)
    return cores.unrealizable_core(game, deadline)
