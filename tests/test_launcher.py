"""The compiled launcher: ``specrepair synth`` handed to the resident without Python, and
Python for everything else, the same command either way."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import time
from pathlib import Path

import pytest

from services.cli import launcher
from services.cli import resident
from tests.residents import (SLOW, SPEC, environment, kill_the_command_midway,
                            residents, serve_with_packages, socket_of, stop, synth,
                            upgrade, verdict_without_time, wait_for_resident)

# (CI installs a compiler and sets SPECREPAIR_REQUIRE_COMPILER: there these tests must run)
pytestmark = pytest.mark.skipif(
    launcher.compiler() is None and not os.environ.get("SPECREPAIR_REQUIRE_COMPILER"),
    reason="no C compiler")

# stands in for Python: writes what it was given to $RECORD and fails, so that a command the
# launcher hands to Python can never pass for one the resident answered
FAKE_PYTHON = """#!/bin/sh
{ printf 'RESIDENT=%s\\n' "${SPECREPAIR_RESIDENT-unset}"
  for a in "$@"; do printf 'ARG=%s\\n' "$a"; done; } > "$RECORD"
exit 99
"""


@pytest.fixture(scope="module", params=["plain", "sanitized"])
def built(request, tmp_path_factory) -> dict[str, Path]:
    """The launchers, built as setup builds them and again under AddressSanitizer and
    UndefinedBehaviorSanitizer (every test runs on both; a report fails it)."""
    folder = tmp_path_factory.mktemp(f"launcher-{request.param}")
    fake = folder / "python"
    fake.write_text(FAKE_PYTHON)
    fake.chmod(0o755)
    flags = launcher.SANITIZER_FLAGS if request.param == "sanitized" else ()
    return {
        "real": launcher.build(folder / "specrepair", flags=("-Werror", *flags)),
        "fake": launcher.build(folder / "specrepair-fake", python=str(fake), flags=flags),
        "fake_quick": launcher.build(folder / "specrepair-fake-1s", python=str(fake), answer_s=1,
                                     flags=flags),
    }


@pytest.fixture
def env(tmp_path):
    with environment() as environ:
        environ["RECORD"] = str(tmp_path / "record.txt")
        yield environ


def run(command: Path, env, *args, cwd=None, timeout=60) -> subprocess.CompletedProcess:
    return subprocess.run([str(command), *map(str, args)], env=env, cwd=cwd,
                          capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)


def handed_to_python(env, done: subprocess.CompletedProcess) -> list[str]:
    """The fake Python's record (RESIDENT=..., then ARG=... each), after checking it ran."""
    assert done.returncode == 99, done.stderr
    return Path(env["RECORD"]).read_text().splitlines()


def started_resident(env) -> Path:
    synth(env, SPEC)
    return wait_for_resident(env)



def test_it_builds_without_a_warning_and_is_told_from_pips_script(built, tmp_path):
    assert launcher.is_compiled(built["real"])
    script = tmp_path / "specrepair"
    script.write_text("#!/usr/bin/python3\nimport sys\n")
    assert not launcher.is_compiled(script) and not launcher.is_compiled(tmp_path / "none")


def test_a_resident_answers_synth_the_same_as_the_command_alone(built, env, tmp_path):
    started_resident(env)
    alone = synth({**env, resident.ENV: "0"}, SPEC, "--json")
    served = run(built["fake"], env, "synth", SPEC, "--json")
    assert served.returncode == 0 and served.stderr == ""
    assert verdict_without_time(served.stdout) == verdict_without_time(alone.stdout)
    # the caller's working directory, its relative paths and its exit status and messages
    work = tmp_path / "work"
    work.mkdir()
    (work / "spec.structuredslugs").write_text(
        "[INPUT]\na\n[OUTPUT]\nb\n[SYS_TRANS]\nb' <-> !b\n[SYS_LIVENESS]\nb\n")
    served = run(built["fake"], env, "synth", "spec.structuredslugs", "--strategy", "c.json",
                 cwd=work)
    assert served.returncode == 0 and served.stdout.startswith("realizable")
    assert (work / "c.json").stat().st_size > 0
    missing = run(built["fake"], env, "synth", "no-such.structuredslugs", cwd=work)
    alone = synth({**env, resident.ENV: "0"}, "no-such.structuredslugs", cwd=work)
    assert (missing.returncode, missing.stderr) == (alone.returncode, alone.stderr) == (
        2, alone.stderr)
    bad = run(built["fake"], env, "synth", SPEC, "--jobs", "7")
    assert bad.returncode == 2 and "--jobs must be 1 or 2" in bad.stderr


def test_the_callers_limits_and_umask_reach_the_command(built, env, tmp_path):
    started_resident(env)
    work = tmp_path / "work"
    work.mkdir()
    (work / "spec.structuredslugs").write_text(
        "[INPUT]\na\n[OUTPUT]\nb\n[SYS_TRANS]\nb' <-> !b\n[SYS_LIVENESS]\nb\n")

    def synth_with(shell: str) -> subprocess.CompletedProcess:
        return subprocess.run(
            ["/bin/sh", "-c", f"{shell}; exec {built['fake']} synth spec.structuredslugs"
                              " --strategy out.json"],
            env=env, cwd=work, capture_output=True, text=True, timeout=60)

    done = synth_with("umask 077")
    assert done.returncode == 0, done.stderr
    assert (work / "out.json").stat().st_mode & 0o777 == 0o600
    (work / "out.json").unlink()
    done = synth_with("ulimit -f 0")                 # no file may grow
    assert done.returncode == 2 and "File too large" in done.stderr


def test_every_other_command_goes_to_python_with_its_arguments_as_given(built, env):
    started_resident(env)
    done = run(built["fake"], env, "ground", "put the ‘red’ cube  in the bin", "--json")
    assert handed_to_python(env, done) == [
        "RESIDENT=1", "ARG=-P", "ARG=-m", "ARG=services.cli", "ARG=ground",
        "ARG=put the ‘red’ cube  in the bin", "ARG=--json"]
    for args in (["--help"], [], ["--log-level", "DEBUG", "synth", str(SPEC)]):
        done = run(built["fake"], env, *args)
        assert handed_to_python(env, done)[4:] == [f"ARG={a}" for a in args]


def test_real_python_runs_what_no_resident_answers_and_starts_one(built, env, tmp_path):
    alone = synth({**env, resident.ENV: "0"}, SPEC, "--json")
    first = run(built["real"], env, "synth", SPEC, "--json")
    assert first.returncode == 0
    assert verdict_without_time(first.stdout) == verdict_without_time(alone.stdout)
    wait_for_resident(env)
    assert run(built["real"], env, "synth", SPEC, "--json").returncode == 0
    helped = run(built["real"], env, "--help")
    assert helped.returncode == 0 and "usage: specrepair" in helped.stdout
    # a folder of the user's own that has a ``services`` package does not stand in for ours
    (tmp_path / "services").mkdir()
    (tmp_path / "services" / "__init__.py").write_text("raise SystemExit('not ours')\n")
    helped = run(built["real"], env, "--help", cwd=tmp_path)
    assert helped.returncode == 0 and "usage: specrepair" in helped.stdout


def test_no_resident_off_or_an_unsafe_directory_leave_it_to_python(built, env):
    done = run(built["fake"], env, "synth", SPEC)            # none yet: Python starts one
    assert handed_to_python(env, done)[:5] == [
        "RESIDENT=1", "ARG=-P", "ARG=-m", "ARG=services.cli", "ARG=synth"]
    started_resident(env)
    done = run(built["fake"], {**env, resident.ENV: " Off\n"}, "synth", SPEC)
    assert handed_to_python(env, done)[0] == "RESIDENT= Off"
    os.chmod(socket_of(env).parent, 0o777)                   # anyone may put a socket there
    done = run(built["fake"], env, "synth", SPEC)
    assert handed_to_python(env, done)[0] == "RESIDENT=1"


def test_a_resident_that_does_not_answer_is_passed_over_for_good(built, env):
    started_resident(env)
    [pid] = residents(Path(env["XDG_RUNTIME_DIR"]))
    stop(pid)
    try:
        done = run(built["fake_quick"], env, "synth", SPEC)
    finally:
        os.kill(pid, signal.SIGCONT)
    assert handed_to_python(env, done)[0] == "RESIDENT=0"    # Python must not ask it again
    # (issue 29, finding 5) it waited out the answer time (5 s for every synth) before: now it
    # sees the resident is stopped and says so, without waiting
    assert done.stderr.startswith(f"specrepair synth: the resident solver (pid {pid}) is stopped;")


def test_a_resident_that_takes_no_request_in_time_is_passed_over_and_said_so(built, env):
    path = socket_of(env)
    path.parent.mkdir(mode=0o700, exist_ok=True)
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as silent:   # listens, never answers
        silent.bind(str(path))
        silent.listen()
        done = run(built["fake_quick"], env, "synth", SPEC)
    assert handed_to_python(env, done)[0] == "RESIDENT=0"
    assert done.stderr.startswith("specrepair synth: the resident solver did not answer within 1 s")


def test_an_out_of_date_resident_leaves_it_to_python_which_starts_another(built, env, tmp_path):
    packages = tmp_path / "lib" / "site-packages"
    server = serve_with_packages(env, packages)
    assert run(built["fake"], env, "synth", SPEC).returncode == 0
    upgrade(packages)
    done = run(built["fake"], env, "synth", SPEC)
    assert handed_to_python(env, done)[0] == "RESIDENT=1"
    assert server.wait(timeout=30) == 0 and not socket_of(env).exists()


def test_ctrl_c_reaches_the_command(built, env):
    started_resident(env)
    caller = subprocess.Popen([str(built["fake"]), "synth", str(SLOW)], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              stdin=subprocess.DEVNULL)
    time.sleep(1.5)
    caller.send_signal(signal.SIGINT)
    _, stderr = caller.communicate(timeout=30)
    assert caller.returncode == 130 and stderr.strip() == "specrepair synth: interrupted"


def test_a_command_whose_child_dies_says_so(built, env):
    started_resident(env)
    status, stderr = kill_the_command_midway(env, [str(built["fake"]), "synth", str(SLOW)])
    assert status == 1
    assert stderr.strip() == "specrepair synth: the resident solver stopped before it answered"


def test_a_closed_stdout_is_one_line_and_status_1_not_output_lost(built, env, tmp_path):
    """Finding 6: with fd 1 closed the launcher's socket took fd 1 and was handed to the
    solver as its stdout: the output vanished and the status was 0. Now the closed fds get
    /dev/null before anything else, and a closed stdout is said in one line, status 1, the
    same as Python says it."""
    started_resident(env)
    for command in ("synth", "status"):
        done = subprocess.run(["sh", "-c", 'exec "$@" >&-', "sh", str(built["real"]), command,
                               str(SPEC)], env=env, capture_output=True, text=True, timeout=60)
        assert done.returncode == 1, done.stderr
        assert done.stderr == (f"specrepair {command}: standard output is closed (give it a "
                               f"file or /dev/null)\n")
    closed_stdin = subprocess.run(["sh", "-c", 'exec "$@" <&- 2>&-', "sh", str(built["real"]),
                                   "synth", str(SPEC), "--json"], env=env, capture_output=True,
                                  text=True, timeout=60)
    assert closed_stdin.returncode == 0 and '"verdict"' in closed_stdin.stdout


def test_setup_keeps_pips_script_without_a_compiler(tmp_path, monkeypatch, capsys):
    target = tmp_path / "specrepair"
    target.write_text("#!python\n")
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    assert launcher.main([str(target)]) == 0
    assert target.read_text() == "#!python\n"
    assert "kept" in capsys.readouterr().err
    monkeypatch.delenv("CC")
    assert launcher.main([str(target)]) == 0 and launcher.is_compiled(target)
    assert launcher.main(["a", "b"]) == 2
