"""The small service runner every specrepair service is built on.

A service states its interface in one place — the queryables it answers, the keys it subscribes
to, the keys it publishes, its background loops — and ``Service.run`` does the rest: it opens
the Zenoh session, declares the liveliness token ``specrepair/alive/<service>``, declares
everything inside one ExitStack, and serves until SIGTERM or SIGINT.

Every service is made the same way: its ``service.py`` has ``build(...) -> Service``, which
reads its settings, makes the object behind its handlers (``Service.core``, which tests reach)
and declares its keys and handlers on a fresh Service; and ``main = service_main(build)``, with
``before=`` what must happen before Zenoh's threads exist (loading a model, forking a server).

Queries and samples arrive on Zenoh's own channels (filled by Zenoh without taking the GIL); a
worker thread per key takes them from the channel, decodes them with the key's codec, calls the
handler, and replies. Undeclaring closes the channel, which ends the worker. Bad input gets ``reply_err`` with a typed
``ErrorReply`` on queryables; on subscribed keys it is counted and logged at most once a second.
A handler's crash is an ``internal`` error reply, never the end of the service.
"""

from __future__ import annotations

import argparse
import contextlib
import faulthandler
import logging
import signal
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import zenoh

from common import config as bus_config
from common.client import SENDER, watch_instances, watch_presence
from common.codec import (ERROR_CODEC, Codec, ContractBroken, DecodeError, publisher_options,
                          reply_codec, request_codec, sample_codec)
from common.keys import (ANY, CELL_SERVICES, WORKERS, alive_key, at, cell_from_env,
                         check_instance, contract, instance_key, key as v1_key, worker_key)
from common.messages import ErrorReply

log = logging.getLogger(__name__)

Handler = Callable[[Any], Any]


class ServiceError(Exception):
    """Raised by a handler to answer with ``reply_err``: a code of ``ErrorReply`` and a reason."""

    def __init__(self, code: str, message: str):
        super().__init__(message)
        self.code, self.message = code, message


class BadInputCounter:
    """Counts bad samples on one key and logs them at most once per ``interval`` seconds."""

    def __init__(self, key: str, interval: float = 1.0, clock: Callable[[], float] = time.monotonic):
        self.key, self.interval, self.clock = key, interval, clock
        self.total = 0
        self._unlogged = 0
        self._last_log = float("-inf")

    def add(self, reason: str) -> None:
        self.total += 1
        self._unlogged += 1
        now = self.clock()
        if now - self._last_log >= self.interval:
            log.warning("dropped %d bad sample(s) on %s (%d in all); last: %s",
                        self._unlogged, self.key, self.total, reason)
            self._unlogged, self._last_log = 0, now


class Publisher:
    """Publishes typed messages on one key once the service is running; with ``route``, on
    the key ``route(message)`` of the shape ``key`` (a session's own say)."""

    def __init__(self, key: str, route: Callable[[Any], str] | None = None):
        self.key, self.route = key, route
        self.codec: Codec = sample_codec(key)
        self._publisher: zenoh.Publisher | zenoh.Session | None = None
        self._options = publisher_options(key)
        self._closed = False

    def __call__(self, message: Any) -> None:
        publisher = self._publisher
        if publisher is None:
            if self._closed:  # a straggling thread during shutdown: nobody is listening anyway
                log.debug("dropped a %s on %s: the service has stopped",
                          type(message).__name__, self.key)
                return
            raise RuntimeError(f"publisher of {self.key} used before the service runs")
        try:
            data = self.codec.encode_checked(message)
        except ContractBroken as exc:  # never sent for every subscriber to fail on
            log.error("not published: %s", exc)
            return
        if self.route is None:
            publisher.put(data, encoding=self.codec.encoding)
        else:  # the session's put, on the message's own key
            publisher.put(self.route(message), data, **self._options)

    @property
    def has_subscribers(self) -> bool:
        return self._publisher is not None and self.route is None \
            and self._publisher.matching_status.matching


class _Queryable:
    def __init__(self, service: str, key: str, handler: Handler, capacity: int,
                 workers: int = 1):
        self.service, self.key, self.handler, self.capacity = service, key, handler, capacity
        self.workers = workers
        self._counting = threading.Lock()  # the counts, when several workers answer
        self.requests = request_codec(key)
        self.replies = reply_codec(key)
        self.answered = 0
        self.rejected = 0

    def declare(self, session: zenoh.Session, key: str | None = None) -> zenoh.Queryable:
        return session.declare_queryable(key or self.key,
                                         zenoh.handlers.FifoChannel(self.capacity))

    def serve(self, channel: zenoh.handlers.Handler) -> None:
        for query in _until_closed(channel):
            with query:  # dropping the query at once sends the querier its final reply
                self._answer(query)

    def _answer(self, query: zenoh.Query) -> None:
        try:
            payload = query.payload
            request = self.requests.decode(payload.to_bytes() if payload is not None else b"{}")
            reply = self.handler(request)
            query.reply(query.key_expr, self.replies.encode_checked(reply),
                        encoding=self.replies.encoding)
            with self._counting:
                self.answered += 1
            return
        except DecodeError as exc:
            error = ErrorReply(code="bad_request", message=str(exc)[:2000], service=self.service)
        except ServiceError as exc:
            error = ErrorReply(code=exc.code, message=exc.message[:2000], service=self.service)
        except ContractBroken as exc:
            log.error("%s", exc)
            error = ErrorReply(code="internal", message=str(exc)[:2000], service=self.service)
        except Exception as exc:  # a handler's bug must not take the service down
            log.exception("handler of %s failed", self.key)
            error = ErrorReply(code="internal", message=f"{type(exc).__name__}: {exc}"[:2000],
                               service=self.service)
        with self._counting:
            self.rejected += 1
        query.reply_err(ERROR_CODEC.encode(error), encoding=ERROR_CODEC.encoding)


def _until_closed(channel: zenoh.handlers.Handler):
    """The items of a Zenoh channel until its entity is undeclared."""
    while True:
        try:
            yield channel.recv()
        except zenoh.ZError:  # "channel is empty and closed"
            return


def sender_of(sample: zenoh.Sample) -> str | None:
    """The Zenoh session a sample says it came from (its source info, which the project's
    clients set on every sample and which a sender could set to anything), and the one it
    speaks for when a front end names them in the attachment (``zid/name``: a web page's tab,
    ``BusClient.publisher(sender=...)``): for sharing out work fairly between senders, never
    for deciding who may do what."""
    info = sample.source_info
    if info is None:
        return None
    zid = str(info.source_id.zid)
    attachment = sample.attachment
    if attachment is None:
        return zid
    try:
        name = attachment.to_bytes().decode("ascii")
    except (UnicodeDecodeError, ValueError):
        return zid
    return f"{zid}/{name}" if SENDER.match(name) else zid


class _Subscription:
    def __init__(self, key: str, handler: Handler, latest_only: bool,
                 on_bad: Callable[[bytes, DecodeError], None] | None = None,
                 with_sender: bool = False):
        self.key, self.handler, self.latest_only = key, handler, latest_only
        self.with_sender = with_sender
        self.on_bad = on_bad
        self.codec = sample_codec(key)
        self.bad = BadInputCounter(key)
        self.received = 0

    def declare(self, session: zenoh.Session) -> zenoh.Subscriber:
        # A ring of one keeps only the newest sample (camera frames); otherwise a bounded FIFO.
        channel = zenoh.handlers.RingChannel(1) if self.latest_only else zenoh.handlers.FifoChannel(1024)
        return session.declare_subscriber(self.key, channel)

    def serve(self, channel: zenoh.handlers.Handler) -> None:
        for sample in _until_closed(channel):
            payload = sample.payload.to_bytes()
            try:
                message = self.codec.decode(payload)
            except DecodeError as exc:
                self.bad.add(exc.reason)
                if self.on_bad is not None:
                    try:
                        self.on_bad(payload, exc)
                    except Exception:
                        log.exception("bad-input handler of %s failed", self.key)
                continue
            self.received += 1
            try:
                if self.with_sender:
                    self.handler(message, sender_of(sample))
                else:
                    self.handler(message)
            except Exception:
                log.exception("subscriber of %s failed", self.key)


class Service:
    """One service's interface and its run loop."""

    def __init__(self, name: str, *, description: str = "", core: Any = None,
                 instance: str | None = None):
        # A cell's robot and perception always serve a cell: ``instance``, else
        # ``SPECREPAIR_CELL``, else c1; their keys are declared with the instance for the ``*``
        # of each cell key (``keys.at``).
        if instance is None and name in CELL_SERVICES:
            instance = cell_from_env()
        alive_key(name)  # validates the name
        self.name, self.description = name, description
        # A worker's id (grounder, synth): it answers on its own instance keys too, and its
        # liveliness token is ``specrepair/alive/<service>/<instance>``; None: the one and only.
        self.instance = None if instance is None else check_instance(instance)
        self.core = core  # the object behind the handlers (a service's logic), if any
        self._queryables: list[_Queryable] = []
        self._subscriptions: list[_Subscription] = []
        self._publishers: list[Publisher] = []
        self._background: list[Callable[[threading.Event], None]] = []
        self._on_start: list[Callable[[zenoh.Session], None]] = []
        self._presence: list[Callable[[str, bool], None]] = []
        self._instances: list[Callable[[str, str | None, bool], None]] = []
        self.session: zenoh.Session | None = None
        self.stopping = threading.Event()
        self.ready = threading.Event()

    # --- the interface --------------------------------------------------------------------

    def queryable(self, key: str, *, capacity: int = 256,
                  workers: int = 1) -> Callable[[Handler], Handler]:
        """Answer queries on ``key`` with the decorated ``handler(request) -> reply``, in
        arrival order by ``workers`` threads (one: one at a time), up to ``capacity`` waiting
        (Zenoh holds back the rest). With several workers the handler must be thread-safe."""
        key = self.key(key)
        if contract(key).request is None:
            raise ValueError(f"{key} is not a query key")
        if workers < 1:
            raise ValueError(f"a queryable needs at least one worker, not {workers}")

        def register(handler: Handler) -> Handler:
            self._queryables.append(_Queryable(self.name, key, handler, capacity, workers))
            return handler
        return register

    def subscriber(self, key: str, *, latest_only: bool = False,
                   on_bad: Callable[[bytes, DecodeError], None] | None = None,
                   with_sender: bool = False) -> Callable[[Handler], Handler]:
        """Call the decorated ``handler(message)`` for every sample (or only the latest);
        ``on_bad(payload, error)`` for one that does not decode (after it is counted). With
        ``with_sender``, ``handler(message, sender)``: ``sender_of`` the sample."""
        key = self.key(key)

        def register(handler: Handler) -> Handler:
            self._subscriptions.append(_Subscription(key, handler, latest_only, on_bad,
                                                     with_sender))
            return handler
        return register

    def publisher(self, key: str, route: Callable[[Any], str] | None = None) -> Publisher:
        """A callable that publishes messages of ``key``'s type once the service runs; with
        ``route``, each on the key ``route(message)`` (of the shape ``key``)."""
        publisher = Publisher(self.key(key), route)
        self._publishers.append(publisher)
        return publisher

    def key(self, key_expr: str) -> str:
        """``key_expr`` as this service uses it: an instance key for its own instance."""
        return key_expr if self.instance is None else at(key_expr, self.instance)

    @property
    def identity(self) -> str:
        """The Zenoh user it runs as (``common.credentials``: ``robot-c2`` for cell c2's)."""
        from common.credentials import cell_identity
        if self.instance is not None and self.name in CELL_SERVICES:
            return cell_identity(self.name, self.instance)
        return self.name

    def background(self, loop: Callable[[threading.Event], None]) -> Callable:
        """Run ``loop(stop_event)`` in its own thread while the service runs."""
        self._background.append(loop)
        return loop

    def on_start(self, hook: Callable[[zenoh.Session], None]) -> Callable:
        """Call ``hook(session)`` once everything is declared, before serving."""
        self._on_start.append(hook)
        return hook

    def presence(self, handler: Callable[[str, bool], None]) -> Callable:
        """Call the decorated ``handler(name, alive)`` for every liveliness token (``name`` a
        service's, or ``service/instance``: ``robot/c2``)
        (those up at start first, then each one that appears or goes away); keep it short."""
        self._presence.append(handler)
        return handler

    def _worker_queryables(self) -> list[_Queryable]:
        """The queryables a worker with an id answers on its own key too."""
        if self.instance is None or self.name not in WORKERS:
            return []
        shared = v1_key(self.name, WORKERS[self.name])
        return [q for q in self._queryables if q.key == shared]

    def instance_presence(self, handler: Callable[[str, str | None, bool], None]) -> Callable:
        """Call the decorated ``handler(service, instance, alive)`` for every liveliness token
        (a worker's or a cell's, ``instance`` None for a service's own); keep it short."""
        self._instances.append(handler)
        return handler

    def declared_keys(self) -> dict[str, list[str]]:
        """The keys this service answers, subscribes to and publishes on, as it declared them
        (what its access grants must cover)."""
        # a worker's own key, whatever its id (the grant covers every worker's)
        shared = v1_key(self.name, WORKERS[self.name]) if self.name in WORKERS else None
        own = [instance_key(self.name, ANY, WORKERS[self.name])
               for q in self._queryables if q.key == shared]
        return {"answer": [q.key for q in self._queryables] + own,
                "subscribe": [s.key for s in self._subscriptions],
                "publish": [p.key for p in self._publishers]}

    def bad_input_counts(self) -> dict[str, int]:
        """Bad samples dropped per subscribed key, and bad requests per queryable."""
        counts = {s.key: s.bad.total for s in self._subscriptions}
        counts.update({q.key: q.rejected for q in self._queryables})
        return counts

    # --- running ---------------------------------------------------------------------------

    def run(self, argv: Sequence[str] | None = None) -> int:
        """Parse settings, open the session, serve until SIGTERM/SIGINT; the process's main."""
        parser = argparse.ArgumentParser(prog=f"python -m services.{self.name}",
                                         description=self.description or None)
        parser.add_argument("--connect", action="append", metavar="ENDPOINT",
                            help=f"Zenoh endpoint of the router (default {bus_config.DEFAULT_ENDPOINT}"
                                 f", or ${bus_config.CONNECT_ENV}, or ${bus_config.CONFIG_ENV})")
        parser.add_argument("--log-level", default="INFO",
                            choices=["DEBUG", "INFO", "WARNING", "ERROR"])
        if self.name in WORKERS:
            parser.add_argument("--worker", metavar="ID",
                                help="this worker's id ([a-z0-9][a-z0-9-]{0,31}; 'auto': this "
                                     "host's name, a container's id): it answers on "
                                     "specrepair/%s/ID/v2/... too and is alive as "
                                     "specrepair/alive/%s/ID" % (self.name, self.name))
        args = parser.parse_args(argv)
        configure_logging(args.log_level)
        if getattr(args, "worker", None):
            try:
                self.instance = check_instance(host_worker_id() if args.worker == "auto"
                                               else args.worker)
            except ValueError as exc:
                parser.exit(2, f"{parser.prog}: --worker: {exc}\n")
        try:
            # The service's own credential (``common.credentials``) when the stack has made one.
            zconfig = bus_config.client_config(args.connect, identity=self.identity)
        except bus_config.BusConfigError as exc:
            parser.exit(2, f"{parser.prog}: {exc}\n")
        for signum in (signal.SIGTERM, signal.SIGINT):
            signal.signal(signum, lambda *_: self.stopping.set())
        # `kill -USR2 PID`: every thread's stack into the service's log, to see where it hangs
        faulthandler.register(signal.SIGUSR2, all_threads=True)
        try:
            self.serve(zconfig)
        except zenoh.ZError as exc:
            log.error("cannot open the bus: %s", exc)
            return 1
        return 0

    def serve(self, zconfig: zenoh.Config) -> None:
        """Declare everything and serve until ``stopping`` is set (callable from tests)."""
        with contextlib.ExitStack() as stack:
            session = stack.enter_context(_open_with_retry(zconfig, self.stopping))
            if session is None:
                return
            self.session = session
            # Exit runs in reverse: the token goes, background loops are joined, entities are
            # undeclared (closing their channels, which ends their workers) and the workers
            # joined, and only then are the publishers, which all of them may use, undeclared.
            for p in self._publishers:
                p._publisher = session if p.route is not None else stack.enter_context(
                    session.declare_publisher(p.key, **publisher_options(p.key)))
            stack.callback(self._forget_publishers)
            workers = stack.enter_context(_Threads(self.stopping))
            for entity in (*self._queryables, *self._subscriptions):
                declared = stack.enter_context(entity.declare(session))
                for k in range(getattr(entity, "workers", 1)):
                    workers.start(lambda e=entity, d=declared: e.serve(d.handler),
                                  f"{self.name}:{entity.key}" + (f"#{k}" if k else ""))
            for entity in self._worker_queryables():
                # the same handler on this worker's own key (the dialog's queries come there);
                # the v1 key stays answered for tools (one worker of all answers it)
                own = worker_key(self.name, self.instance)
                declared = stack.enter_context(entity.declare(session, own))
                for k in range(entity.workers):
                    workers.start(lambda e=entity, d=declared: e.serve(d.handler),
                                  f"{self.name}:{own}" + (f"#{k}" if k else ""))
            for handler in self._presence:
                stack.enter_context(watch_presence(session, _guarded(handler)))
            for handler in self._instances:
                stack.enter_context(watch_instances(session, _guarded(handler)))
            for hook in self._on_start:
                hook(session)
            loops = stack.enter_context(_Threads(self.stopping))
            for loop in self._background:
                loops.start(lambda loop=loop: loop(self.stopping), f"{self.name}:{loop.__name__}")
            stack.enter_context(session.liveliness().declare_token(
                alive_key(self.name, self.instance)))
            log.info("%s is up: %d queryable(s), %d subscription(s), %d publisher(s)", self.name,
                     len(self._queryables), len(self._subscriptions), len(self._publishers))
            self.ready.set()
            self.stopping.wait()
            log.info("%s is stopping", self.name)
        self.session = None

    def stop(self) -> None:
        self.stopping.set()

    def _forget_publishers(self) -> None:
        for p in self._publishers:
            p._publisher, p._closed = None, True


def host_worker_id() -> str:
    """A worker id from this host's name (a container's host name is its short id, so that
    every replica of a scaled service gets one of its own)."""
    import re
    import socket
    name = re.sub(r"[^a-z0-9-]+", "-", socket.gethostname().lower()).strip("-")[:32]
    return name or "w1"


def _guarded(handler: Callable[..., None]) -> Callable[..., None]:
    def call(*args: Any) -> None:
        try:
            handler(*args)
        except Exception:
            log.exception("presence handler %s failed", getattr(handler, "__name__", handler))
    return call


class _Threads:
    """Worker threads, joined when the service shuts down."""

    def __init__(self, stopping: threading.Event):
        self.stopping = stopping
        self._threads: list[threading.Thread] = []

    def start(self, target: Callable[[], None], name: str) -> None:
        thread = threading.Thread(target=target, name=name, daemon=True)
        thread.start()
        self._threads.append(thread)

    def __enter__(self) -> "_Threads":
        return self

    def __exit__(self, *exc: object) -> None:
        self.stopping.set()
        for thread in self._threads:
            thread.join(timeout=5.0)
            if thread.is_alive():
                log.warning("thread %s did not stop within 5 s", thread.name)


@contextlib.contextmanager
def _open_with_retry(zconfig: zenoh.Config, stopping: threading.Event,
                     patience_s: float = 30.0):
    """Open a session, retrying while the router is not up yet (services may start first)."""
    deadline = time.monotonic() + patience_s
    while True:
        try:
            session = zenoh.open(zconfig)
            break
        except zenoh.ZError as exc:
            if stopping.is_set():
                yield None
                return
            if time.monotonic() > deadline:
                raise
            log.info("router not reachable yet (%s); retrying", exc)
            stopping.wait(0.5)
    with session:
        yield session


def service_main(build: Callable[[], Service], *,
                 before: Callable[[], Any] | None = None) -> Callable[[Sequence[str] | None], int]:
    """A service process's ``main(argv)``: ``before()``, then ``build()`` serving until SIGTERM
    or SIGINT (``Service.run``: the settings on the command line, the session, the token)."""
    def main(argv: Sequence[str] | None = None) -> int:
        if before is not None:
            before()
        return build().run(argv)
    main.__doc__ = f"Run the service that ``{build.__module__}.build`` makes."
    return main


def configure_logging(level: str = "INFO") -> None:
    """One line per record on stderr, with time, level and logger."""
    logging.basicConfig(level=getattr(logging, level),
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
