"""The resident solver's own side: it answers ``specrepair synth`` requests with the command line
loaded (``resident.py`` says why, and what the protocol is; that module is the callers' side).

Started in the background by a caller as ``python -m services.cli.resident_server SOCKET``; it
forks a child per connection that reads the request (within ``ANSWER_S`` in all: a caller that
trickles its bytes holds up only its own child) and becomes the caller's command
(``services.cli.main``). A caller whose nice level, CPU affinity or cgroup differ from the
resident's is declined (``DECLINE``: it runs the command itself, as it would), so that a
command answered here runs exactly as it would alone. The child stops, with everything it
started, once its caller goes away (a caller killed midway writes nothing afterwards). SIGTERM
ends the resident and removes its socket.
"""

from __future__ import annotations

import os
import sys

from services.cli.resident import (ANSWER_S, COMMANDS, ENV, GO, HEADER, IDLE_S, LIMITS,
                                   MAX_REQUEST, STALE, STARTED, STATUS, fingerprint)

DECLINE = b"D"   # the caller's context differs: it runs the command itself


def serve(path: str, idle_s: float = IDLE_S) -> int:
    """Answer requests on ``path`` until ``idle_s`` pass without one, or until the code it runs
    has changed; 0 when another resident has it already."""
    import fcntl
    import select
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
    import signal

    children: set[int] = set()
    resident = os.getpid()

    leaving: list[int] = []

    def leave(signum: int, frame: object) -> None:
        # Marked, not raised: a handler may run inside fork's at-fork hooks, whose exceptions
        # Python only prints (a SIGTERM there was lost, and the resident stayed on).
        if os.getpid() == resident:  # (a child that has not set its own handlers yet: not it)
            leaving.append(signum)
    signal.signal(signal.SIGTERM, leave)
    signal.signal(signal.SIGUSR1, leave)   # a child found the code out of date
    # children are reaped as they end, not at the next request (no zombie lingers as one)
    signal.signal(signal.SIGCHLD, lambda signum, frame: _reap(children))
    # A signal that lands after Python last looked for one and before the wait begins would be
    # seen only when the wait ends (900 s later): the wake-up pipe ends the wait at once.
    wake_read, wake_write = os.pipe()
    for end in (wake_read, wake_write):
        os.set_blocking(end, False)
    signal.set_wakeup_fd(wake_write)
    # (the handlers are in place before the socket answers: a SIGTERM at once is not lost)
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(path)
    os.chmod(path, 0o600)
    ours = os.stat(path).st_ino
    listener.listen(32)
    listener.setblocking(False)
    own = _context(os.getpid())
    try:
        while not leaving:
            ready, _, _ = select.select([listener, wake_read], [], [], idle_s)
            if leaving:
                break
            if not ready:
                _reap(children)
                if not children:
                    return 0
                continue
            if wake_read in ready:
                _drain(wake_read)   # a signal came (its handler has run as select returned)
                continue
            try:
                connection, _ = listener.accept()
            except (BlockingIOError, InterruptedError):
                continue
            connection.setblocking(True)
            _reap(children)
            with connection:
                uid, pid = _peer(connection)
                if uid != os.getuid():
                    continue
                if _context(pid) != own:
                    _say(connection, DECLINE)
                    continue
                children.add(_take(connection, loaded, listener, lock, (wake_read, wake_write)))
        return 0
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        signal.set_wakeup_fd(-1)
        os.close(wake_read)
        os.close(wake_write)
        listener.close()
        lock.close()
        try:  # (a new resident's socket, if one has taken the path meanwhile, is not this one's)
            if os.stat(path).st_ino == ours:
                os.unlink(path)
        except OSError:
            pass


def _context(pid: int) -> tuple | None:
    """What a command's run depends on beyond its request: the nice level, the CPUs it may run
    on, its cgroup; None when they cannot be read."""
    try:
        with open(f"/proc/{pid}/cgroup", "rb") as handle:
            cgroup = handle.read()
        return (os.getpriority(os.PRIO_PROCESS, pid), frozenset(os.sched_getaffinity(pid)),
                cgroup)
    except OSError:
        return None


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

    import common.slugs_files  # noqa: F401
    import common.slugs_format  # noqa: F401
    import common.spec  # noqa: F401
    import services.cli  # noqa: F401
    import services.cli.output  # noqa: F401
    import services.cli.synth_cmd  # noqa: F401
    import services.synth.core  # noqa: F401
    import services.synth.deadline  # noqa: F401
    import services.cli.resident  # noqa: F401
    import services.cli.resident_server  # noqa: F401  (this file runs as __main__)
    import services.synth.worker  # noqa: F401
    services.cli.keep_parser("synth")


def _peer(connection) -> tuple[int, int]:
    """The uid and pid of the process at the other end (``SO_PEERCRED``)."""
    import socket
    import struct
    credentials = connection.getsockopt(socket.SOL_SOCKET, socket.SO_PEERCRED,
                                        struct.calcsize("3i"))
    pid, uid, _ = struct.unpack("3i", credentials)
    return uid, pid


def _reap(children: set[int]) -> None:
    for pid in list(children):
        try:
            done, _ = os.waitpid(pid, os.WNOHANG)
        except ChildProcessError:
            done = pid
        if done:
            children.discard(pid)


def _receive(connection, deadline: float) -> Request | None:
    """The request on ``connection``, all of it by ``deadline`` (time.monotonic); None for one
    that is not well formed or not whole by then."""
    import time

    def exactly(count: int) -> bytes:
        parts, got = [], 0
        while got < count:
            left = deadline - time.monotonic()
            if left <= 0:
                raise ValueError("the request did not come in time")
            connection.settimeout(left)
            part = connection.recv(min(count - got, 1 << 20))
            if not part:
                raise ValueError("request cut short")
            parts.append(part)
            got += len(part)
        return b"".join(parts)
    try:
        size = int.from_bytes(exactly(HEADER), "big")
        if not 0 < size <= MAX_REQUEST:
            raise ValueError("no request")
        return Request(exactly(size))
    except (OSError, ValueError, IndexError):
        return None


def _drain(fd: int) -> None:
    try:
        while os.read(fd, 512):
            pass
    except BlockingIOError:
        pass


def _take(connection, loaded: str, listener, lock, wake: tuple[int, int]) -> int:
    """Fork the child that reads the request on ``connection`` and runs it; its pid."""
    import time
    deadline = time.monotonic() + ANSWER_S
    pid = os.fork()
    if pid == 0:
        status = 1
        try:
            import signal
            for signum in (signal.SIGTERM, signal.SIGUSR1, signal.SIGCHLD):
                signal.signal(signum, signal.SIG_DFL)
            signal.set_wakeup_fd(-1)
            for end in wake:
                os.close(end)
            listener.close()
            lock.close()
            request = _receive(connection, deadline)
            if request is not None and fingerprint() != loaded:
                # out of date: the resident is told to leave (giving the path up), then the
                # caller, which starts a new one
                os.kill(os.getppid(), signal.SIGUSR1)
                time.sleep(0.05)
                _say(connection, STALE)
            elif request is not None:
                status = _child(connection, request)
        finally:
            os._exit(status)
    return pid


class Request:
    """What the caller hands over: where and how its command runs."""

    def __init__(self, payload: bytes):
        fields = payload.decode("utf-8", "surrogateescape").split("\0")
        self.cwd, self.umask = fields[0], int(fields[1])
        self.limits = {}
        for item in fields[2].split(","):
            name, soft, hard = item.split(":")
            if name not in LIMITS:
                raise ValueError(f"no resource limit {name}")
            self.limits[name] = (int(soft), int(hard))
        count = int(fields[3])
        self.argv, rest = fields[4:4 + count], fields[4 + count:]
        if len(self.argv) != count or not self.argv or self.argv[0] not in COMMANDS:
            raise ValueError("not a resident command")
        self.environ = dict(item.split("=", 1) for item in rest if "=" in item)


def _child(connection, request: Request) -> int:
    """In the forked child: become the caller's command, run it, send its exit status."""
    import resource
    import signal
    import socket

    connection.settimeout(ANSWER_S)
    connection.sendall(STARTED + os.getpid().to_bytes(8, "big"))
    go, fds, _, _ = socket.recv_fds(connection, 1, 3)
    if go != GO or len(fds) != 3:
        for fd in fds:
            os.close(fd)
        return 1        # the caller gave up waiting: it runs the command itself
    connection.settimeout(None)
    for target, fd in enumerate(fds):
        os.dup2(fd, target)
        os.close(fd)
    _stop_when_the_caller_goes(connection)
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
        connection.sendall(STATUS + int(status).to_bytes(4, "big", signed=True))
    except OSError:
        pass
    return 0


def _stop_when_the_caller_goes(connection) -> None:
    """Kill this command, and all it started, once the caller's end of ``connection`` closes
    (the caller sends nothing after ``GO``: an end of stream means it is gone)."""
    import signal
    import threading

    os.setpgid(0, 0)   # a group of its own, which its workers join

    def watch() -> None:
        try:
            while connection.recv(1):
                pass
        except OSError:
            pass
        os.killpg(0, signal.SIGKILL)
    threading.Thread(target=watch, name="caller-watch", daemon=True).start()


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print("usage: python -m services.cli.resident_server SOCKET", file=sys.stderr)
        sys.exit(2)
    sys.exit(serve(sys.argv[1]))
