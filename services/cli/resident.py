"""The resident solver: ``specrepair synth`` answered by a process that has the solver loaded.

Starting Python and importing the solver (CUDD, msgspec, the spec reader) costs about 0.15 s:
as much as slugs takes for a whole small spec. So the first ``specrepair synth`` starts a
resident process in the background and answers by itself, as it always did; the later ones
hand their command line, working directory, environment, umask, resource limits and standard
streams to the resident over a Unix socket. The resident forks a child that runs the command exactly as the command
would (``services.cli.main``), writing to the caller's own stdout and stderr; the caller waits
for its exit status, and passes Ctrl-C (SIGINT) and SIGTERM on to it.

- One resident per user and per install: the socket is in a directory only its user may enter
  (``$XDG_RUNTIME_DIR/specrepair``, else ``/tmp/specrepair-UID``), named after the interpreter
  and the project's folder (``socket_name``). The resident notes a fingerprint of the sources it
  runs and of the installed packages when it starts and checks it before each request: once
  they have changed it turns the request back (the caller runs the command itself and starts a
  new resident) and leaves.
- The resident answers its own user only (the peer's credentials, ``SO_PEERCRED``), and leaves
  after ``IDLE_S`` seconds without a request.
- ``SPECREPAIR_RESIDENT=0`` (or ``off``) turns it off: every command then runs by itself. A
  resident that does not take a request within ``ANSWER_S`` is passed over the same way, and one
  that is stopped (SIGSTOP) at once, without waiting; either is said in one line on stderr.

This module is the caller's side and the protocol's constants; the resident itself, which runs
the command line, is ``resident_server.py`` (started as ``python -m services.cli.resident_server
SOCKET``), so that the command line imports only this side. The caller's side is what every
``specrepair synth`` runs first, so it imports nearly nothing
(``_socket``, not ``socket``, which alone costs more than the rest of it). The compiled launcher
(``services/cli/launcher.c``) is the same caller without Python's start: the protocol below is
what both speak.

The protocol, on a stream socket: the caller sends its request (8 bytes of length, big-endian,
then NUL-separated fields: working directory, umask, resource limits ``NAME:soft:hard`` joined
by commas, the argument count, the arguments, ``KEY=value`` of each environment variable). The
resident answers ``P`` and the 8-byte pid of the child that runs the command, ``X`` alone
when its code is out of date, or ``D`` alone when the caller's nice level, CPU affinity or
cgroup differ from its own (the caller then runs the command itself). The caller then sends ``G`` with its descriptors 0, 1 and 2
(``SCM_RIGHTS``), passes SIGINT and SIGTERM on to that pid, and reads ``S`` and the command's
4-byte exit status.
"""

from __future__ import annotations

import os
import sys

import _socket

ENV = "SPECREPAIR_RESIDENT"
IDLE_S = 900.0          # the resident leaves after this long without a request
ANSWER_S = 5.0          # a resident that has not taken a request by then is passed over
COMMANDS = ("synth",)   # what the resident runs
# the source files whose change makes a new resident: the command line, the solver, the specs
_SOURCES = ("services/cli", "services/synth", "common")
_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
HEADER = 8             # a request is its length (8 bytes) then NUL-separated fields
MAX_REQUEST = 1 << 22
_MAX_SOCKET_PATH = 107
STARTED, GO, STATUS, STALE = b"P", b"G", b"S", b"X"
# the caller's resource limits, which its command keeps
LIMITS = ("RLIMIT_AS", "RLIMIT_CPU", "RLIMIT_DATA", "RLIMIT_FSIZE")


def enabled(environ=os.environ) -> bool:
    return environ.get(ENV, "1").strip().lower() not in ("0", "off", "no", "false")


def directory() -> str | None:
    """The user's directory for the socket, made if missing; None when it is not safe (not
    the user's own, or others may enter it)."""
    base = os.environ.get("XDG_RUNTIME_DIR")
    path = os.path.join(base, "specrepair") if base else f"/tmp/specrepair-{os.getuid()}"
    try:
        os.mkdir(path, 0o700)
    except FileExistsError:
        pass
    except OSError:
        return None
    try:
        info = os.lstat(path)
    except OSError:
        return None
    import stat
    if not stat.S_ISDIR(info.st_mode) or info.st_uid != os.getuid() or info.st_mode & 0o077:
        return None
    return path


def socket_name() -> str:
    """The socket's name in the user's directory: one per interpreter and project folder."""
    import zlib
    return f"synth-{zlib.crc32(chr(0).join([sys.executable, _ROOT]).encode()):08x}.sock"


def fingerprint(root: str = _ROOT) -> str:
    """Changes whenever the interpreter, a source file the resident runs (under ``root``, the
    project's folder), or the installed packages change (installing, upgrading or removing one changes its folder's entries, and
    so the folder's mtime)."""
    import zlib
    parts = [sys.executable, sys.version, root]
    for folder in sys.path:
        if folder.endswith(("site-packages", "dist-packages")):
            try:
                parts.append(f"{folder}:{os.stat(folder).st_mtime_ns}")
            except OSError:
                continue
    for folder in _SOURCES:
        try:
            entries = sorted(os.scandir(os.path.join(root, folder)), key=lambda e: e.name)
        except OSError:
            continue
        for entry in entries:
            if entry.name.endswith(".py"):
                info = entry.stat()
                parts.append(f"{folder}/{entry.name}:{info.st_mtime_ns}:{info.st_size}")
    return f"{zlib.crc32(chr(0).join(parts).encode()):08x}"


def socket_path() -> str | None:
    """Where this user's resident for this code listens; None when there is no safe place
    (or the path is too long for a Unix socket, 107 bytes)."""
    folder = directory()
    path = os.path.join(folder, socket_name()) if folder else None
    return path if path and len(os.fsencode(path)) <= _MAX_SOCKET_PATH else None


def answers(path: str) -> bool:
    """Whether a resident listens on ``path``."""
    probe = _socket.socket(_socket.AF_UNIX, _socket.SOCK_STREAM)
    try:
        probe.connect(path)
        return True
    except OSError:
        return False
    finally:
        probe.close()


# --- the caller's side -------------------------------------------------------------------------

def run(argv: list[str]) -> int | None:
    """``argv``'s exit status, the command run by the resident; None when there is none to run
    it (then one is started, and the caller runs the command itself)."""
    if not argv or argv[0] not in COMMANDS or not enabled():
        return None
    path = socket_path()
    if path is None:
        return None
    connection = _socket.socket(_socket.AF_UNIX, _socket.SOCK_STREAM)
    try:
        connection.connect(path)
    except OSError:
        connection.close()
        start(path)
        return None
    stopped = stopped_peer(connection)
    if stopped:   # it would take nothing until continued: not worth its answer time
        connection.close()
        print(f"specrepair {argv[0]}: the resident solver (pid {stopped}) is stopped; running"
              " the command without it", file=sys.stderr)
        return None
    try:
        status = _ask(connection, argv)
    except KeyboardInterrupt:   # before the command started: nothing of it runs
        print(f"specrepair {argv[0]}: interrupted", file=sys.stderr)
        return 130
    finally:
        connection.close()
    if status is STALE:    # the resident left: a new one for the next command
        start(path)
        return None
    return status


def _ask(connection, argv: list[str]) -> int | bytes | None:
    """Hand the command over: the request, then, once a child has taken it, the standard
    streams (never before: streams sent to a resident that does not answer would stay open in
    its socket, and a reader of the caller's output would wait for them). The exit status;
    None when no resident took the command, ``STALE`` when the one there was out of date."""
    import resource
    mask = os.umask(0)
    os.umask(mask)
    limits = ",".join(f"{name}:{':'.join(map(str, resource.getrlimit(getattr(resource, name))))}"
                      for name in LIMITS)
    fields = [os.getcwd(), str(mask), limits, str(len(argv)), *argv,
              *(f"{k}={v}" for k, v in os.environ.items())]
    payload = "\0".join(fields).encode("utf-8", "surrogateescape")
    connection.settimeout(ANSWER_S)
    try:
        connection.sendall(len(payload).to_bytes(HEADER, "big") + payload)
        started = read_exactly(connection, 1 + 8)
    except TimeoutError:
        print(f"specrepair {argv[0]}: the resident solver did not answer within {ANSWER_S:g} s;"
              " running the command without it", file=sys.stderr)
        return None
    except OSError:  # it went away: the caller runs the command
        return None
    if started[:1] != STARTED:
        return STALE if started == STALE else None
    child = int.from_bytes(started[1:], "big")
    import _signal as signal   # (``signal`` imports ``enum``: ten times its cost)

    def pass_on(signum, frame):
        try:
            os.kill(child, signum)
        except OSError:
            pass

    previous = {s: signal.signal(s, pass_on) for s in (signal.SIGINT, signal.SIGTERM)}
    fds = b"".join(fd.to_bytes(4, sys.byteorder, signed=True) for fd in (0, 1, 2))
    try:
        connection.sendmsg([GO], [(_socket.SOL_SOCKET, _socket.SCM_RIGHTS, fds)])
        connection.settimeout(None)
        answer = read_exactly(connection, 1 + 4)
    except OSError:
        answer = b""
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    if answer[:1] != STATUS:
        print(f"specrepair {argv[0]}: the resident solver stopped before it answered",
              file=sys.stderr)
        return 1
    return int.from_bytes(answer[1:], "big", signed=True)


def stopped_peer(connection) -> int:
    """The pid of the resident at the other end when it is stopped (SIGSTOP, a debugger), else
    0: a stopped process still has its socket take connections, but answers none of them."""
    try:
        credentials = connection.getsockopt(_socket.SOL_SOCKET, _socket.SO_PEERCRED, 12)
        pid = int.from_bytes(credentials[:4], sys.byteorder)
        with open(f"/proc/{pid}/stat", "rb") as stat:
            state = stat.read().rsplit(b")", 1)[1].split()[0]
    except (OSError, AttributeError, IndexError):
        return 0
    return pid if state in (b"T", b"t") else 0


def read_exactly(connection, size: int) -> bytes:
    data = b""
    while len(data) < size:
        chunk = connection.recv(size - len(data))
        if not chunk:
            break
        data += chunk
    return data


def start(path: str) -> None:
    """Start a resident for ``path`` in the background (it gives way to one already there)."""
    import subprocess
    try:
        subprocess.Popen([sys.executable, "-m", "services.cli.resident_server", path],
                         cwd=_ROOT, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL, start_new_session=True,
                         env={**os.environ, "PYTHONPATH": _ROOT})
    except OSError:
        pass
