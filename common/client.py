"""A typed client of the bus: requests to queryables, subscriptions, liveliness.

Used by the command line, the dialog's adapter, benchmarks and tests. Every request has a
timeout; an error reply becomes ``RemoteError`` carrying the typed ``ErrorReply``.
"""

from __future__ import annotations

import contextlib
import itertools
import re
import threading
from collections.abc import Callable, Sequence
from typing import Any

import zenoh

from common import config as bus_config
from common.codec import (ERROR_CODEC, DecodeError, publisher_options, reply_codec,
                          request_codec, sample_codec)
from common.keys import ALIVE_ALL, alive_instance, alive_name, alive_service
from common.messages import ErrorReply

# A name a front end gives one of those it speaks for (the web page: a hash of a tab's id),
# sent as the sample's attachment beside its session's id (``common.runner.sender_of``).
SENDER = re.compile(r"^[A-Za-z0-9_-]{1,64}$")


class BusError(Exception):
    """A request that got no usable answer."""


class NoReply(BusError):
    """Nobody answered within the timeout (the service is down or busy)."""


class Unreachable(BusError):
    """The session could not be opened: no router answers at the configured endpoints, or it
    refused the session's credentials (Zenoh does not tell the two apart)."""


class RemoteError(BusError):
    """The service answered with ``reply_err``."""

    def __init__(self, key: str, error: ErrorReply):
        super().__init__(f"{error.service or key}: {error.code}: {error.message}")
        self.key, self.error = key, error


class BusClient:
    """A client session; use it as a context manager."""

    def __init__(self, zconfig: zenoh.Config | None = None, *,
                 connect: Sequence[str] | None = None):
        self._config = zconfig if zconfig is not None else bus_config.client_config(connect)
        self._stack = contextlib.ExitStack()
        self.session: zenoh.Session | None = None

    def __enter__(self) -> "BusClient":
        try:
            self.session = self._stack.enter_context(zenoh.open(self._config))
        except zenoh.ZError as exc:
            # Zenoh's message ends with the Rust source location; keep the reason only.
            reason = str(exc).split(" at /", 1)[0].strip().rstrip("!")
            raise Unreachable(f"{reason}: no router there, or it refused this client's "
                              f"credentials") from None
        return self

    def __exit__(self, *exc: object) -> None:
        self._stack.close()
        self.session = None

    def request(self, key: str, message: Any, *, timeout: float = 10.0) -> Any:
        """Send ``message`` to the queryable on ``key`` and return its decoded reply."""
        return request_on(self.session, key, message, timeout=timeout)

    def subscribe(self, key: str, callback: Callable[[Any], None],
                  on_bad: Callable[[DecodeError], None] | None = None) -> zenoh.Subscriber:
        """Call ``callback(message)`` for every valid sample on ``key``; the caller owns the
        returned subscriber (undeclare it, or use it in a ``with``). Keep callbacks short."""
        codec = sample_codec(key)

        def on_sample(sample: zenoh.Sample) -> None:
            try:
                message = codec.decode(sample.payload.to_bytes())
            except DecodeError as exc:
                if on_bad is not None:
                    on_bad(exc)
                return
            callback(message)
        return self.session.declare_subscriber(key, on_sample)

    def publisher(self, key: str, *, sender: str | None = None) -> Callable[[Any], None]:
        """A function that publishes typed messages on ``key``, declared in this session;
        ``sender``: a name the front end gives whom it speaks for (one of its tabs), written
        beside the session's id (``common.runner.sender_of``)."""
        if sender is not None and not SENDER.match(sender):
            raise ValueError(f"bad sender {sender!r}: 1-64 of a-z, A-Z, 0-9, '-' and '_'")
        attachment = None if sender is None else sender.encode()
        codec = sample_codec(key)
        publisher = self._stack.enter_context(
            self.session.declare_publisher(key, **publisher_options(key)))
        numbers = itertools.count()

        def put(message: Any) -> None:
            # the sample says which session sent it, so that a service can share its work out
            # fairly between senders (common.runner.sender_of)
            publisher.put(codec.encode(message), encoding=codec.encoding,
                          source_info=zenoh.SourceInfo(publisher.id, next(numbers)),
                          attachment=attachment)
        return put

    def alive(self, *, timeout: float = 2.0) -> list[str]:
        """The services whose liveliness tokens are declared now, sorted."""
        names = {alive_service(reply.ok.key_expr)
                 for reply in self.session.liveliness().get(ALIVE_ALL, timeout=timeout)
                 if reply.ok is not None}
        return sorted(names - {None})

    def workers(self, *, timeout: float = 2.0) -> dict[str, list[str]]:
        """The instance ids alive now, per service that has any (workers, cells), sorted."""
        found: dict[str, set[str]] = {}
        for reply in self.session.liveliness().get(ALIVE_ALL, timeout=timeout):
            if reply.ok is not None:
                named = alive_instance(reply.ok.key_expr)
                if named is not None and named[1] is not None:
                    found.setdefault(named[0], set()).add(named[1])
        return {service: sorted(ids) for service, ids in sorted(found.items())}

    def alive_names(self, *, timeout: float = 2.0) -> list[str]:
        """What is up, by token: services, and instances as ``robot/c2``, sorted."""
        names = {alive_name(reply.ok.key_expr)
                 for reply in self.session.liveliness().get(ALIVE_ALL, timeout=timeout)
                 if reply.ok is not None}
        return sorted(names - {None})

    def watch_presence(self, callback: Callable[[str, bool], None]) -> zenoh.Subscriber:
        """Call ``callback(name, alive)`` (``dialog``, or ``robot/c2`` for an instance) for every token now declared and each
        time one appears or goes away; the caller owns the returned subscriber."""
        return watch_presence(self.session, callback)

    def connected(self) -> bool:
        """Whether the session has a router to talk to now."""
        return bool(list(self.session.info.routers_zid()))


def watch_presence(session: zenoh.Session,
                   callback: Callable[[str, bool], None]) -> zenoh.Subscriber:
    """``callback(service, alive)`` for the services' liveliness tokens, those declared now
    first: a token goes away at once when its process dies or the router does (the
    connection closes), and within Zenoh's lease when a machine stops answering. A service
    that runs as several instances (workers) is alive while any one of them is: ``alive``
    False only when the last goes."""
    live: dict[str, set[str | None]] = {}
    lock = threading.Lock()

    def on_instance(service: str, instance: str | None, alive: bool) -> None:
        with lock:
            instances = live.setdefault(service, set())
            before = bool(instances)
            (instances.add if alive else instances.discard)(instance)
            now = bool(instances)
        if alive or before != now:
            callback(service, now)
    return watch_instances(session, on_instance)


def watch_instances(session: zenoh.Session,
                    callback: Callable[[str, str | None, bool], None]) -> zenoh.Subscriber:
    """``callback(service, instance, alive)`` for every liveliness token, one instance's
    (a worker's id) or a service's own (``instance`` None), those declared now first."""
    def on_sample(sample: zenoh.Sample) -> None:
        found = alive_instance(sample.key_expr)
        if found is not None:
            callback(found[0], found[1], sample.kind == zenoh.SampleKind.PUT)
    return session.liveliness().declare_subscriber(ALIVE_ALL, on_sample, history=True)


def request_on(session: zenoh.Session, key: str, message: Any, *, timeout: float = 10.0) -> Any:
    """Send ``message`` to the queryable on ``key`` over an open ``session`` (a service's own)
    and return its decoded reply; RemoteError on ``reply_err``, NoReply past ``timeout``."""
    codec = request_codec(key)
    replies = session.get(key, payload=codec.encode(message), encoding=codec.encoding,
                          timeout=timeout)
    for reply in replies:
        sample = reply.ok  # each read of ``ok`` wraps the sample anew
        if sample is not None:
            return reply_codec(key).decode(sample.payload.to_bytes())
        try:
            error = ERROR_CODEC.decode(reply.err.payload.to_bytes())
        except DecodeError:
            error = ErrorReply(code="internal", message=reply.err.payload.to_string()[:2000])
        raise RemoteError(key, error)
    raise NoReply(f"no reply on {key} within {timeout:g} s (is the service running?)")
