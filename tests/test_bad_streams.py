"""No command answers bad bytes or closed streams with a traceback (issue 29, finding 7): an
argument that is not UTF-8 is refused in one line with status 2, a closed stdout in one line
with status 1 (nothing the command said could be seen), a closed stdin reads as empty, and a
typed line that is not UTF-8 is refused with status 2. Every command, as a real process."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest

from services.cli import COMMANDS
from services.dialog.tests.test_clarify import PICK
from tests.test_session_command import stack  # noqa: F401  (the fixture)

EVERY_COMMAND = sorted(COMMANDS)
NOT_UTF8 = b"Pick up the \xff\xfe cube"


def specrepair(*argv, closing: str = "", stdin: bytes | None = None, timeout: float = 60):
    """``specrepair ARGV`` as a process, with the shell's redirections ``closing`` (``>&-``)."""
    command = [sys.executable, "-m", "services.cli", *argv]
    if closing:
        command = ["sh", "-c", f'exec "$@" {closing}', "sh", *command]
    return subprocess.run(command, input=stdin, capture_output=True, timeout=timeout,
                          env={**os.environ, "SPECREPAIR_RESIDENT": "0"},
                          stdin=subprocess.DEVNULL if stdin is None else None)


def one_line(done) -> str:
    err = done.stderr.decode("utf-8", "replace")
    assert "Traceback" not in err, err
    assert err.count("\n") == 1, err
    return err


@pytest.mark.parametrize("command", EVERY_COMMAND)
def test_a_closed_stdout_is_one_line_and_status_1(command):
    done = specrepair(command, "--help", closing=">&-")
    err = one_line(done)
    assert done.returncode == 1 and "standard output is closed" in err, err
    assert err.startswith(f"specrepair {command}: ")


@pytest.mark.parametrize("command", EVERY_COMMAND)
def test_an_argument_that_is_not_utf8_is_one_line_and_status_2(command):
    done = specrepair(command.encode(), NOT_UTF8)
    err = one_line(done)
    assert done.returncode == 2 and "argument 2 is not UTF-8 text" in err, err


@pytest.mark.parametrize("option", ["--instruction", "--answer"])
def test_session_instruction_or_answer_not_utf8_is_status_2(option):
    argv = ["session", "--scene", "sorting-01", "--instruction", "Pick up the red cube",
            "--answer", "yes"]
    argv[argv.index(option) + 1] = NOT_UTF8
    done = specrepair(*argv)
    assert done.returncode == 2 and "is not UTF-8 text" in one_line(done)


def test_the_launcher_and_pips_script_keep_the_same_rule():
    launcher = os.path.join(os.path.dirname(sys.executable), "specrepair")
    if not os.path.exists(launcher):
        pytest.skip("no specrepair beside the interpreter")
    done = subprocess.run(["sh", "-c", 'exec "$@" >&-', "sh", launcher, "status"],
                          capture_output=True, timeout=60)
    assert done.returncode == 1 and "standard output is closed" in one_line(done)


def test_chat_with_stdin_closed_ends_without_a_traceback(stack):  # noqa: F811
    done = specrepair("chat", "--scene", "sorting-03", "--quiet", "--connect", stack[0],
                      closing="<&-")
    err = done.stderr.decode()
    assert "Traceback" not in err and done.returncode == 0, err


def test_chat_with_a_line_not_utf8_is_one_line_and_status_2(stack):  # noqa: F811
    done = specrepair("chat", "--scene", "sorting-03", "--quiet", "--connect", stack[0],
                      stdin=NOT_UTF8 + b"\n")
    err = one_line(done)
    assert done.returncode == 2 and "standard input is not UTF-8 text" in err, err


def test_session_asking_at_the_terminal_with_stdin_closed_or_not_utf8(stack):  # noqa: F811
    argv = ["session", "--scene", "sorting-03", "--instruction", PICK, "--no-execute",
            "--answer", "ask", "--connect", stack[0]]
    closed = specrepair(*argv, closing="<&-")
    assert closed.returncode == 1, closed.stderr
    assert "no answer on standard input" in closed.stderr.decode()
    assert "Traceback" not in closed.stderr.decode()
    bad = specrepair(*argv, stdin=b"the one on your \xffleft\n")
    assert bad.returncode == 2, bad.stderr
    assert "standard input is not UTF-8 text" in bad.stderr.decode()
    assert "Traceback" not in bad.stderr.decode()


@pytest.mark.parametrize("command", [["up", "--services", "grounder"], ["router"]])
def test_ctrl_c_ends_up_and_router_with_130_and_sigterm_with_143(command, tmp_path):
    """Finding 11: ``up`` ended with Ctrl-C said 0; every command says 130."""
    from common.stack import free_port
    for signum, status in ((signal.SIGINT, 130), (signal.SIGTERM, 143)):
        home = tmp_path / f"home-{signum}"
        env = {**os.environ, "SPECREPAIR_HOME": str(home)}
        env.pop("SPECREPAIR_ZENOH_CONNECT", None)
        process = subprocess.Popen(
            [sys.executable, "-m", "services.cli", *command, "--listen",
             f"tcp/127.0.0.1:{free_port()}"], env=env, stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        try:
            said = []
            for line in process.stderr:
                said.append(line)
                if line.startswith(("stack up on", "router ")):
                    break
            assert process.poll() is None, "".join(said)
            process.send_signal(signum)
            rest = process.communicate(timeout=60)[1]
        finally:
            if process.poll() is None:
                process.kill()
        assert process.returncode == status, "".join(said) + rest
        assert "Traceback" not in rest, rest
