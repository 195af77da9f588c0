"""Who has which robot, and who waits for one: the leases of the cells and their fair queue,
pure (no bus, no threads, no clock of its own), carried out by the dialog's adapter
(``robot_line.py``).

A cell is one robot with its perception, known by its id (``c1``, ``c2``, ...) while its robot's
liveliness token is up. A holder — a conversation (the id its client chose), or a session
outside any — asks for a robot before its first session loads a scene or perceives; it gets a
free cell (the one whose world is its own, if that is free; else the first free one), or it
waits in line, first come, first served, and is told its place ("you are second in line": the
ones served now are first) and told again when it changes. The holder keeps its cell for its
whole conversation: between its sessions too, until it ends, or nothing happened in it (no
utterance, nothing the robot did for it) for ``idle_s``; ``warn_s`` before that it is told so.
Then the next in line gets the cell.

A cell whose robot is lost (its token gone) is not leased again until it is back; its holder
is told (``Lost``) and lets it go, and nobody else is touched.

Every grant has a number of its own (``grant_of``): the cell's robot is told it, and refuses a
request of anyone else's (``services/robot/cell_lease.py``).

``fresh`` on a grant says the cell's world is not the holder's own (another holder had it
since, or it never had it): a session that would go on in the world as the last run left it
must load its scene again.
"""

from __future__ import annotations

import re
from collections import deque
from dataclasses import dataclass, field


@dataclass(frozen=True)
class LeaseLimits:
    idle_s: float = 300.0   # a holder that did nothing this long lets its cell go
    warn_s: float = 30.0    # it is told this long before

    def __post_init__(self) -> None:
        if not (self.idle_s > 0 and 0 <= self.warn_s < self.idle_s):
            raise ValueError(f"lease limits need idle_s > warn_s >= 0 (idle_s {self.idle_s:g},"
                             f" warn_s {self.warn_s:g})")


@dataclass(frozen=True)
class Granted:
    """``holder`` has ``cell`` now; ``fresh``: its world is not the holder's own."""

    holder: str
    fresh: bool
    cell: str = ""


@dataclass(frozen=True)
class InLine:
    """``holder`` waits; ``place`` 2 is second in line (the ones served now are first)."""

    holder: str
    place: int


@dataclass(frozen=True)
class Warned:
    """``holder`` did nothing for ``idle_s - warn_s``: it lets its cell go in ``warn_s``."""

    holder: str
    left_s: float


@dataclass(frozen=True)
class Expired:
    """``holder`` did nothing for ``idle_s``: it does not have its cell any more."""

    holder: str
    idle_s: float


@dataclass(frozen=True)
class Lost:
    """``cell``'s robot went away while ``holder`` had it: it has no cell any more."""

    holder: str
    cell: str


Notice = Granted | InLine | Warned | Expired | Lost


@dataclass
class Lease:
    limits: LeaseLimits = LeaseLimits()
    # cell -> its holder (None: free), for every cell known and up; lost ones apart
    cells: dict[str, str | None] = field(default_factory=dict)
    lost: set[str] = field(default_factory=set)
    line: deque[str] = field(default_factory=deque)
    world_of: dict[str, str] = field(default_factory=dict)  # cell -> whose world it has
    # cell -> the number of the grant it is under (one count for all grants): the robot is
    # told it, and takes requests only of that grant's holder
    grants: dict[str, int] = field(default_factory=dict)
    _granted: int = 0
    _active: dict[str, float] = field(default_factory=dict)  # holder -> last did something
    _warned: set[str] = field(default_factory=set)

    # --- the cells -----------------------------------------------------------------------

    def add_cell(self, cell: str, now: float) -> list[Notice]:
        """``cell`` is up (new, or back after it was lost): free, and the line is served."""
        self.lost.discard(cell)
        self.cells.setdefault(cell, None)
        return self._serve(now)

    def lose_cell(self, cell: str, now: float) -> list[Notice]:
        """``cell``'s robot is gone: not leased until it is back; its holder is told."""
        if cell not in self.cells:
            return []
        holder = self.cells.pop(cell)
        self.lost.add(cell)
        self.world_of.pop(cell, None)
        self.grants.pop(cell, None)
        if holder is None:
            return []
        self._active.pop(holder, None)
        self._warned.discard(holder)
        return [Lost(holder, cell)]

    def cell_of(self, holder: str) -> str | None:
        return next((c for c, h in self.cells.items() if h == holder), None)

    def holder_of(self, cell: str) -> str | None:
        return self.cells.get(cell)

    def grant_of(self, cell: str) -> int | None:
        """The number of the grant ``cell`` is under now (None: nobody holds it)."""
        return self.grants.get(cell)

    # --- the holders ---------------------------------------------------------------------

    def ask(self, holder: str, now: float) -> list[Notice]:
        """``holder`` wants a robot: granted at once when one is free (or it has one), else its
        place in line (asked again: its place, unchanged)."""
        cell = self.cell_of(holder)
        if cell is not None:
            self.touch(holder, now)
            return [Granted(holder, False, cell)]
        if holder not in self.line:
            free = self._free_for(holder)
            if free is not None and not self.line:
                return [self._grant(holder, free, now)]
            self.line.append(holder)
        return [InLine(holder, self.place(holder))]

    def place(self, holder: str) -> int:
        """1 for a holder with a cell, 2 for the first one waiting, ...; 0 for one not in
        line."""
        if self.cell_of(holder) is not None:
            return 1
        try:
            return self.line.index(holder) + 2
        except ValueError:
            return 0

    def holds(self, holder: str) -> bool:
        return self.cell_of(holder) is not None

    def touch(self, holder: str, now: float) -> None:
        """Something happened in ``holder``'s conversation: its idle time starts again."""
        if self.holds(holder):
            self._active[holder] = now
            self._warned.discard(holder)

    def release(self, holder: str, now: float) -> list[Notice]:
        """``holder`` is done (or called off while waiting): the next one is served, and every
        one whose place changed is told."""
        cell = self.cell_of(holder)
        if cell is not None:
            self.cells[cell] = None
            self.grants.pop(cell, None)
            self._active.pop(holder, None)
            self._warned.discard(holder)
            return self._serve(now)
        if holder in self.line:
            behind = list(self.line)[self.line.index(holder) + 1:]
            self.line.remove(holder)
            return [InLine(h, self.place(h)) for h in behind]
        return []

    def tick(self, now: float) -> list[Notice]:
        """What the time brought: a warning to an idle holder, or its lease expired (and the
        next one served)."""
        notices: list[Notice] = []
        for cell, holder in list(self.cells.items()):
            if holder is None:
                continue
            idle = now - self._active.get(holder, now)
            if idle >= self.limits.idle_s:
                self.cells[cell] = None
                self.grants.pop(cell, None)
                self._active.pop(holder, None)
                self._warned.discard(holder)
                notices.append(Expired(holder, self.limits.idle_s))
            elif holder not in self._warned and idle >= self.limits.idle_s - self.limits.warn_s:
                self._warned.add(holder)
                notices.append(Warned(holder, self.limits.idle_s - idle))
        return notices + self._serve(now)

    # --- inside ----------------------------------------------------------------------------

    def _free_for(self, holder: str) -> str | None:
        free = [c for c, h in self.cells.items() if h is None]
        own = [c for c in free if self.world_of.get(c) == holder]
        return (own or sorted(free, key=cell_order) or [None])[0]

    def _serve(self, now: float) -> list[Notice]:
        served: list[Notice] = []
        while self.line:
            cell = self._free_for(self.line[0])
            if cell is None:
                break
            served.append(self._grant(self.line.popleft(), cell, now))
        if not served:
            return []
        return served + [InLine(h, self.place(h)) for h in self.line]

    def _grant(self, holder: str, cell: str, now: float) -> Granted:
        fresh = self.world_of.get(cell) != holder
        self.cells[cell] = self.world_of[cell] = holder
        self._granted += 1
        self.grants[cell] = self._granted
        self._active[holder] = now
        self._warned.discard(holder)
        return Granted(holder, fresh, cell)


_CELL_ID = re.compile(r"^(?:(.+)-)?c([0-9]+)$")


def cell_order(cell: str) -> tuple:
    """The first machine's cells first, c2 before c10, then a joined machine's (``b-c1``),
    machine by machine; any other id last."""
    found = _CELL_ID.match(cell)
    if found is None:
        return (2, cell, 0, cell)
    machine = found.group(1) or ""
    return (1 if machine else 0, machine, int(found.group(2)), cell)


_ORDINALS = ("first", "second", "third", "fourth", "fifth", "sixth", "seventh", "eighth",
             "ninth", "tenth")


def place_words(place: int) -> str:
    """"second in line", ..., "number 11 in line"."""
    if 1 <= place <= len(_ORDINALS):
        return f"{_ORDINALS[place - 1]} in line"
    return f"number {place} in line"
