"""Who has the robot, and who waits for it: the lease and its fair queue, pure (no bus, no
threads, no clock of its own), carried out by the dialog's adapter (``service.py``).

The stack has one robot. A holder — a conversation (the id its client chose), or a session
outside any — asks for it before its first session loads a scene or perceives; it gets it when
nobody holds it, else it waits in line, first come, first served, and is told its place
("you are second in line": the holder served now is first) and told again when it changes.
The holder keeps the robot for its whole conversation: between its sessions too, until it
ends, or nothing happened in it (no utterance, nothing the robot did for it) for ``idle_s``;
``warn_s`` before that the robot says so. Then the next in line gets it.

``fresh`` on a grant says the robot's world is not the holder's own any more (another holder
had the robot since, or it never had it): a session that would go on in the world as the last
run left it must load its scene again.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field


@dataclass(frozen=True)
class LeaseLimits:
    idle_s: float = 300.0   # a holder that did nothing this long lets the robot go
    warn_s: float = 30.0    # it is told this long before

    def __post_init__(self) -> None:
        if not (self.idle_s > 0 and 0 <= self.warn_s < self.idle_s):
            raise ValueError(f"lease limits need idle_s > warn_s >= 0 (idle_s {self.idle_s:g},"
                             f" warn_s {self.warn_s:g})")


@dataclass(frozen=True)
class Granted:
    """``holder`` has the robot now; ``fresh``: its world is not the holder's own."""

    holder: str
    fresh: bool


@dataclass(frozen=True)
class InLine:
    """``holder`` waits; ``place`` 2 is second in line (the one served now is first)."""

    holder: str
    place: int


@dataclass(frozen=True)
class Warned:
    """``holder`` did nothing for ``idle_s - warn_s``: it lets the robot go in ``warn_s``."""

    holder: str
    left_s: float


@dataclass(frozen=True)
class Expired:
    """``holder`` did nothing for ``idle_s``: it does not have the robot any more."""

    holder: str
    idle_s: float


Notice = Granted | InLine | Warned | Expired


@dataclass
class Lease:
    limits: LeaseLimits = LeaseLimits()
    holder: str | None = None
    line: deque[str] = field(default_factory=deque)
    last_holder: str | None = None  # whose world the robot has
    _active: float = 0.0            # when the holder last did something
    _warned: bool = False

    def ask(self, holder: str, now: float) -> list[Notice]:
        """``holder`` wants the robot: granted at once when it is free (or already its), else
        its place in line (asked again: its place, unchanged)."""
        if self.holder == holder:
            self.touch(holder, now)
            return [Granted(holder, fresh=False)]
        if self.holder is None:
            return [self._grant(holder, now)]
        if holder not in self.line:
            self.line.append(holder)
        return [InLine(holder, self.place(holder))]

    def place(self, holder: str) -> int:
        """1 for the holder, 2 for the first one waiting, ...; 0 for one not in line."""
        if holder == self.holder:
            return 1
        try:
            return self.line.index(holder) + 2
        except ValueError:
            return 0

    def holds(self, holder: str) -> bool:
        return self.holder == holder

    def touch(self, holder: str, now: float) -> None:
        """Something happened in ``holder``'s conversation: its idle time starts again."""
        if self.holder == holder:
            self._active, self._warned = now, False

    def release(self, holder: str, now: float) -> list[Notice]:
        """``holder`` is done (or called off while waiting): the next one is served, and every
        one whose place changed is told."""
        if self.holder == holder:
            self.holder = None
            return self._next(now)
        if holder in self.line:
            behind = list(self.line)[self.line.index(holder) + 1:]
            self.line.remove(holder)
            return [InLine(h, self.place(h)) for h in behind]
        return []

    def tick(self, now: float) -> list[Notice]:
        """What the time brought: a warning to an idle holder, or its lease expired (and the
        next one served)."""
        if self.holder is None:
            return self._next(now)
        idle = now - self._active
        if idle >= self.limits.idle_s:
            holder, self.holder = self.holder, None
            return [Expired(holder, self.limits.idle_s)] + self._next(now)
        if not self._warned and idle >= self.limits.idle_s - self.limits.warn_s:
            self._warned = True
            return [Warned(self.holder, self.limits.idle_s - idle)]
        return []

    def _next(self, now: float) -> list[Notice]:
        if not self.line:
            return []
        granted = self._grant(self.line.popleft(), now)
        return [granted] + [InLine(h, self.place(h)) for h in self.line]

    def _grant(self, holder: str, now: float) -> Granted:
        fresh = self.last_holder != holder
        self.holder = self.last_holder = holder
        self._active, self._warned = now, False
        return Granted(holder, fresh)


_ORDINALS = ("first", "second", "third", "fourth", "fifth", "sixth", "seventh", "eighth",
             "ninth", "tenth")


def place_words(place: int) -> str:
    """"second in line", ..., "number 11 in line"."""
    if 1 <= place <= len(_ORDINALS):
        return f"{_ORDINALS[place - 1]} in line"
    return f"number {place} in line"
