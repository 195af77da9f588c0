"""How fast one tab may talk: a token bucket per tab over its utterances (instructions,
answers, recordings), so that one page cannot flood the dialog for everyone. Pure."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

BURST = 6            # utterances at once (a person answering several questions quickly)
PER_SECOND = 0.5     # then one every two seconds


@dataclass
class Bucket:
    burst: float = BURST
    per_second: float = PER_SECOND
    clock: Callable[[], float] = time.monotonic
    tokens: float = field(default=-1.0)
    at: float = field(default=0.0)

    def take(self) -> float:
        """0 when one more utterance may go now (and counts it); else the seconds to wait."""
        now = self.clock()
        if self.tokens < 0:
            self.tokens, self.at = self.burst, now
        self.tokens = min(self.burst, self.tokens + (now - self.at) * self.per_second)
        self.at = now
        if self.tokens >= 1:
            self.tokens -= 1
            return 0.0
        return (1 - self.tokens) / self.per_second
