"""Each row of docs/cli.md's exit-status table, through the real command.

0 and 2 for sessions on a running stack are in tests/test_session_command.py and
tests/test_end_to_end.py (task done 0, not understood 2, called off 2, unrealizable 2; chat
input ended mid-session 2), a lost service 1 in tests/test_lost_services.py, `status` 0/1 with
the stack up or down in tests/test_stack.py. Here: the rows no other test took, and the cases the
issue found wrong (an internal grounder error, a synth out of time, Ctrl-C on `router`, `listen`
rejecting the audio, the `specrepair COMMAND:` prefix of `status`). A synth out of time (1) is
in services/synth/tests/test_limits.py and tests/test_resident.py.
"""

from __future__ import annotations

import io
import os
import re
import signal
import subprocess
import sys
import wave
from pathlib import Path

import numpy as np
import pytest

from common.stack import free_endpoint
from services.cli import main

ROOT = Path(__file__).resolve().parent.parent


def specrepair(*args: str, env: dict | None = None, timeout: float = 120
               ) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "services.cli", *args], text=True,
                          capture_output=True, timeout=timeout, env=env, cwd=ROOT)


def one_line(stderr: str, command: str) -> str:
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert lines and lines[-1].startswith(f"specrepair {command}: "), stderr[-2000:]
    assert "Traceback" not in stderr, stderr[-2000:]
    return lines[-1]


def test_the_table_has_the_three_statuses_and_ctrl_c():
    text = (ROOT / "docs" / "cli.md").read_text()
    table = re.search(r"### Exit statuses\n\n(.*?)\n\n", text, re.S).group(1)
    assert [row.split("|")[1].strip() for row in table.splitlines()[2:]] == ["0", "2", "1"]
    assert "Ctrl-C ends a command with 130" in text


def test_0_steps_and_2_not_understood_and_2_a_bad_file():
    done = specrepair("ground", "--scene", "sorting-01", "pick up the blue cube")
    assert done.returncode == 0, done.stderr
    assert "pickup" in done.stdout
    nonsense = specrepair("ground", "--scene", "sorting-01", "xyzzy plugh")
    assert nonsense.returncode == 2
    one_line(nonsense.stderr, "ground")
    bad = specrepair("ground", "--scene", "no-such-scene", "pick up the blue cube")
    assert bad.returncode == 2 and bad.stdout == ""
    one_line(bad.stderr, "ground")


def test_1_an_internal_grounder_error_is_the_systems_failure(monkeypatch, capsys):
    """A bug in the grounder is not the instruction's fault: status 1, one line."""
    import services.grounder.core as core

    def broken(*_args, **_kwargs):
        raise KeyError("a bug")
    monkeypatch.setattr(core, "analyze", broken)
    status = main(["ground", "--scene", "sorting-01", "pick up the blue cube"])
    err = capsys.readouterr().err
    assert status == 1
    assert one_line(err, "ground").startswith("specrepair ground: internal error while grounding")


def test_1_status_without_a_router_says_so_with_its_prefix(tmp_path):
    env = dict(os.environ, SPECREPAIR_HOME=str(tmp_path))
    run = specrepair("status", "--connect", free_endpoint(), env=env, timeout=60)
    assert run.returncode == 1
    assert one_line(run.stderr, "status").startswith("specrepair status: the router is not "
                                                      "reachable")


def test_1_session_without_a_stack(tmp_path):
    env = dict(os.environ, SPECREPAIR_HOME=str(tmp_path))
    run = specrepair("session", "--scene", "sorting-01", "--instruction", "pick up the blue cube",
                     "--answer", "yes", "--connect", free_endpoint(), env=env, timeout=90)
    assert run.returncode == 1, run.stderr
    one_line(run.stderr, "session")


def test_130_ctrl_c_on_the_router(tmp_path):
    env = dict(os.environ, SPECREPAIR_HOME=str(tmp_path))
    router = subprocess.Popen([sys.executable, "-m", "services.cli", "router", "--listen",
                               free_endpoint()], env=env, cwd=ROOT, text=True,
                              stderr=subprocess.PIPE, stdout=subprocess.DEVNULL)
    try:
        line = router.stderr.readline()     # "router <zid> listening on ...": it is up
        assert "listening on" in line, line
        router.send_signal(signal.SIGINT)
        assert router.wait(timeout=30) == 130
    finally:
        if router.poll() is None:
            router.kill()
            router.wait()


def _noise_wav(path: Path, seconds: float = 1.5) -> Path:
    rng = np.random.default_rng(7)
    samples = (rng.normal(0, 3000, int(16000 * seconds))).clip(-32768, 32767).astype("<i2")
    buffer = io.BytesIO()
    with wave.open(buffer, "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(16000)
        w.writeframes(samples.tobytes())
    path.write_bytes(buffer.getvalue())
    return path


def test_2_listen_that_takes_nothing_as_said(tmp_path):
    """Noise is not an instruction: nothing on stdout, the reason on stderr, status 2."""
    wav = _noise_wav(tmp_path / "noise.wav")
    run = specrepair("listen", str(wav), timeout=120)
    assert run.returncode == 2, (run.stdout, run.stderr)
    assert run.stdout == ""
    assert one_line(run.stderr, "listen").startswith("specrepair listen: nothing taken as said")
