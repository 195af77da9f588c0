"""The stack as a user starts it, for the tests that need real processes: ``specrepair up
--detach`` on a free loopback port, in a home of its own, ``down`` on leaving. (A stack inside
the test process is ``common.stack.local_stack``.)"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import msgspec

from common.config import CONNECT_ENV
from common.stack import ProcessRecord, StackRecord, free_endpoint, stop_processes


def specrepair(*args: str, env: dict, timeout: float = 300) -> subprocess.CompletedProcess:
    """``specrepair ARGS`` as a process, its output captured."""
    return subprocess.run([sys.executable, "-m", "services.cli", *args], env=env, text=True,
                          capture_output=True, timeout=timeout)


@dataclass(frozen=True)
class DetachedStack:
    endpoint: str
    env: dict
    home: Path
    up: subprocess.CompletedProcess  # what ``up --detach`` printed


@contextmanager
def detached_stack(home: str | Path, *, services: Sequence[str] | None = None,
                   timeout_s: float = 120, speech: bool = False,
                   web: str | None = None,
                   extra: Sequence[str] = ()) -> Iterator[DetachedStack]:
    """``up --detach`` of ``services`` (default all) under ``SPECREPAIR_HOME=home``, the dialog
    silent unless ``speech``, the web page at ``web`` only (HOST:PORT); ``down`` on leaving."""
    endpoint = free_endpoint()
    env = dict(os.environ, SPECREPAIR_HOME=str(home))
    if not speech:
        env["SPECREPAIR_DIALOG_SPEECH"] = "0"
    env.pop(CONNECT_ENV, None)
    argv = ["up", "--detach", "--listen", endpoint, "--timeout", f"{timeout_s:g}"]
    argv += ["--web", web] if web else ["--no-web"]
    if services is not None:
        argv += ["--services", ",".join(services)]
    argv += list(extra)  # more of up's options (--workers ...)
    # should this process be killed (the test run stopped from outside), the watcher stops
    # the stack
    watcher = subprocess.Popen([sys.executable, "-m", "tests.stack_watch", str(os.getpid())],
                               env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL, start_new_session=True,
                               cwd=Path(__file__).resolve().parents[1])
    try:
        up = specrepair(*argv, env=env, timeout=timeout_s + 80)
        assert up.returncode == 0, up.stderr
        yield DetachedStack(endpoint, env, Path(home), up)
    finally:
        # ``down``, and then whatever of the stack still runs by the pids it recorded: a test
        # stopped midway (a timeout, an interrupt, ``down`` failing) leaves nothing running
        started = _recorded(Path(home))
        try:
            specrepair("down", env=env, timeout=120)
        finally:
            stop_processes([*started, *_recorded(Path(home))], grace_s=5.0)
            watcher.kill()
            watcher.wait()


def _recorded(home: Path) -> list[ProcessRecord]:
    """The processes (and the supervisor) of the stack recorded under ``home``, if any."""
    path = home / "run" / "stack.json"
    try:
        record = msgspec.json.decode(path.read_bytes(), type=StackRecord)
    except (OSError, msgspec.DecodeError, msgspec.ValidationError):
        return []
    return [*record.processes, *([record.supervisor] if record.supervisor else [])]
