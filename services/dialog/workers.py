"""Which worker of a service gets the next query: the live ones, least in flight first (pure).

The grounder and synth may run as several workers, on this machine or others, each alive as
``specrepair/alive/<service>/<worker>`` (a worker started without an id is alive as
``specrepair/alive/<service>`` and answers the service's v1 key: its id here is None). The
dialog's adapter asks ``pick`` before each query, counts it in flight with ``begin`` and
``end``, and tells of tokens coming and going with ``seen``. Among the workers with the fewest
queries in flight the one picked longest ago goes first, so that equal workers take turns.

Thread-safe: queries run on the dialog's call threads, tokens arrive on Zenoh's.
"""

from __future__ import annotations

import itertools
import threading
from collections.abc import Iterable

NOBODY = object()  # ``pick``'s answer when no worker of the service is alive


class Workers:
    """The live workers of each service and the queries in flight on each."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._live: dict[str, dict[str | None, list[int]]] = {}  # -> [in flight, last picked]
        self._turns = itertools.count(1)

    def seen(self, service: str, worker: str | None, alive: bool) -> None:
        """A worker's liveliness token appeared (``alive``) or went away."""
        with self._lock:
            live = self._live.setdefault(service, {})
            if alive:
                live.setdefault(worker, [0, 0])
            else:
                live.pop(worker, None)

    def known(self, service: str) -> bool:
        """Whether any worker of ``service`` was ever seen (else its queries go to the key the
        call names, as they would without workers)."""
        with self._lock:
            return service in self._live

    def alive(self, service: str, worker: str | None) -> bool:
        with self._lock:
            return worker in self._live.get(service, {})

    def live(self, service: str) -> list[str | None]:
        with self._lock:
            return sorted(self._live.get(service, {}), key=lambda w: (w is not None, w or ""))

    def pick(self, service: str, avoid: Iterable[str | None] = ()) -> str | None | object:
        """The worker the next query of ``service`` goes to, not one of ``avoid``: the fewest
        queries in flight, then the one picked longest ago; NOBODY when none is alive."""
        avoid = set(avoid)
        with self._lock:
            live = self._live.get(service, {})
            candidates = [w for w in live if w not in avoid]
            if not candidates:
                return NOBODY
            chosen = min(candidates, key=lambda w: (live[w][0], live[w][1]))
            live[chosen][1] = next(self._turns)
            return chosen

    def begin(self, service: str, worker: str | None) -> None:
        with self._lock:
            state = self._live.get(service, {}).get(worker)
            if state is not None:
                state[0] += 1

    def end(self, service: str, worker: str | None) -> None:
        with self._lock:
            state = self._live.get(service, {}).get(worker)
            if state is not None and state[0] > 0:
                state[0] -= 1

    def in_flight(self, service: str) -> dict[str | None, int]:
        with self._lock:
            return {w: state[0] for w, state in self._live.get(service, {}).items()}
