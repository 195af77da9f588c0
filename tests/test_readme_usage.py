"""Every ``specrepair ...`` line of README.md's "Usage" section runs as written.

Each line is taken from the section's code blocks (a ``# comment`` after it dropped) and run as
a process in a home and a working directory of its own, with the dialog's speech off (an
environment, not an option: the lines stay as written). Lines that ask at the terminal get their
answers on stdin. The stack's lines (``up --detach``, ``status``, ``monitor``, ``down``) run with
``up`` first and ``down`` last, on the default port when it is free; when something else holds it (another stack on
this machine), on a free port given with ``--listen``/``--connect``, which is what the README's
troubleshooting says to do.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from common.config import CONNECT_ENV, DEFAULT_ENDPOINT
from common.stack import free_endpoint

ROOT = Path(__file__).resolve().parent.parent
STACK_COMMANDS = ("up", "status", "monitor", "down")
SERVING = ("web",)  # serves until Ctrl-C: tests/test_readme_usage.py opens its page
# what a person types at the lines that ask (chat; session --answer ask)
STDIN = {
    "chat": "Pick up the red cube and drop it in the left bin\nyes\nquit\n",
    "session": "yes\nyes\nyes\nyes\n",
}


def usage_lines() -> list[str]:
    text = (ROOT / "README.md").read_text()
    usage = re.search(r"^## Usage\n(.*?)(?=^## )", text, re.S | re.M).group(1)
    lines = []
    for block in re.findall(r"^```\n(.*?)^```", usage, re.S | re.M):
        for line in block.splitlines():
            if line.startswith("specrepair "):
                lines.append(re.sub(r"\s+#.*$", "", line).strip())
    return lines


def test_the_usage_section_has_the_commands_a_user_needs():
    commands = {shlex.split(line)[1] for line in usage_lines()}
    assert {"chat", "session", "scenes", "up", "status", "down", "monitor"} <= commands


def _port_free(endpoint: str) -> bool:
    host, port = endpoint.split("/", 1)[1].rsplit(":", 1)
    with socket.socket() as sock:
        try:
            sock.bind((host, int(port)))
        except OSError:
            return False
    return True


def _run(argv: list[str], env: dict, cwd: Path, stdin: str | None = None,
         timeout: float = 300) -> subprocess.CompletedProcess:
    command = [sys.executable, "-m", "services.cli", *argv]
    with subprocess.Popen(command, env=env, cwd=cwd, text=True, stdin=subprocess.PIPE,
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE) as proc:
        try:
            out, err = proc.communicate(stdin or "", timeout=timeout)
        except subprocess.TimeoutExpired:
            # where its services hang, into their logs, before they are stopped
            _dump_stacks(Path(env["SPECREPAIR_HOME"]))
            proc.kill()
            out, err = proc.communicate()
            pytest.fail(f"{shlex.join(argv)} did not end in {timeout:g} s\nstdout: {out[-1500:]}"
                        f"\nstderr: {err[-1500:]}\n" + _service_logs(Path(env["SPECREPAIR_HOME"])),
                        pytrace=False)
    return subprocess.CompletedProcess(command, proc.returncode, out, err)


def _dump_stacks(home: Path) -> None:
    """SIGUSR2 to every service of a stack of ``home``: each writes its threads' stacks into
    its log (common.runner)."""
    mark = f"SPECREPAIR_HOME={home}".encode()
    for proc in Path("/proc").glob("[0-9]*"):
        try:
            argv = (proc / "cmdline").read_bytes().split(b"\0")
            if mark in (proc / "environ").read_bytes().split(b"\0") and any(
                    a.startswith(b"services.") and a != b"services.cli" for a in argv):
                os.kill(int(proc.name), signal.SIGUSR2)
        except OSError:
            continue
    time.sleep(1.0)


def _service_logs(home: Path, tail: int = 3000) -> str:
    """The end of every service log a stack of ``home`` wrote (what a hang left behind)."""
    return "\n".join(f"--- {log.relative_to(home)}\n{log.read_text(errors='replace')[-tail:]}"
                     for log in sorted(home.glob("logs/*/*.log")))


@pytest.fixture
def home(tmp_path):
    env = dict(os.environ, SPECREPAIR_HOME=str(tmp_path / "home"), SPECREPAIR_DIALOG_SPEECH="0",
               PYTHONPATH=str(ROOT))
    env.pop(CONNECT_ENV, None)
    work = tmp_path / "work"
    work.mkdir()
    return env, work


@pytest.mark.parametrize("line", [l for l in usage_lines()
                                  if shlex.split(l)[1] not in STACK_COMMANDS + SERVING])
def test_a_usage_line_runs_as_written(line, home):
    env, work = home
    argv = shlex.split(line)[1:]
    done = _run(argv, env, work, STDIN.get(argv[0]))
    assert done.returncode == 0, f"{line}\n{done.stdout[-1500:]}\n{done.stderr[-1500:]}"
    assert "Traceback" not in done.stderr
    if argv[0] in ("chat", "session"):
        if "--json" in argv:
            assert json.loads(done.stdout)["task_complete"] is True
        else:
            assert "Done: the task is complete." in done.stdout, done.stdout[-1500:]
    if "--out" in argv:
        out = work / argv[argv.index("--out") + 1]
        assert (out / "report.html").is_file() and (out / "transcript.json").is_file()
    if "--png" in argv:
        assert (work / argv[argv.index("--png") + 1]).stat().st_size > 1000


def test_the_stack_lines_run_in_their_order(home):
    env, work = home
    stack = [l for l in usage_lines() if shlex.split(l)[1] in STACK_COMMANDS]
    # up first and down last; between them the others in the README's order
    lines = sorted(stack, key=lambda l: {"up": 0, "down": 2}.get(shlex.split(l)[1], 1))
    assert [shlex.split(l)[1] for l in lines][0] == "up" and len(lines) == 4
    extra: dict[str, list[str]] = {}
    if not _port_free(DEFAULT_ENDPOINT):
        endpoint = free_endpoint()
        extra = {"up": ["--listen", endpoint], "status": ["--connect", endpoint],
                 "monitor": ["--connect", endpoint]}
    try:
        for line in lines:
            argv = shlex.split(line)[1:]
            done = _run(argv + extra.get(argv[0], []), env, work, timeout=240)
            assert done.returncode == 0, f"{line}\n{done.stdout[-1500:]}\n{done.stderr[-1500:]}"
            if argv[0] == "monitor":
                assert len(done.stdout.splitlines()) == 5
                assert "/v2/rgbd" not in done.stdout
    finally:
        _run(["down"], env, work, timeout=120)


def test_the_web_line_serves_the_page_until_ctrl_c(home):
    import signal
    import time
    import urllib.request

    env, work = home
    [line] = [l for l in usage_lines() if shlex.split(l)[1] == "web"]
    argv = shlex.split(line)[1:]
    if not _port_free("tcp/127.0.0.1:8080"):  # another page on this machine
        argv += ["--listen", free_endpoint().split("/", 1)[1]]
    server = subprocess.Popen([sys.executable, "-m", "services.cli", *argv], env=env, cwd=work,
                              text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        said = server.stdout.readline()
        assert said.startswith("the page is at http://127.0.0.1:"), said + server.stderr.read()
        url = said.split()[4]
        deadline = time.monotonic() + 60
        while True:
            try:
                with urllib.request.urlopen(url, timeout=5) as page:
                    assert page.status == 200 and "data-tab=" in page.read().decode()
                    break
            except OSError:
                assert time.monotonic() < deadline, "the page did not open"
                time.sleep(0.2)
        server.send_signal(signal.SIGINT)
        assert server.wait(timeout=60) in (0, 130)
        assert "Traceback" not in server.stderr.read()
    finally:
        if server.poll() is None:
            server.kill()
            server.wait()
