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
  resident that does not take a request within ``ANSWER_S`` is passed over the same way.

The caller's side is what every ``specrepair synth`` runs first, so it imports nearly nothing
(``_socket``, not ``socket``, which alone costs more than the rest of it). The compiled launcher
(``services/cli/launcher.c``) is the same caller without Python's start: the protocol below is
what both speak.

The protocol, on a stream socket: the caller sends its request (8 bytes of length, big-endian,
then NUL-separated fields: working directory, umask, resource limits ``NAME:soft:hard`` joined
by commas, the argument count, the arguments, ``KEY=value`` of each environment variable). The
resident answers ``P`` and the 8-byte pid of the child that runs the command, or ``X`` alone
when its code is out of date. The caller then sends ``G`` with its descriptors 0, 1 and 2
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
_HEADER = 8             # a request is its length (8 bytes) then NUL-separated fields
_MAX_REQUEST = 1 << 22
_MAX_SOCKET_PATH = 107
_STARTED, _GO, _STATUS, _STALE = b"P", b"G", b"S", b"X"
# the caller's resource limits, which its command keeps
_LIMITS = ("RLIMIT_AS", "RLIMIT_CPU", "RLIMIT_DATA", "RLIMIT_FSIZE")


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


def fingerprint() -> str:
    """Changes whenever the interpreter, a source file the resident runs, or the installed
    packages change (installing, upgrading or removing one changes its folder's entries, and
    so the folder's mtime)."""
    import zlib
    parts = [sys.executable, sys.version, _ROOT]
    for folder in sys.path:
        if folder.endswith(("site-packages", "dist-packages")):
            try:
                parts.append(f"{folder}:{os.stat(folder).st_mtime_ns}")
            except OSError:
                continue
    for folder in _SOURCES:
        try:
            entries = sorted(os.scandir(os.path.join(_ROOT, folder)), key=lambda e: e.name)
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
    try:
        status = _ask(connection, argv)
    except KeyboardInterrupt:   # before the command started: nothing of it runs
        print(f"specrepair {argv[0]}: interrupted", file=sys.stderr)
        return 130
    finally:
        connection.close()
    if status is _STALE:    # the resident left: a new one for the next command
        start(path)
        return None
    return status


def _ask(connection, argv: list[str]) -> int | bytes | None:
    """Hand the command over: the request, then, once a child has taken it, the standard
    streams (never before: streams sent to a resident that does not answer would stay open in
    its socket, and a reader of the caller's output would wait for them). The exit status;
    None when no resident took the command, ``_STALE`` when the one there was out of date."""
    import resource
    mask = os.umask(0)
    os.umask(mask)
    limits = ",".join(f"{name}:{':'.join(map(str, resource.getrlimit(getattr(resource, name))))}"
                      for name in _LIMITS)
    fields = [os.getcwd(), str(mask), limits, str(len(argv)), *argv,
              *(f"{k}={v}" for k, v in os.environ.items())]
    payload = "\0".join(fields).encode("utf-8", "surrogateescape")
    connection.settimeout(ANSWER_S)
    try:
        connection.sendall(len(payload).to_bytes(_HEADER, "big") + payload)
        started = _read(connection, 1 + 8)
    except OSError:  # no answer in time, or it went away: the caller runs the command
        return None
    if started[:1] != _STARTED:
        return _STALE if started == _STALE else None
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
        connection.sendmsg([_GO], [(_socket.SOL_SOCKET, _socket.SCM_RIGHTS, fds)])
        connection.settimeout(None)
        answer = _read(connection, 1 + 4)
    except OSError:
        answer = b""
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    if answer[:1] != _STATUS:
        print(f"specrepair {argv[0]}: the resident solver stopped before it answered",
              file=sys.stderr)
        return 1
    return int.from_bytes(answer[1:], "big", signed=True)


def _read(connection, size: int) -> bytes:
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
        subprocess.Popen([sys.executable, "-m", "services.synth.resident", path],
                         cwd=_ROOT, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL, start_new_session=True,
                         env={**os.environ, "PYTHONPATH": _ROOT})
    except OSError:
        pass


# --- the resident ------------------------------------------------------------------------------

def serve(path: str, idle_s: float = IDLE_S) -> int:
    """Answer requests on ``path`` until ``idle_s`` pass without one, or until the code it runs
    has changed; 0 when another resident has it already."""
    import fcntl
    import socket

    lock = open(path + ".lock", "w")
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return 0        # another resident has this socket
    loaded = fingerprint()
    _preload()
    try:
        os.unlink(path)  # left by a resident that was killed
    except FileNotFoundError:
        pass
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(path)
    os.chmod(path, 0o600)
    listener.listen(32)
    children: set[int] = set()
    owned = True        # the path is this resident's until it gives it up
    try:
        while True:
            listener.settimeout(idle_s)
            try:
                connection, _ = listener.accept()
            except TimeoutError:
                _reap(children)
                if not children:
                    return 0
                continue
            _reap(children)
            with connection:
                if _peer_uid(connection) != os.getuid():
                    continue
                request = _receive(connection)
                if request is None:
                    continue
                if fingerprint() != loaded:
                    # out of date: the path is given up first, so that the new resident the
                    # caller starts can take it, then the caller is told
                    os.unlink(path)
                    owned = False
                    listener.close()
                    lock.close()
                    _say(connection, _STALE)
                    return 0
                children.add(_take(connection, request, listener, lock))
    finally:
        listener.close()
        if owned:
            try:
                os.unlink(path)
            except OSError:
                pass


def _say(connection, message: bytes) -> None:
    try:
        connection.settimeout(ANSWER_S)
        connection.sendall(message)
    except OSError:
        pass


def _preload() -> None:
    """What every synth command imports, imported once here so that its children start warm."""
    import argparse  # noqa: F401
    import ctypes  # noqa: F401
    import logging  # noqa: F401

    import msgspec  # noqa: F401

    import common.slugs_format  # noqa: F401
    import common.spec  # noqa: F401
    import services.cli  # noqa: F401
    import services.cli.output  # noqa: F401
    import services.cli.synth_cmd  # noqa: F401
    import services.synth.core  # noqa: F401
    import services.synth.deadline  # noqa: F401
    import services.synth.resident  # noqa: F401  (this file runs as __main__: main() imports it)
    import services.synth.worker  # noqa: F401
    services.cli.keep_parser("synth")


def _peer_uid(connection) -> int:
    import socket
    import struct
    credentials = connection.getsockopt(socket.SOL_SOCKET, socket.SO_PEERCRED,
                                        struct.calcsize("3i"))
    return struct.unpack("3i", credentials)[1]


def _reap(children: set[int]) -> None:
    for pid in list(children):
        try:
            done, _ = os.waitpid(pid, os.WNOHANG)
        except ChildProcessError:
            done = pid
        if done:
            children.discard(pid)


def _receive(connection) -> _Request | None:
    """The request on ``connection``; None for one that is not well formed."""
    connection.settimeout(ANSWER_S)
    try:
        size = int.from_bytes(_read(connection, _HEADER), "big")
        if not 0 < size <= _MAX_REQUEST:
            raise ValueError("no request")
        payload = _read(connection, size)
        if len(payload) < size:
            raise ValueError("request cut short")
        return _Request(payload)
    except (OSError, ValueError, IndexError):
        return None


def _take(connection, request: _Request, listener, lock) -> int:
    """Fork the child that runs ``request``; its pid."""
    pid = os.fork()
    if pid == 0:
        status = 1
        try:
            listener.close()
            lock.close()
            status = _child(connection, request)
        finally:
            os._exit(status)
    return pid


class _Request:
    """What the caller hands over: where and how its command runs."""

    def __init__(self, payload: bytes):
        fields = payload.decode("utf-8", "surrogateescape").split("\0")
        self.cwd, self.umask = fields[0], int(fields[1])
        self.limits = {}
        for item in fields[2].split(","):
            name, soft, hard = item.split(":")
            if name not in _LIMITS:
                raise ValueError(f"no resource limit {name}")
            self.limits[name] = (int(soft), int(hard))
        count = int(fields[3])
        self.argv, rest = fields[4:4 + count], fields[4 + count:]
        if len(self.argv) != count or not self.argv or self.argv[0] not in COMMANDS:
            raise ValueError("not a resident command")
        self.environ = dict(item.split("=", 1) for item in rest if "=" in item)


def _child(connection, request: _Request) -> int:
    """In the forked child: become the caller's command, run it, send its exit status."""
    import resource
    import signal
    import socket

    connection.settimeout(ANSWER_S)
    connection.sendall(_STARTED + os.getpid().to_bytes(8, "big"))
    go, fds, _, _ = socket.recv_fds(connection, 1, 3)
    if go != _GO or len(fds) != 3:
        for fd in fds:
            os.close(fd)
        return 1        # the caller gave up waiting: it runs the command itself
    connection.settimeout(None)
    for target, fd in enumerate(fds):
        os.dup2(fd, target)
        os.close(fd)
    os.chdir(request.cwd)
    os.umask(request.umask)
    for name, (soft, hard) in request.limits.items():
        try:
            resource.setrlimit(getattr(resource, name), (soft, hard))
        except (ValueError, OSError):   # above the resident's own: the resident's stays
            pass
    environ, argv = request.environ, request.argv
    os.environ.clear()
    os.environ.update(environ)
    os.environ[ENV] = "0"   # the command runs here: it must not ask a resident again
    signal.signal(signal.SIGINT, signal.default_int_handler)
    sys.stdout = os.fdopen(1, "w", buffering=1 if os.isatty(1) else -1, closefd=False,
                           encoding="utf-8")
    sys.stderr = os.fdopen(2, "w", buffering=1, closefd=False, encoding="utf-8",
                           errors="backslashreplace")
    sys.argv = ["specrepair", *argv]
    from services.cli import main
    try:
        status = main(argv)
    except SystemExit as exit_:
        code = exit_.code
        status = code if isinstance(code, int) else (0 if code is None else 1)
        if not isinstance(code, int) and code is not None:
            print(code, file=sys.stderr)
    except BaseException as error:  # noqa: BLE001 - the caller gets a line, never a hang
        print(f"specrepair {argv[0]}: {type(error).__name__}: {error}", file=sys.stderr)
        status = 1
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except OSError:
            pass
    try:
        connection.sendall(_STATUS + int(status).to_bytes(4, "big", signed=True))
    except OSError:
        pass
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print("usage: python -m services.synth.resident SOCKET", file=sys.stderr)
        sys.exit(2)
    sys.exit(serve(sys.argv[1]))
