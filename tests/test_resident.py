"""The resident solver: a ``specrepair synth`` it answers behaves as one that runs alone."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from services.cli import resident, resident_server
from tests.residents import (ASK, ROOT, SLOW, SPEC, ask, environment, socket_of,
                            kill_the_command_midway, residents,
                            serve_with_packages, stop, synth, upgrade,
                            verdict_without_time, wait_for_resident)


@pytest.fixture
def env():
    """An environment whose residents live in a directory of this test's; killed after it."""
    with environment() as environ:
        yield environ


def test_the_first_command_starts_a_resident_and_the_next_is_answered_the_same_way(env,
                                                                                   tmp_path):
    alone = synth({**env, resident.ENV: "0"}, SPEC, "--json")
    first = synth(env, SPEC, "--json")    # starts the resident; its pipes close at once
    assert first.returncode == 0
    assert verdict_without_time(first.stdout) == verdict_without_time(alone.stdout)
    wait_for_resident(env)
    served = ask(env, SPEC, "--json")
    assert served.stderr.strip() == "SERVED 0"
    assert verdict_without_time(served.stdout) == verdict_without_time(alone.stdout)
    # the caller's working directory: a relative spec and a relative output file
    work = tmp_path / "work"
    work.mkdir()
    (work / "spec.structuredslugs").write_text(
        "[INPUT]\na\n[OUTPUT]\nb\n[SYS_TRANS]\nb' <-> !b\n[SYS_LIVENESS]\nb\n")
    served = ask(env, "spec.structuredslugs", "--strategy", "controller.json", cwd=work)
    assert served.stderr.strip() == "SERVED 0" and served.stdout.startswith("realizable")
    assert (work / "controller.json").stat().st_size > 0
    # (alone too, nothing but the verdict: dd had logged a warning for every empty substitution)
    alone = synth({**env, resident.ENV: "0"}, "spec.structuredslugs", "--strategy", "c.json",
                  cwd=work)
    assert alone.stderr == "" and alone.stdout == served.stdout.replace(
        served.stdout.split("(")[1].split(")")[0], alone.stdout.split("(")[1].split(")")[0])
    # errors: the same line and status as alone
    missing = ask(env, "no-such.structuredslugs", cwd=work)
    alone = synth({**env, resident.ENV: "0"}, "no-such.structuredslugs", cwd=work)
    assert missing.stderr.splitlines() == [*alone.stderr.splitlines(), "SERVED 2"]
    assert alone.returncode == 2



def test_ctrl_c_reaches_the_command_the_resident_runs(env):
    synth(env, SPEC)
    wait_for_resident(env)
    slow = SLOW
    caller = subprocess.Popen([sys.executable, "-m", "services.cli", "synth", str(slow)],
                              env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True, stdin=subprocess.DEVNULL)
    time.sleep(1.5)
    caller.send_signal(signal.SIGINT)
    _, stderr = caller.communicate(timeout=60)
    # interrupted, not finished: what happened, however loaded the machine (how long a command
    # through the resident takes is `specrepair bench synth --slugs`'s to measure)
    assert caller.returncode == 130 and stderr.strip() == "specrepair synth: interrupted"
    # and the resident goes on answering
    assert ask(env, SPEC).stderr.strip().endswith("SERVED 0")


def test_the_time_limit_holds_in_the_resident(env):
    synth(env, SPEC)
    wait_for_resident(env)
    slow = SLOW
    done = ask(env, slow, "--time-limit", "1")
    alone = synth({**env, resident.ENV: "0"}, slow, "--time-limit", "1")
    # out of time is a failure of the system, status 1 (docs/cli.md)
    assert "time limit" in alone.stderr and alone.returncode == 1
    # the stage it was stopped in ("during building the BDDs", "during the outer fixpoint Z") is
    # the machine's load's to decide: the resident's command starts warm, the one alone does not
    stages = re.compile(r"\(during [^)]*\)")
    assert [stages.sub("(during ...)", line) for line in done.stderr.splitlines()] == [
        *(stages.sub("(during ...)", line) for line in alone.stderr.splitlines()), "SERVED 1"]


def test_junk_and_other_users_are_turned_away_and_the_resident_goes_on(env):
    synth(env, SPEC)
    path = wait_for_resident(env)
    with socket.socket(socket.AF_UNIX) as junk:
        junk.connect(str(path))
        junk.sendall(b"\xff" * 100 + b"GET / HTTP/1.0\r\n\r\n")
        assert _answer(junk) == b""               # closed, nothing said
    with socket.socket(socket.AF_UNIX) as cut:
        cut.connect(str(path))
        cut.sendall((10_000).to_bytes(8, "big") + b"/tmp\0")    # shorter than it says
    if os.getuid() == 0:   # another user, let through the file permissions on purpose
        os.chmod(path.parent.parent, 0o711)
        os.chmod(path.parent, 0o777)
        os.chmod(path, 0o777)
        read_end, write_end = os.pipe()
        pid = os.fork()
        if pid == 0:
            try:
                os.close(read_end)
                os.setuid(65534)
                with socket.socket(socket.AF_UNIX) as other:
                    other.connect(str(path))
                    request = b"\0".join([b"/", b"18", b"RLIMIT_AS:-1:-1", b"1", b"synth"])
                    try:
                        other.sendmsg([len(request).to_bytes(8, "big") + request])
                    except BrokenPipeError:     # closed on it before it had said anything
                        os._exit(0)
                    os._exit(0 if _answer(other) == b"" else 1)
            except BaseException as error:
                os.write(write_end, f"{type(error).__name__}: {error}".encode())
                os._exit(2)
        os.close(write_end)
        _, status = os.waitpid(pid, 0)
        with os.fdopen(read_end, "rb") as why:
            assert os.waitstatus_to_exitcode(status) == 0, why.read().decode()
        os.chmod(path.parent, 0o700)
    assert ask(env, SPEC).stderr.strip().endswith("SERVED 0")


def _answer(connection) -> bytes:
    connection.settimeout(10)
    try:
        return connection.recv(16)
    except ConnectionResetError:      # closed with what was sent still unread
        return b""


def test_a_resident_that_does_not_answer_is_passed_over(env):
    synth(env, SPEC)
    wait_for_resident(env)
    [pid] = residents(Path(env["XDG_RUNTIME_DIR"]))
    stop(pid)
    try:
        done = ask(env, SPEC, answer_s=0.5)
    finally:
        os.kill(pid, signal.SIGCONT)
    assert done.stderr.strip().endswith("ALONE")
    # (issue 29, finding 5) it waited out the answer time before: now it sees the resident is
    # stopped and says so, without waiting
    assert done.stderr.startswith(f"specrepair synth: the resident solver (pid {pid}) is stopped;")
    assert done.stdout.startswith("unrealizable")
    assert ask(env, SPEC).stderr.strip().endswith("SERVED 0")


def test_a_resident_that_takes_no_request_in_time_is_passed_over_and_said_so(env):
    path = socket_of(env)
    path.parent.mkdir(mode=0o700, exist_ok=True)
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as silent:   # listens, never answers
        silent.bind(str(path))
        silent.listen()
        done = ask(env, SPEC, answer_s=0.5)
    assert done.stderr.startswith("specrepair synth: the resident solver did not answer within"
                                  " 0.5 s;") and done.stderr.strip().endswith("ALONE")


def test_a_command_whose_child_dies_says_so(env):
    synth(env, SPEC)
    wait_for_resident(env)
    status, stderr = kill_the_command_midway(
        env, [sys.executable, "-m", "services.cli", "synth", str(SLOW)])
    assert status == 1
    assert stderr.strip() == "specrepair synth: the resident solver stopped before it answered"


def test_a_resident_whose_code_changed_turns_the_command_back_and_leaves(env, tmp_path):
    packages = tmp_path / "lib" / "site-packages"     # a folder of installed packages it runs
    server = serve_with_packages(env, packages)
    assert ask(env, SPEC).stderr.strip().endswith("SERVED 0")
    upgrade(packages)
    done = ask(env, SPEC)
    assert done.stderr.strip().endswith("ALONE") and done.stdout.startswith("unrealizable")
    assert server.wait(timeout=30) == 0                       # it left
    wait_for_resident(env)                                    # and the caller started another
    assert ask(env, SPEC).stderr.strip().endswith("SERVED 0")


def test_the_resident_leaves_when_idle(tmp_path):
    folder = tmp_path / "r"
    folder.mkdir(mode=0o700)
    path = folder / "synth.sock"
    subprocess.run([sys.executable, "-c",
                    "import sys\nfrom services.cli.resident_server import serve\n"
                    f"sys.exit(serve({str(path)!r}, idle_s=0.5))"], check=True, timeout=60,
                   env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert not path.exists()    # it returned by itself (the timeout is only a guard)


def test_an_unsafe_directory_is_never_used(env):
    folder = Path(env["XDG_RUNTIME_DIR"]) / "specrepair"
    folder.mkdir(mode=0o755)
    os.chmod(folder, 0o777)                 # anyone may put a socket there
    done = ask(env, SPEC)
    assert done.stderr.strip().endswith("ALONE") and done.stdout.startswith("unrealizable")
    time.sleep(1.0)
    assert list(folder.iterdir()) == [] and not residents(Path(env["XDG_RUNTIME_DIR"]))


def test_off_means_no_resident(env):
    done = ask({**env, resident.ENV: "off"}, SPEC)
    assert done.stderr.strip().endswith("ALONE")
    time.sleep(1.0)
    assert not (Path(env["XDG_RUNTIME_DIR"]) / "specrepair").exists() or not list(
        (Path(env["XDG_RUNTIME_DIR"]) / "specrepair").iterdir())


def test_a_changed_source_file_makes_a_new_fingerprint(tmp_path):
    for folder in ("services/cli", "services/synth", "common"):
        (tmp_path / folder).mkdir(parents=True)
        (tmp_path / folder / "a.py").write_text("x = 1\n")
    before = resident.fingerprint(str(tmp_path))
    assert resident.fingerprint(str(tmp_path)) == before
    (tmp_path / "services/synth/a.py").write_text("x = 22\n")
    assert resident.fingerprint(str(tmp_path)) != before


def test_an_installed_or_upgraded_package_makes_a_new_fingerprint(tmp_path, monkeypatch):
    packages = tmp_path / "lib" / "site-packages"
    (packages / "dd").mkdir(parents=True)
    monkeypatch.setattr(sys, "path", [str(packages)] + sys.path)
    os.utime(packages, ns=(1_000_000_000, 1_000_000_000))
    before = resident.fingerprint()
    (packages / "dd-0.7.dist-info").mkdir()        # what pip does on an upgrade
    os.utime(packages, ns=(2_000_000_000, 2_000_000_000))
    assert resident.fingerprint() != before


def test_the_callers_limits_and_umask_go_with_the_request():
    request = resident_server.Request(b"\0".join([
        b"/tmp", b"63", b"RLIMIT_AS:100:200,RLIMIT_CPU:-1:-1", b"2", b"synth", b"x.slugsin",
        b"HOME=/root", b"EMPTY=", b"junk"]))
    assert (request.cwd, request.umask, request.argv) == ("/tmp", 63, ["synth", "x.slugsin"])
    assert request.limits == {"RLIMIT_AS": (100, 200), "RLIMIT_CPU": (-1, -1)}
    assert request.environ == {"HOME": "/root", "EMPTY": ""}
    for bad in (b"/tmp\0" b"63\0RLIMIT_NOFILE:1:1\0" b"1\0synth",
                b"/tmp\0" b"63\0RLIMIT_AS:1:1\0" b"1\0rm",
                b"/tmp\0" b"63\0RLIMIT_AS:1:1\0" b"5\0synth"):
        with pytest.raises(ValueError):
            resident_server.Request(bad)


def test_a_directory_too_deep_for_a_socket_is_never_used(tmp_path, monkeypatch):
    deep = tmp_path / ("d" * 100)
    deep.mkdir(mode=0o700)
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(deep))
    monkeypatch.setenv(resident.ENV, "1")
    assert resident.socket_path() is None
    assert resident.run(["synth", str(SPEC)]) is None     # and nothing is started
    assert not list((deep / "specrepair").iterdir())


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="no /dev/full")
def test_output_that_cannot_be_written_is_an_error_alone_and_in_the_resident(env):
    def to_full_disk(environ, caller: list[str]) -> subprocess.CompletedProcess:
        with open("/dev/full", "w") as full:
            return subprocess.run(caller, env=environ, stdout=full, stderr=subprocess.PIPE,
                                  text=True, timeout=60, stdin=subprocess.DEVNULL)

    command = [sys.executable, "-m", "services.cli", "synth", str(SPEC)]
    alone = to_full_disk({**env, resident.ENV: "0"}, command)
    assert alone.returncode == 1
    assert alone.stderr == "specrepair synth: [Errno 28] No space left on device\n"
    synth(env, SPEC)
    wait_for_resident(env)
    served = to_full_disk(env, [sys.executable, "-c", ASK, "5", "synth", str(SPEC)])
    assert served.returncode == 0 and served.stderr.splitlines() == [
        alone.stderr.strip(), "SERVED 1"]
