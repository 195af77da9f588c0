"""A wall-clock deadline checked between fixpoint iterations."""

from __future__ import annotations

import time

from services.synth.errors import SolveTimeout


class Deadline:
    """Raises ``SolveTimeout`` from ``check`` once ``limit_s`` seconds have passed."""

    def __init__(self, limit_s: float):
        self.limit_s = limit_s
        self.start = time.monotonic()
        self.end = self.start + limit_s

    def check(self, stage: str) -> None:
        """Raise if the time is up; ``stage`` names where the solve was."""
        if time.monotonic() > self.end:
            raise SolveTimeout(self.limit_s, stage)

    def expired(self) -> bool:
        return time.monotonic() > self.end

    def elapsed(self) -> float:
        return time.monotonic() - self.start
