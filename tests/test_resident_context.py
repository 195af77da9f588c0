"""The resident behaves as the command would (issue 29, finding 5): a caller whose nice level
differs is declined and runs the command itself; a caller killed midway leaves no solve running
and nothing written afterwards; one connection trickling its request holds up no other caller;
SIGTERM ends the resident and takes its socket away. Real residents, real callers."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.residents import (ASK, SLOW, SPEC, _children_of, ask, environment, residents,
                             synth, verdict_without_time, wait_for_resident)


@pytest.fixture
def env():
    with environment() as environ:
        synth(environ, SPEC)
        wait_for_resident(environ)
        yield environ


def test_a_caller_of_another_nice_level_is_declined_and_runs_it_itself(env):
    served = ask(env, SPEC, "--json")
    assert served.stderr.strip().endswith("SERVED 0"), served.stderr
    niced = subprocess.run(["nice", "-n", "7", sys.executable, "-c", ASK, "5", "synth",
                            str(SPEC), "--json"], env=env, capture_output=True, text=True,
                           timeout=60, stdin=subprocess.DEVNULL)
    assert niced.stderr.strip().endswith("ALONE"), niced.stderr
    assert verdict_without_time(niced.stdout) == verdict_without_time(served.stdout)


def test_a_caller_killed_midway_leaves_no_solve_and_no_output_behind(env, tmp_path):
    [server] = residents(Path(env["XDG_RUNTIME_DIR"]))
    out = tmp_path / "out.txt"
    with open(out, "w") as handle:
        caller = subprocess.Popen([sys.executable, "-m", "services.cli", "synth", str(SLOW),
                                   "--json"], env=env, stdout=handle, stderr=subprocess.DEVNULL,
                                  stdin=subprocess.DEVNULL)
    end = time.monotonic() + 20
    child = None
    while time.monotonic() < end and child is None:
        time.sleep(0.1)
        kids = Path(f"/proc/{server}/task/{server}/children").read_text().split()
        child = int(kids[0]) if kids and _children_of(int(kids[0])) else None
    assert child is not None, "the solve never started in the resident"
    workers = [int(p) for p in _children_of(child)]
    caller.kill()  # (as `timeout -s KILL` does)
    caller.wait(timeout=10)
    end = time.monotonic() + 10
    while time.monotonic() < end and any(_alive(p) for p in [child, *workers]):
        time.sleep(0.1)
    assert not any(_alive(p) for p in [child, *workers]), "the solve went on without its caller"
    time.sleep(1.0)
    assert out.read_text() == ""


def test_a_connection_trickling_its_request_holds_up_no_other_caller(env):
    path = Path(env["XDG_RUNTIME_DIR"]) / "specrepair"
    [sock] = [p for p in path.iterdir() if p.suffix == ".sock"]
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as trickler:
        trickler.connect(str(sock))
        trickler.sendall(b"\0")   # one byte of the length, and then nothing for a while
        other = ask(env, SPEC, answer_s=2.0)
    assert other.stderr.strip().endswith("SERVED 0"), other.stderr


def test_sigterm_ends_the_resident_and_removes_its_socket(env):
    [server] = residents(Path(env["XDG_RUNTIME_DIR"]))
    path = Path(env["XDG_RUNTIME_DIR"]) / "specrepair"
    [sock] = [p for p in path.iterdir() if p.suffix == ".sock"]
    os.kill(server, signal.SIGTERM)
    end = time.monotonic() + 10
    while time.monotonic() < end and (sock.exists() or _alive(server)):
        time.sleep(0.05)
    assert not sock.exists() and not _alive(server)


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(") ")[-1][:1]
    except OSError:
        return False
    return state != "Z"
