"""The local stack: a Zenoh router and one process per service, started, watched and stopped.

``specrepair up`` records what it started in ``<state>/run/stack.json`` — each process's pid, its
command line and its start time as the kernel reports it — so that ``specrepair down`` stops
exactly those processes and nothing that happens to reuse a pid later.

``up`` stays as the stack's supervisor (in the foreground, or in the background with
``--detach``): a process that exits is started again at once, then after 1, 2, 4 ... up to 30 s
while it keeps exiting within a minute of its start. The services find a restarted router by
themselves (Zenoh clients reconnect), and the dialog and the command line learn of any lost
service from its liveliness token. ``down`` stops the supervisor, which stops the rest.

A stack started for one command or one program (``local_stack``: ``session --local``, the
conversation API's ``Conversation.local``, the benches, the tests) is not recorded: it runs beside
a detached stack on a free port of its own, and ``down`` does not touch it. ``free_port`` is the
one way the project picks a free loopback port.

This module imports only ``common``: the front ends (``services.cli``, the web page) and the
benches start stacks through it; the services are started as processes, never imported.

Before anything starts, the stack's credentials are made if they are missing
(``prepare_credentials``): every service and the command line then authenticate with their own,
and the router enforces the access-control rules of ``common.access``.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path

import msgspec

from common import access, credentials
from common.client import BusClient
from common.config import (CONNECT_ENV, DEFAULT_ENDPOINT, TLS_CA_ENV, TLS_PROTOCOLS,
                           BusConfigError, Join, Tls, check_join, check_listen, client_config,
                           is_loopback, protocol, router_document)
from common.credentials import CredentialError
from common.keys import CELL_ENV, CELL_SERVICES, SERVICES, WORKERS, check_instance
from common.paths import state_dir

log = logging.getLogger(__name__)

class StackError(RuntimeError):
    """The stack cannot be started or stopped; the message says why."""


class ProcessRecord(msgspec.Struct, frozen=True, kw_only=True):
    name: str
    pid: int
    argv: list[str]
    start_ticks: int
    log: str
    cell: str | None = None  # a cell's robot or perception: its cell


class StackRecord(msgspec.Struct, frozen=True, kw_only=True):
    endpoint: str  # where the stack's own processes connect
    started_at: float
    processes: list[ProcessRecord]
    listen: list[str] = []  # every endpoint the router listens on
    # The ``up`` process that restarts what exits; ``ready`` once everything was alive.
    supervisor: ProcessRecord | None = None
    ready: bool = False


RESTART_FIRST_S = 1.0
RESTART_MAX_S = 30.0
STEADY_S = 60.0  # a process that ran this long is restarted at once again


def record_path() -> Path:
    return state_dir() / "run" / "stack.json"


def log_dir(environ: Mapping[str, str] | None = None) -> Path:
    return state_dir(environ) / "logs"


def _start_ticks(pid: int) -> int | None:
    """The process's start time in clock ticks since boot (field 22 of /proc/<pid>/stat)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    # The command name may contain spaces and parentheses: split after the last ')'.
    fields = stat[stat.rindex(")") + 2:].split()
    return int(fields[19])


def is_running(record: ProcessRecord) -> bool:
    """True if the recorded process still runs (same pid and same start time)."""
    ticks = _start_ticks(record.pid)
    if ticks is None or ticks != record.start_ticks:
        return False
    with contextlib.suppress(OSError):
        state = Path(f"/proc/{record.pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        if state == "Z":
            return False
    return True


def read_record() -> StackRecord | None:
    path = record_path()
    if not path.is_file():
        return None
    try:
        return msgspec.json.decode(path.read_bytes(), type=StackRecord)
    except (msgspec.DecodeError, msgspec.ValidationError) as exc:
        raise StackError(f"{path} is not a stack record ({exc}); remove it by hand") from None


def _write_record(record: StackRecord) -> None:
    path = record_path()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_bytes(msgspec.json.encode(record))
    tmp.replace(path)


COMPOSE_USERS_FILE = "/run/secrets/specrepair-users"
COMPOSE_LISTEN = "tcp/0.0.0.0:7447"


def prepare_credentials(environ: Mapping[str, str] | None = None,
                        machine: str | None = None) -> Path:
    """Make the stack's credentials where they are missing (on a machine that joined another
    stack as ``machine``, its cells' too), and the compose router's config to match; the
    router's users file. StackError if they cannot be made or read."""
    directory = credentials.auth_dir(environ)
    try:
        # The state directory holds the sessions and recordings too: only its owner reads it.
        credentials.private_dir(state_dir(environ))
        credentials.ensure(directory, machine)
        # compose.yaml mounts this as the official router's config, the users file as a secret.
        document = router_document([COMPOSE_LISTEN], users_file=COMPOSE_USERS_FILE,
                                   machines=list(credentials.machines(directory)),
                                   zid=credentials.router_id(directory))
        path = directory / credentials.COMPOSE_ROUTER_FILE
        data = (json.dumps(document, indent=1) + "\n").encode()
        if not path.exists() or path.read_bytes() != data:
            credentials.write_private(path, data)
    except (CredentialError, OSError) as exc:
        raise StackError(f"cannot prepare the stack's credentials in {directory}: {exc}") from None
    return credentials.users_path(directory)


JOIN_CA_FILE = "join-ca.pem"  # the certificate a join file brought, beside the credentials
# what a joined machine may run: workers, and cells named by its credential (``b-c1``, ...)
JOINABLE = (*access.MACHINE_SERVICES, *CELL_SERVICES)


def join_settings(endpoint: str, join_file: str | Path,
                  environ: Mapping[str, str] | None = None) -> tuple[Join, str]:
    """How this machine's router joins the stack at ``endpoint`` with the file ``credentials
    --issue NAME`` wrote there, and NAME; StackError in one line for a bad endpoint or file."""
    environ = os.environ if environ is None else environ
    try:
        endpoint = check_join(endpoint)
        join = credentials.read_join(Path(join_file))
    except (BusConfigError, CredentialError) as exc:
        raise StackError(str(exc)) from None
    ca = None
    if protocol(endpoint) in TLS_PROTOCOLS:
        if join.ca is not None:
            directory = credentials.auth_dir(environ)
            try:
                credentials.private_dir(directory)
                path = directory / JOIN_CA_FILE
                if not path.exists() or path.read_text() != join.ca:
                    credentials.write_private(path, join.ca.encode())
            except (CredentialError, OSError) as exc:
                raise StackError(f"cannot keep the join file's certificate in {directory}: "
                                 f"{exc}") from None
            ca = str(path)
        else:
            ca = environ.get(TLS_CA_ENV, "").strip() or None
            if ca is None:
                raise StackError(f"{join_file} brings no certificate to trust {endpoint} by: "
                                 f"issue it with --tls-ca PEM, or set ${TLS_CA_ENV}")
    return Join(endpoint=endpoint, credential=join.credential, upstream=join.router_id,
                ca=ca), join.name


def router_settings(environ: Mapping[str, str] | None = None,
                    machine: str | None = None) -> dict:
    """What the stack's router is started with besides its endpoints: its users file, the
    machines issued credentials, and its Zenoh id (``machine``: this one joined a stack as
    that machine). StackError if they cannot be made or read."""
    users = prepare_credentials(environ, machine)
    try:
        return {"users_file": users, "machines": list(credentials.machines(users.parent)),
                "zid": credentials.router_id(users.parent)}
    except CredentialError as exc:
        raise StackError(str(exc)) from None


def endpoint_port(endpoint: str) -> tuple[str, int]:
    """Host and port of a ``tcp/HOST:PORT`` (or ``tls/HOST:PORT``) endpoint."""
    proto, _, address = endpoint.partition("/")
    host, _, port = address.rpartition(":")
    if proto not in ("tcp", "tls") or not host or not port.isdigit():
        raise StackError(f"the local stack needs a tcp/HOST:PORT or tls/HOST:PORT endpoint, "
                         f"not {endpoint!r}")
    return host.strip("[]"), int(port)


def local_endpoint(listen: Sequence[str]) -> str:
    """Where the stack's own processes connect: the first loopback endpoint, else the first
    one with an unspecified host (0.0.0.0, ::) made loopback."""
    for endpoint in listen:
        if is_loopback(endpoint):
            return endpoint
    proto, _, address = listen[0].partition("/")
    host, _, port = address.rpartition(":")
    host = {"0.0.0.0": "127.0.0.1", "[::]": "[::1]"}.get(host, host)
    return f"{proto}/{host}:{port}"


def port_open(endpoint: str) -> bool:
    host, port = endpoint_port(endpoint)
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as sock:
        sock.settimeout(0.2)
        return sock.connect_ex((host, port)) == 0


def wait_until(condition: Callable[[], bool], deadline_s: float, what: str,
               check_failed: Callable[[], None] = lambda: None) -> None:
    """Poll ``condition`` until it holds; StackError naming ``what`` past the deadline."""
    deadline = time.monotonic() + deadline_s
    delay = 0.02
    while not condition():
        check_failed()
        if time.monotonic() > deadline:
            raise StackError(f"timed out after {deadline_s:g} s waiting for {what}")
        time.sleep(delay)
        delay = min(delay * 1.5, 0.25)


def _tail(path: str, lines: int = 8) -> str:
    with contextlib.suppress(OSError):
        return "\n".join(Path(path).read_text(errors="replace").splitlines()[-lines:])
    return ""


def parse_workers(text: str) -> dict[str, int]:
    """``synth=2,grounder=2`` as {service: count}; StackError naming what is wrong."""
    counts: dict[str, int] = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        name, _, count = item.partition("=")
        name = name.strip()
        if name not in WORKERS:
            raise StackError(f"--workers: {name!r} does not run as workers (only "
                             f"{' and '.join(WORKERS)} do)")
        if not count.strip().isdigit() or not 1 <= int(count) <= 16:
            raise StackError(f"--workers: {item!r}: give SERVICE=N with N from 1 to 16")
        counts[name] = int(count)
    return counts


def worker_ids(count: int, prefix: str = "w") -> list[str]:
    """The ids of ``count`` workers: ``w1``, ``w2``, ... (a joined machine's: ``b-w1``, ...)."""
    ids = [f"{prefix}{n}" if prefix == "w" else f"{prefix}-w{n}" for n in range(1, count + 1)]
    for worker in ids:
        try:
            check_instance(worker)
        except ValueError as exc:
            raise StackError(f"worker id: {exc}") from None
    return ids


class Stack:
    """Starts the router and the services as processes and stops them again."""

    def __init__(self, listen: str | Sequence[str] = DEFAULT_ENDPOINT,
                 services: Sequence[str] = SERVICES, *, tls: Tls | None = None,
                 recorded: bool = True, environ: Mapping[str, str] | None = None,
                 web: tuple[str, int] | None = None,
                 workers: Mapping[str, int] | None = None, worker_prefix: str = "w",
                 join: tuple[str, str] | None = None, cells: int = 1):
        unknown = sorted(set(services) - set(SERVICES))
        if unknown:
            raise StackError(f"unknown service(s) {', '.join(unknown)}; known: {', '.join(SERVICES)}")
        # ``join``: (endpoint, join file): this machine's router joins another stack's, whose
        # dialog then uses these workers (ids prefixed with the machine's name) and cells.
        self.join = None if join is None else (join[0], str(Path(join[1]).resolve()))
        self.machine: str | None = None  # the name this machine joined another stack as
        if join is not None:
            _, self.machine = join_settings(*join, environ)
            worker_prefix = self.machine
            others = sorted(set(services) - set(JOINABLE))
            if others:
                raise StackError(f"a machine that joins runs only {', '.join(JOINABLE)}, not "
                                 f"{', '.join(others)}")
        # The grounder and synth run as workers with ids of their own (1 each unless told).
        workers = dict(workers or {})
        idle = sorted(set(workers) - set(services))
        if idle:
            raise StackError(f"--workers names {', '.join(idle)}, which this stack does not "
                             f"start (--services)")
        self.workers = {name: worker_ids(workers.get(name, 1), worker_prefix)
                        for name in services if name in WORKERS}
        # cells c1 ... cN (a joined machine's b-c1 ... b-cN): a robot and a perception process
        # each (c1's named plainly)
        try:
            self.cells = credentials.cell_ids(cells, self.machine)
        except ValueError as exc:
            raise StackError(str(exc)) from None
        self.listen = [listen] if isinstance(listen, str) else list(listen)
        if not self.listen:
            raise StackError("the router needs an endpoint to listen on")
        for endpoint in self.listen:
            endpoint_port(endpoint)
        try:
            check_listen(self.listen, tls)
        except BusConfigError as exc:
            raise StackError(str(exc)) from None
        self.endpoint, self.services, self.tls = local_endpoint(self.listen), list(services), tls
        # Where ``specrepair web`` serves the page once the services are alive (None: not at
        # all); a process of the stack's like the services.
        self.web = web
        # ``recorded``: the stack of ``up`` (one per state directory, in the record that
        # ``down`` reads); otherwise one command's own, with logs of its own.
        self.recorded = recorded
        # The environment the stack's processes start from (``SPECREPAIR_HOME`` and the
        # services' settings); by default this process's own.
        self.environ = dict(os.environ if environ is None else environ)
        logs = log_dir(self.environ)
        self.logs = logs if recorded else logs / f"local-{endpoint_port(self.endpoint)[1]}"
        self.processes: list[tuple[ProcessRecord, subprocess.Popen]] = []
        self.ready = False
        self._restarts: dict[str, tuple[int, float]] = {}  # name -> (quick exits, when due)
        self.started_at = time.time()
        me = os.getpid()  # the supervisor: this process
        self._supervisor = ProcessRecord(name="up", pid=me, argv=sys.argv,
                                         start_ticks=_start_ticks(me) or 0, log="")

    def _environ(self) -> dict[str, str]:
        """The environment of the stack's processes (and of its own client)."""
        env = dict(self.environ, **{CONNECT_ENV: self.endpoint})
        if self.tls is not None and protocol(self.endpoint) in TLS_PROTOCOLS:
            env.setdefault(TLS_CA_ENV, self.tls.certificate)
        return env

    def start(self, *, timeout_s: float = 60.0, progress: Callable[[str], None] = print) -> None:
        """Start everything and wait until every service's liveliness token is up."""
        if self.recorded:
            existing = running_elsewhere()
            if existing:
                raise StackError(existing)
        for endpoint in self.listen:
            if port_open(endpoint):
                raise StackError(f"{endpoint} is already in use by another program")
        prepare_credentials(self.environ, self.machine)
        self.logs.mkdir(parents=True, exist_ok=True)
        router = [sys.executable, "-m", "services.cli", "router"]
        for endpoint in self.listen:
            router += ["--listen", endpoint]
        if self.tls is not None:
            router += ["--tls-cert", self.tls.certificate, "--tls-key", self.tls.private_key]
        if self.join is not None:
            router += ["--join", self.join[0], "--credential", str(self.join[1])]
        try:
            self._spawn("router", router)
            wait_until(lambda: port_open(self.endpoint), timeout_s,
                       f"the router on {self.endpoint}", self._check_children)
            progress(f"router listening on {', '.join(self.listen)}")
            for name, argv, cell in self.commands():
                self._spawn(name, argv, cell)
            self._save()
            self._wait_alive(timeout_s, progress)
            if self.web is not None:
                self._start_web(timeout_s, progress)
            self.ready = True
            self._save()
        except BaseException:
            self.stop()
            raise

    def _start_web(self, timeout_s: float, progress: Callable[[str], None]) -> None:
        """The web page, when its address is free (another program or stack may have it:
        then the stack goes on without it, saying so)."""
        host, port = self.web
        shown = f"[{host}]:{port}" if ":" in host else f"{host}:{port}"
        if port_open(f"tcp/{shown}"):
            progress(f"the web page is not started: {shown} is in use (up --web HOST:PORT)")
            return
        self._spawn("web", [sys.executable, "-m", "services.cli", "web", "--listen", shown])
        wait_until(lambda: port_open(f"tcp/{shown}"), timeout_s, f"the web page on {shown}",
                   self._check_children)
        progress(f"the web page is at http://{shown}")

    def commands(self) -> list[tuple[str, list[str], str | None]]:
        """Each service process's name, command line and cell: one per service, one per worker
        (``synth-w2``: ``python -m services.synth --worker w2``), one robot and one perception
        per cell (``robot``, ``perception`` for c1; ``robot-c2``, ... with SPECREPAIR_CELL)."""
        commands = []
        for name in self.services:
            argv = [sys.executable, "-m", f"services.{name}"]
            if name in CELL_SERVICES:
                commands += [(credentials.cell_identity(name, cell), argv, cell)
                             for cell in self.cells]
            elif name not in self.workers:
                commands.append((name, argv, None))
            for worker in self.workers.get(name, []):
                commands.append((f"{name}-{worker}", [*argv, "--worker", worker], None))
        return commands

    def _spawn(self, name: str, argv: list[str], cell: str | None = None) -> None:
        log_path = self.logs / f"{name}.log"
        env = self._environ()
        if cell is not None:
            env[CELL_ENV] = cell
        with open(log_path, "ab") as log_file:
            # A session of its own, so that Ctrl-C at the terminal reaches only `up`, which then
            # stops the services before the router.
            proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=log_file,
                                    stderr=subprocess.STDOUT, env=env, start_new_session=True)
        ticks = _start_ticks(proc.pid) or 0
        record = ProcessRecord(name=name, pid=proc.pid, argv=argv, start_ticks=ticks,
                               log=str(log_path), cell=cell)
        self.processes = [(r, p) for r, p in self.processes if r.name != name]
        self.processes.append((record, proc))
        self._save()

    def _save(self) -> None:
        if not self.recorded:
            return
        _write_record(StackRecord(
            endpoint=self.endpoint, started_at=self.started_at,
            processes=[r for r, _ in self.processes], listen=self.listen, ready=self.ready,
            supervisor=self._supervisor))

    def _check_children(self) -> None:
        for record, proc in self.processes:
            if proc.poll() is not None:
                raise StackError(f"{record.name} exited with status {proc.returncode}; "
                                 f"last lines of {record.log}:\n{_tail(record.log)}")

    def _wait_alive(self, timeout_s: float, progress: Callable[[str], None]) -> None:
        with BusClient(client_config([self.endpoint], self._environ(),
                                     identity=credentials.CLI)) as client:
            missing = {name for name, _, _ in self.commands()}

            def all_alive() -> bool:
                names = client.alive_names(timeout=0.5)
                alive = {n for n in names if "/" not in n} - set(self.workers)
                alive |= {f"{service}-{worker}" for service, ids in
                          client.workers(timeout=0.5).items() if service in self.workers
                          for worker in ids}
                alive |= {credentials.cell_identity(*n.split("/")) for n in names
                          if n.partition("/")[0] in CELL_SERVICES}
                for name in sorted(missing & alive):
                    progress(f"{name} is alive")
                missing.difference_update(alive)
                return not missing
            wait_until(all_alive, timeout_s, f"services {', '.join(sorted(missing))} to come alive",
                       self._check_children)

    def client(self, identity: str = credentials.CLI) -> BusClient:
        """A client of this stack (not yet open: use it in a ``with``), authenticated as
        ``identity`` with the stack's credentials."""
        return BusClient(client_config([self.endpoint], self._environ(), identity=identity))

    def supervise(self, stop_requested: Callable[[], bool],
                  progress: Callable[[str], None] = print, poll_s: float = 0.2) -> None:
        """Until ``stop_requested()``: start again every process that exits, saying so; one
        that keeps exiting soon after its start waits longer each time (up to 30 s)."""
        while not stop_requested():
            now = time.monotonic()
            for record, proc in list(self.processes):
                if proc.poll() is None:
                    continue
                quick, due = self._restarts.get(record.name, (0, 0.0))
                if due == 0.0:  # just noticed
                    ran = time.time() - self._started_at(record)
                    quick = 0 if ran >= STEADY_S else quick + 1
                    delay = 0.0 if quick <= 1 else min(RESTART_FIRST_S * 2 ** (quick - 2),
                                                       RESTART_MAX_S)
                    due = now + delay
                    self._restarts[record.name] = (quick, due)
                    progress(f"{record.name} exited with status {proc.returncode} (see "
                             f"{record.log}); restarting it"
                             + (f" in {delay:g} s" if delay else ""))
                if now >= due and not stop_requested():
                    self._restarts[record.name] = (quick, 0.0)
                    self._spawn(record.name, record.argv, record.cell)
            time.sleep(poll_s)

    def _started_at(self, record: ProcessRecord) -> float:
        """The wall time the process started (from its start ticks)."""
        try:
            uptime = float(Path("/proc/uptime").read_text().split()[0])
        except OSError:
            return time.time()
        return time.time() - uptime + record.start_ticks / os.sysconf("SC_CLK_TCK")

    def stop(self) -> list[str]:
        """Stop what this object started, services first and the router last."""
        stopped = stop_processes([r for r, _ in self.processes])
        for _, proc in self.processes:
            with contextlib.suppress(Exception):
                proc.wait(timeout=0.1)
        if self.recorded:
            with contextlib.suppress(FileNotFoundError):
                record_path().unlink()
        return stopped


def stop_processes(records: Sequence[ProcessRecord], grace_s: float = 8.0) -> list[str]:
    """SIGTERM the recorded processes that still run (router last), SIGKILL what outlives
    ``grace_s``; the names of those that were running."""
    ordered = sorted(records, key=lambda r: r.name == "router")
    services = [r for r in ordered if r.name != "router" and is_running(r)]
    routers = [r for r in ordered if r.name == "router" and is_running(r)]
    for group in (services, routers):
        for record in group:
            with contextlib.suppress(ProcessLookupError):
                os.kill(record.pid, signal.SIGTERM)
        deadline = time.monotonic() + grace_s
        while any(is_running(r) for r in group) and time.monotonic() < deadline:
            _reap()
            time.sleep(0.05)
        for record in group:
            if is_running(record):
                log.warning("%s (pid %d) ignored SIGTERM; killing it", record.name, record.pid)
                with contextlib.suppress(ProcessLookupError):
                    os.kill(record.pid, signal.SIGKILL)
    _reap()
    return [r.name for r in (*services, *routers)]


def _reap() -> None:
    """Collect exited children of this process, so they do not linger as zombies."""
    with contextlib.suppress(ChildProcessError):
        while os.waitpid(-1, os.WNOHANG)[0]:
            pass


def running_elsewhere() -> str:
    """Why ``up`` cannot start a stack in this state directory (one is running), or ''."""
    record = read_record()
    if record is not None and (any(is_running(p) for p in record.processes) or (
            record.supervisor is not None and is_running(record.supervisor))):
        return (f"a stack is already running on {record.endpoint} (record {record_path()}); "
                f"run 'specrepair down' first")
    return ""


def down(grace_s: float = 20.0) -> list[str]:
    """Stop the stack recorded by ``up``: its supervisor first (which stops the rest), then
    whatever still runs; the names of the processes that were running."""
    record = read_record()
    if record is None:
        return []
    running = [r.name for r in record.processes if is_running(r)]
    supervisor = record.supervisor
    if supervisor is not None and is_running(supervisor):
        with contextlib.suppress(ProcessLookupError):
            os.kill(supervisor.pid, signal.SIGTERM)
        deadline = time.monotonic() + grace_s
        while is_running(supervisor) and time.monotonic() < deadline:
            _reap()
            time.sleep(0.05)
        if is_running(supervisor):
            log.warning("the supervisor (pid %d) ignored SIGTERM; killing it", supervisor.pid)
            with contextlib.suppress(ProcessLookupError):
                os.kill(supervisor.pid, signal.SIGKILL)
    # Read again: a restart just before the supervisor stopped changes the pids.
    latest = read_record() or record
    stop_processes([*latest.processes, *record.processes])
    record_path().unlink(missing_ok=True)
    return sorted(set(running), key=running.index)


def record_summary(record: StackRecord) -> str:
    return json.dumps({p.name: p.pid for p in record.processes})


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port nobody listens on at ``host`` now (the kernel's pick)."""
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as sock:
        sock.bind((host, 0))
        return sock.getsockname()[1]


def free_endpoint() -> str:
    """A loopback Zenoh endpoint on a free port: ``tcp/127.0.0.1:PORT``."""
    return f"tcp/127.0.0.1:{free_port()}"


@contextlib.contextmanager
def local_stack(services: Sequence[str] = SERVICES, *,
                environ: Mapping[str, str] | None = None,
                progress: Callable[[str], None] = lambda line: None,
                timeout_s: float = 60.0,
                workers: Mapping[str, int] | None = None, cells: int = 1) -> Iterator[Stack]:
    """A stack of its own for the duration: the router on a free loopback port and
    ``services`` as processes, every one alive before this yields, all stopped on leaving.
    Not recorded, so ``down`` leaves it alone. ``environ`` (default this process's) is what its
    processes start from: ``SPECREPAIR_HOME`` says where its credentials, logs and sessions
    go. StackError if it cannot start."""
    stack = Stack(free_endpoint(), services, recorded=False, environ=environ, workers=workers,
                  cells=cells)
    stack.start(progress=progress, timeout_s=timeout_s)  # stops what it started if it fails
    try:
        yield stack
    finally:
        stack.stop()
