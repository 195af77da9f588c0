"""Which conversation holds this robot's cell, as the dialog says, and the check every request
that changes the cell goes through (pure: no bus).

The dialog leases a cell to one conversation at a time and tells the cell's robot so
(``specrepair/robot/<cell>/v2/lease``: a fresh lease id per grant, None when nobody holds it);
each load, reset or run it sends names the lease of the conversation it is for. A request whose
lease is not the one the cell is under is refused with the reason in one line, so that a session
never touches a cell it does not hold (a conversation let go while its request was on the way,
or a dialog that lost track of its leases). Reading the loaded scene needs no lease.
"""

from __future__ import annotations

import logging
import threading

log = logging.getLogger(__name__)


class CellLease:
    """The lease the cell is under now (None: nobody's)."""

    def __init__(self, cell: str):
        self.cell = cell
        self._lease: str | None = None
        self._lock = threading.Lock()
        self.refused = 0  # requests refused for want of the cell's lease

    @property
    def lease(self) -> str | None:
        return self._lease

    def grant(self, lease: str | None) -> str | None:
        """The dialog says the cell is under ``lease`` now (None: nobody's); returns it."""
        with self._lock:
            if lease != self._lease:
                log.info("cell %s is %s", self.cell,
                         f"under lease {lease}" if lease else "leased to nobody")
            self._lease = lease
            return lease

    def refusal(self, lease: str | None, what: str) -> str | None:
        """Why a ``what`` ("load", "run", ...) naming ``lease`` is refused, or None if the cell
        is under that lease."""
        with self._lock:
            held = self._lease
        if held is not None and lease == held:
            return None
        self.refused += 1
        if held is None:
            why = (f"cell {self.cell} is not leased to any conversation, so it takes no "
                   f"{what}: the dialog leases it first")
        elif lease is None:
            why = (f"this {what} names no lease, and cell {self.cell} is leased to a "
                   f"conversation")
        else:
            why = (f"cell {self.cell} is leased to another conversation, not to the one this "
                   f"{what} is for")
        log.warning("refused a %s: %s", what, why)
        return why
