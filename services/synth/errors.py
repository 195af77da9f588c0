"""Typed errors of the synth service; each message names the offending value."""

from __future__ import annotations

from common.spec import SpecError

__all__ = ["SpecError", "SynthError", "SolveTimeout", "SpecTooLarge", "StrategyTooLarge"]


class SynthError(Exception):
    """Base of the errors synth raises for a request it cannot answer."""


class SolveTimeout(SynthError):
    """The solve went past its time limit and was stopped."""

    def __init__(self, limit_s: float, stage: str):
        self.limit_s, self.stage = limit_s, stage
        super().__init__(f"solve stopped after its time limit of {limit_s:g} s (during {stage})")

    def __reduce__(self):
        return (type(self), (self.limit_s, self.stage))


class SpecTooLarge(SynthError):
    """The spec has more variables (bits) than the solver accepts."""

    def __init__(self, bits: int, limit: int):
        self.bits, self.limit = bits, limit
        super().__init__(f"spec has {bits} Boolean variables after bit-blasting; the limit is"
                         f" {limit}")

    def __reduce__(self):
        return (type(self), (self.bits, self.limit))


class StrategyTooLarge(SynthError):
    """An explicit controller or counter-strategy would have more states than allowed."""

    def __init__(self, what: str, limit: int):
        self.what, self.limit = what, limit
        super().__init__(f"explicit {what} has more than {limit} states (the bound)")

    def __reduce__(self):
        return (type(self), (self.what, self.limit))
