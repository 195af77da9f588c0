"""Residents for tests: each test's in a directory of its own, and ways to call them."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

from services.cli import resident

SPECS = Path(__file__).parents[1] / "services" / "synth" / "tests" / "specs"
SPEC = SPECS / "sort_pickup_blue.structuredslugs"
SLOW = SPECS / "slow_counter.structuredslugs"
# a caller that says whether the resident answered it (on stderr: stdout is the command's)
ASK = ("import os, sys\nfrom services.cli import resident\n"
       "resident.ANSWER_S = float(sys.argv[1])\n"
       "status = resident.run(sys.argv[2:])\n"
       "if status is None:\n"
       "    os.environ[resident.ENV] = '0'\n"
       "    from services.cli import main\n"
       "    main(sys.argv[2:])\n"
       "print('ALONE' if status is None else f'SERVED {status}', file=sys.stderr)\n")
ROOT = Path(__file__).resolve().parents[1]


@contextlib.contextmanager
def environment() -> Iterator[dict[str, str]]:
    """An environment whose residents live in a directory of its own; killed at the end."""
    run = Path(tempfile.mkdtemp(prefix="specrepair-resident-test-"))
    environ = {**os.environ, "XDG_RUNTIME_DIR": str(run), resident.ENV: "1",
               "PYTHONPATH": str(ROOT)}
    try:
        yield environ
    finally:
        for pid in residents(run):
            os.kill(pid, signal.SIGKILL)
        shutil.rmtree(run, ignore_errors=True)


def residents(run: Path) -> list[int]:
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                cmdline = (entry / "cmdline").read_bytes()
            except OSError:
                continue
            if b"services.cli.resident_server" in cmdline and str(run).encode() in cmdline:
                found.append(int(entry.name))
    # (a resident's children, one per connection, carry its command line too: not residents;
    # nor is one that has ended meanwhile, its parent no longer readable)
    return [pid for pid in found if _parent(pid) not in (0, *found)]


def stop(pid: int, timeout: float = 30.0) -> None:
    """SIGSTOP ``pid`` and wait until the kernel shows it stopped (delivery is asynchronous: a
    busy machine may not have stopped it yet when kill returns)."""
    os.kill(pid, signal.SIGSTOP)
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        if state in ("T", "t"):
            return
        time.sleep(0.01)
    raise AssertionError(f"process {pid} did not stop")


def _parent(pid: int) -> int:
    try:
        return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
    except (OSError, IndexError, ValueError):
        return 0


def synth(env, *args, cwd=None, timeout=60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "services.cli", "synth", *map(str, args)],
                          env=env, cwd=cwd, capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)


def ask(env, *args, cwd=None, answer_s=5.0, timeout=60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", ASK, str(answer_s), "synth", *map(str, args)],
                          env=env, cwd=cwd, capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)


def socket_of(env) -> Path:
    folder = Path(env["XDG_RUNTIME_DIR"]) / "specrepair"
    return folder / resident.socket_name()


def wait_for_resident(env, timeout=30.0) -> Path:
    path = socket_of(env)
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if resident.answers(str(path)):
            return path
        time.sleep(0.05)
    raise AssertionError(f"no resident answered at {path}")


def serve_with_packages(env, packages: Path) -> subprocess.Popen:
    """A resident of ``env`` that runs ``packages`` too (a folder of installed packages: its
    mtime is part of the fingerprint), once it answers."""
    packages.mkdir(parents=True, exist_ok=True)
    os.utime(packages, ns=(1_000_000_000, 1_000_000_000))
    path = socket_of(env)
    path.parent.mkdir(mode=0o700, exist_ok=True)
    server = subprocess.Popen([sys.executable, "-m", "services.cli.resident_server", str(path)],
                              env={**env, "PYTHONPATH": f"{ROOT}{os.pathsep}{packages}"},
                              stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
    wait_for_resident(env)
    return server


def upgrade(packages: Path) -> None:
    """What pip does to the folder on an upgrade: a new mtime."""
    os.utime(packages, ns=(2_000_000_000, 2_000_000_000))


def kill_the_command_midway(env, caller: list[str]) -> tuple[int, str]:
    """Run ``caller`` (a synth command of a slow spec), SIGKILL the resident's child that runs
    it, and give the caller's exit status and stderr."""
    [server] = residents(Path(env["XDG_RUNTIME_DIR"]))
    running = subprocess.Popen(caller, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, stdin=subprocess.DEVNULL)
    end = time.monotonic() + 20
    children = []
    # midway: the resident's child has taken the request and its solve started (the resident
    # forks a child per connection before the request is read: killed before it took it, the
    # caller would run the command itself)
    while time.monotonic() < end:
        time.sleep(0.1)
        children = [int(p) for p in
                    Path(f"/proc/{server}/task/{server}/children").read_text().split()]
        if children and _children_of(children[0]):
            break
    os.kill(children[0], signal.SIGKILL)
    _, stderr = running.communicate(timeout=30)
    return running.returncode, stderr


def _children_of(pid: int) -> list[str]:
    try:
        return Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    except OSError:
        return []


def verdict_without_time(text: str) -> dict:
    """``synth --json``'s document without its ``seconds``, which differ from run to run."""
    document = json.loads(text)
    document.pop("seconds")
    return document
