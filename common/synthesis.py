"""What one synthesis run answers, shared so that messages and the command line can embed it."""

from __future__ import annotations

from typing import Annotated, Literal

import msgspec
from msgspec import Meta

from common.spec import Assumption, Conjunct
from common.strategy import Controller, CounterStrategy

Verdict = Literal["realizable", "unrealizable", "unsatisfiable"]


class SynthOutcome(msgspec.Struct, frozen=True, kw_only=True):
    """Verdict, strategies, mined candidates, core and (for a repair) the accepted assumptions.

    ``candidates`` are ranked: those that make the spec realizable on their own first, then
    those that enlarge the system's winning region, then the rest; weakest (fewest literals)
    first within each group. ``core`` is a minimal unsatisfiable core of the system's conjuncts
    (unsatisfiable) or a minimal unrealizable core of its guarantees (unrealizable);
    ``core_minimal`` is False when the time limit cut the minimisation short.
    """

    verdict: Verdict
    seconds: Annotated[float, Meta(ge=0.0)] = 0.0
    controller: Controller | None = None
    counterstrategy: CounterStrategy | None = None
    candidates: list[Assumption] = []
    core: list[Conjunct] = []
    core_minimal: bool = True
    # For a repair: the assumptions accepted, in order, and the verdict with all of them added.
    assumptions: list[Assumption] = []
    repaired_verdict: Verdict | None = None
