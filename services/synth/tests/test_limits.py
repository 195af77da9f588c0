"""Input is bounded where it enters, and every request ends by its deadline.

Each case that could grow without bound runs ``specrepair synth`` in a child process under an
address-space and CPU limit and a timeout, so that a regression fails the test instead of eating
the machine; the tests assert the outcome (exit status, a one-line error, the process killed),
never how long it took.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest

from common.slugs_files import parse_structuredslugs, read_spec
from common.slugs_format import (MAX_DEPTH, MAX_FILE_BYTES, MAX_FORMULA_TOKENS, parse_formula, quote,
                                 tree_depth)
from common.spec import SpecError
from services.cli.synth_cmd import default_jobs
from services.synth.bdd_game import encode
from services.synth.core import synthesize
from services.synth.errors import SolveTimeout
from services.synth.worker import WorkerDied, run_in_child

MEMORY_BYTES = 2 * 2**30
CPU_S = 120
HEADER = "[INPUT]\na\n[OUTPUT]\nb\n[SYS_TRANS]\n"


def _bounded() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_BYTES, MEMORY_BYTES))
    resource.setrlimit(resource.RLIMIT_CPU, (CPU_S, CPU_S))


def synth(*args: str, timeout: float = 180) -> subprocess.CompletedProcess:
    """``specrepair synth ARGS`` in a child with bounded memory, CPU and time."""
    return subprocess.run([sys.executable, "-m", "services.cli", "synth", *args],
                          capture_output=True, text=True, timeout=timeout,
                          preexec_fn=_bounded, stdin=subprocess.DEVNULL)


def assert_one_line_error(done: subprocess.CompletedProcess, *, status: int = 2) -> str:
    assert done.returncode == status, done.stderr[-2000:]
    assert done.stdout == ""
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr, done.stderr[-2000:]
    return done.stderr


# --- files ------------------------------------------------------------------------------------

def test_dev_zero_is_refused_before_a_byte_is_read():
    error = assert_one_line_error(synth("/dev/zero"))
    assert "not a regular file" in error


def test_a_fifo_is_refused_without_waiting_for_a_writer(tmp_path):
    fifo = tmp_path / "spec.structuredslugs"
    os.mkfifo(fifo)
    assert "not a regular file" in assert_one_line_error(synth(str(fifo)))


def test_a_directory_and_a_missing_file_are_refused(tmp_path):
    assert "not a regular file" in assert_one_line_error(synth(str(tmp_path)))
    assert "No such file" in assert_one_line_error(synth(str(tmp_path / "none.slugsin")))


def test_a_file_past_the_size_cap_is_refused_unread(tmp_path):
    big = tmp_path / "big.structuredslugs"
    with big.open("wb") as handle:  # sparse: 20 MB that take no room
        handle.truncate(20 * 2**20)
    error = assert_one_line_error(synth(str(big)))
    assert "more than the 8.0 MiB allowed" in error and len(error) < 300


def test_a_long_line_is_cut_in_the_error(tmp_path):
    line = "b' & " + "x" * (MAX_FILE_BYTES - 100)  # one line of almost the whole cap
    path = tmp_path / "long.structuredslugs"
    path.write_text(HEADER + line + "\n")
    error = assert_one_line_error(synth(str(path)))
    assert "unknown variable" in error and "characters)" in error and len(error) < 500


def test_bytes_that_are_not_utf8_name_their_line(tmp_path):
    path = tmp_path / "bad.structuredslugs"
    path.write_bytes(HEADER.encode() + b"b' & \xff\n")
    assert "line 6 is not UTF-8" in assert_one_line_error(synth(str(path)))


# --- formulas ---------------------------------------------------------------------------------

@pytest.mark.parametrize("formula, reason", [
    ("(" * 100_000 + "b" + ")" * 100_000, "tokens"),
    (" & ".join(["b"] * 100_000), "tokens"),
    ("(" * 5_000 + "b" + ")" * 5_000, "nests deeper"),
    ("!" * 5_000 + "b", "nests deeper"),
    ("(" * 5_000 + "b" + ")" * 5_000 + " = 1", "nests deeper"),
    ("& " * 5_000 + "b " * 5_001, "nests deeper"),  # prefix notation
])
def test_deep_or_long_formulas_end_in_a_spec_error(formula, reason):
    with pytest.raises(SpecError, match=reason) as error:
        parse_structuredslugs(HEADER + formula + "\n")
    assert error.value.line == 6 and len(str(error.value)) < 300


def test_within_the_bounds_formulas_read_as_before():
    deep = "(" * (MAX_DEPTH // 2) + "a' -> b'" + ")" * (MAX_DEPTH // 2)
    assert parse_formula(deep) == ("imp", ("var", "a", True), ("var", "b", True))
    # a long conjunction is a balanced tree, so it stays shallow
    terms = MAX_FORMULA_TOKENS // 2 - 1
    tree = parse_formula(" & ".join(["b'"] * terms))
    assert tree_depth(tree) <= terms.bit_length() + 1
    assert synthesize(parse_structuredslugs(HEADER + " | ".join(["b'"] * 5_000) + "\n"),
                      want_core=False).verdict == "realizable"


def test_the_cli_turns_a_100000_deep_formula_into_one_line(tmp_path):
    path = tmp_path / "deep.structuredslugs"
    path.write_text(HEADER + "(" * 100_000 + "b" + ")" * 100_000 + "\n")
    assert "line 6" in assert_one_line_error(synth(str(path)))


def test_a_6kb_spec_of_nested_parentheses_ends_by_its_time_limit(tmp_path):
    path = tmp_path / "nested.structuredslugs"
    path.write_text(HEADER + "(" * 3_000 + "b' & a" + ")" * 3_000 + "\n")
    assert path.stat().st_size > 6_000
    assert "nests deeper" in assert_one_line_error(synth(str(path), "--time-limit", "5"))
    # just within the depth bound it is solved
    depth = MAX_DEPTH - 10
    path.write_text(HEADER + "(" * depth + "b' <-> a'" + ")" * depth + "\n")
    done = synth(str(path), "--time-limit", "60")   # (seconds here; a busy machine is slower)
    assert done.returncode == 0 and done.stdout.startswith("realizable"), done.stderr


def test_quote_cuts_long_input():
    assert quote("short") == "'short'"
    assert quote("y" * 10_000) == repr("y" * 80) + "... (10000 characters)"


# --- the deadline -----------------------------------------------------------------------------

def test_the_time_limit_covers_parsing(tmp_path):
    path = tmp_path / "many.structuredslugs"
    path.write_text(HEADER + "b' | a'\n" * 400_000)  # about 3 MB
    error = assert_one_line_error(synth(str(path), "--time-limit", "0.2"), status=1)
    assert "time limit of 0.2 s" in error


def test_the_time_limit_covers_building_the_bdds(tmp_path):
    # The product of two 16-bit numbers: its BDD grows exponentially in any order.
    path = tmp_path / "product.structuredslugs"
    path.write_text("[INPUT]\nx: 0...65535\ny: 0...65535\n[OUTPUT]\nz: 0...65535\n"
                    "[SYS_TRANS]\nx' * y' = z' + z\n")
    error = assert_one_line_error(synth(str(path), "--time-limit", "1"), status=1)
    assert "time limit of 1 s" in error


def test_reading_and_building_ask_the_deadline_between_steps(tmp_path):
    stages: list[str] = []

    def stop_when_building(stage: str) -> None:
        stages.append(stage)
        if stage == "building the BDDs":
            raise SolveTimeout(1.0, stage)

    path = tmp_path / "product.structuredslugs"
    path.write_text("[INPUT]\nx: 0...255\ny: 0...255\n[OUTPUT]\nz: 0...255\n"
                    "[SYS_TRANS]\nx' * y' = z' + z\n")
    spec = read_spec(path, check=stages.append)
    assert stages == ["parsing the spec"]
    with pytest.raises(SolveTimeout, match="building the BDDs"):
        encode(spec, check=stop_when_building)


# --- the worker process -----------------------------------------------------------------------

def _record_pid_and_hang(path: str) -> None:
    Path(path).write_text(str(os.getpid()))
    import time
    time.sleep(3_600)  # in C, like one long CUDD call: no deadline check runs


def _raise_spec_error() -> None:
    raise SpecError("bad formula", 7, "phrase 2")


def _exit_at_once() -> None:
    os._exit(3)


def test_a_child_that_ignores_its_deadline_is_killed(tmp_path):
    pid_file = tmp_path / "pid"
    with pytest.raises(SolveTimeout, match="killed"):
        run_in_child(_record_pid_and_hang, str(pid_file), limit_s=0.2, grace_s=0.1)
    pid = int(pid_file.read_text())
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)  # gone, and reaped


def test_a_child_gives_back_its_value_or_its_error():
    assert run_in_child(sum, [1, 2, 3], limit_s=30) == 6
    with pytest.raises(SpecError) as error:
        run_in_child(_raise_spec_error, limit_s=30)
    assert (error.value.line, error.value.source, error.value.reason) == (7, "phrase 2",
                                                                          "bad formula")
    with pytest.raises(WorkerDied, match="status 3"):
        run_in_child(_exit_at_once, limit_s=30)


def test_read_spec_refuses_what_is_not_a_regular_file():
    with pytest.raises(SpecError, match="not a regular file"):
        read_spec("/dev/zero")


def test_a_synth_command_killed_outright_takes_its_solver_with_it():
    import signal
    import time
    slow = Path(__file__).parent / "specs" / "slow_counter.structuredslugs"
    command = subprocess.Popen([sys.executable, "-m", "services.cli", "synth", str(slow)],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                               stdin=subprocess.DEVNULL, preexec_fn=_bounded)
    children_file = Path(f"/proc/{command.pid}/task/{command.pid}/children")
    end = time.monotonic() + 60
    solvers: list[str] = []
    while len(solvers) < default_jobs() and time.monotonic() < end:  # one per job
        time.sleep(0.05)
        solvers = children_file.read_text().split()
    assert len(solvers) == default_jobs()
    command.send_signal(signal.SIGKILL)      # no handler runs: only the kernel can end a child
    command.wait(timeout=30)
    end = time.monotonic() + 30
    while any(Path(f"/proc/{pid}").exists() for pid in solvers) and time.monotonic() < end:
        time.sleep(0.05)
    assert not any(Path(f"/proc/{pid}").exists() for pid in solvers)
