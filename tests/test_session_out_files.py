"""``specrepair session --out DIR`` in a directory others can write to (issue 29, finding 3):
nothing planted there is followed or opened — a symlink or a FIFO in the way is refused in one
line before the session starts, a file planted while it runs is not written through — and
``--timeout`` holds however long the file system takes. Through the real command, over a real
router with the real dialog service and the dialog tests' fake services."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import pytest

from services.cli import main
from services.cli import session_cmd
from services.dialog.tests.test_clarify import PICK
from tests.test_session_command import stack  # noqa: F401  (the fixture)


def session_out(stack, out, *extra: str) -> list[str]:  # noqa: F811
    endpoint = stack[0]
    return ["session", "--scene", "sorting-03", "--instruction", PICK, "--no-execute",
            "--answer", "the one on your left", "--answer", "yes", "--connect", endpoint,
            "--out", str(out), *extra]


def shared_directory(tmp_path):
    shared = tmp_path / "shared"
    shared.mkdir()
    os.chmod(shared, 0o1777)
    return shared


def test_a_symlink_planted_in_the_way_is_refused_and_its_target_untouched(
        stack, tmp_path, capsys):  # noqa: F811
    shared = shared_directory(tmp_path)
    victim = tmp_path / "victim.txt"
    victim.write_text("the victim's own words\n")
    (shared / "report.html").symlink_to(victim)
    status = main(session_out(stack, shared))
    err = capsys.readouterr().err
    assert status == 2, err
    assert err.strip().count("\n") == 0 and "a symbolic link is in the way" in err, err
    assert victim.read_text() == "the victim's own words\n"
    assert sorted(os.listdir(shared)) == ["report.html"]  # nothing written, no temporaries


def test_a_fifo_in_the_way_is_refused_at_once_rather_than_opened(stack, tmp_path):  # noqa: F811
    shared = shared_directory(tmp_path)
    os.mkfifo(shared / "spec.structuredslugs")
    try:  # (before: blocked opening the FIFO, past its own --timeout of 20 s)
        done = subprocess.run([sys.executable, "-m", "services.cli",
                               *session_out(stack, shared, "--timeout", "20")],
                              capture_output=True, text=True, timeout=60)
    except subprocess.TimeoutExpired:
        with open(shared / "spec.structuredslugs", "rb"):  # let the command go
            pass
        raise AssertionError("session --out blocked on a FIFO in the way") from None
    assert done.returncode == 2 and "a FIFO is in the way" in done.stderr, done.stderr
    assert done.stderr.count("\n") == 1, done.stderr


def test_a_symlink_planted_while_the_session_runs_is_found_before_each_write(
        stack, tmp_path, capsys, monkeypatch):  # noqa: F811
    """Planted after the check at the start, the symlink is found again before each write, and
    once more before the written file is renamed over the name (a rename never follows one)."""
    shared = shared_directory(tmp_path)
    victim = tmp_path / "victim.txt"
    victim.write_text("untouched\n")
    converse = session_cmd.converse

    def plant_then_converse(*args, **kwargs):
        result = converse(*args, **kwargs)
        (shared / "transcript.json").symlink_to(victim)
        return result
    monkeypatch.setattr(session_cmd, "converse", plant_then_converse)
    assert main(session_out(stack, shared)) == 2
    err = capsys.readouterr().err
    assert "transcript.json" in err and "symbolic link is in the way" in err, err
    assert victim.read_text() == "untouched\n"

    from common.files import InTheWay, OutputDirectory
    with OutputDirectory(shared) as directory, pytest.raises(InTheWay):
        with directory.open("report.html") as handle:
            handle.write(b"<p>the report</p>")
            (shared / "report.html").symlink_to(victim)  # planted while it was written
    assert victim.read_text() == "untouched\n"
    assert sorted(os.listdir(shared)) == ["report.html", "transcript.json"]


def test_a_session_out_writes_its_files_and_replaces_its_own_old_ones(stack, tmp_path, capsys):  # noqa: F811
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.html").write_text("an older report")
    assert main(session_out(stack, out, "--json")) == 0
    document = json.loads(capsys.readouterr().out)
    assert json.loads((out / "transcript.json").read_text()) == document
    assert (out / "report.html").read_text().startswith("<!DOCTYPE html>")
    assert not [name for name in os.listdir(out) if name.startswith(".")]
    assert oct(os.stat(out / "report.html").st_mode & 0o777) == "0o644"


def test_timeout_holds_while_the_file_system_does_not_answer(stack, tmp_path, capsys,
                                                            monkeypatch):  # noqa: F811
    """A write that never returns (here: opening a FIFO no one writes to, as a hung network
    file system would) ends the command with status 1 at its --timeout, not later."""
    stuck = tmp_path / "stuck"
    os.mkfifo(stuck)

    def hung_file_system(*args, **kwargs):
        with open(stuck, "rb"):
            pass
    monkeypatch.setattr(session_cmd, "save_outputs", hung_file_system)
    started = time.monotonic()
    status = main(session_out(stack, tmp_path / "out", "--timeout", "4"))
    took = time.monotonic() - started
    err = capsys.readouterr().err
    with open(stuck, "wb"):  # release the stuck thread
        pass
    assert status == 1 and "did not finish within the --timeout of 4 s" in err, err
    assert took < 30


def test_synth_strategy_out_is_not_written_through_a_symlink(tmp_path, capsys):
    """The other files a command writes go the same way: ``synth --strategy OUT``."""
    victim = tmp_path / "victim.txt"
    victim.write_text("untouched\n")
    (tmp_path / "strategy.json").symlink_to(victim)
    spec = tmp_path / "tiny.structuredslugs"
    spec.write_text("[INPUT]\nx\n[OUTPUT]\ny\n[SYS_TRANS]\ny' <-> x'\n")
    status = main(["synth", str(spec), "--strategy", str(tmp_path / "strategy.json")])
    err = capsys.readouterr().err
    assert status == 2 and "a symbolic link is in the way" in err, err
    assert victim.read_text() == "untouched\n"
    (tmp_path / "strategy.json").unlink()
    assert main(["synth", str(spec), "--strategy", str(tmp_path / "strategy.json")]) == 0
    assert json.loads((tmp_path / "strategy.json").read_text())["states"]


@pytest.mark.skipif(os.geteuid() != 0, reason="needs root to give a symlink another owner")
def test_a_directory_symlink_another_user_planted_in_a_shared_directory_is_not_followed(
        stack, tmp_path, capsys):  # noqa: F811
    """Found as a stranger: ``--out /tmp/out`` where another user had made ``/tmp/out`` a
    symlink to the victim's folder wrote the report among the victim's files, replacing theirs
    (where the kernel's protected_symlinks is off, as here)."""
    shared = shared_directory(tmp_path)
    victims = tmp_path / "victims-folder"
    victims.mkdir()
    (victims / "report.html").write_text("the victim's own report\n")
    planted = shared / "out"
    planted.symlink_to(victims)
    os.lchown(planted, 65534, 65534)   # another user's
    status = main(session_out(stack, planted))
    err = capsys.readouterr().err
    assert status == 2 and err.strip().count("\n") == 0, err
    assert "is a symbolic link another user put in the shared directory" in err
    spec = tmp_path / "tiny.structuredslugs"
    spec.write_text("[INPUT]\nx\n[OUTPUT]\ny\n[SYS_TRANS]\ny' <-> x'\n")
    assert main(["synth", str(spec), "--strategy", str(planted / "report.html")]) == 2
    assert "another user put in the shared directory" in capsys.readouterr().err
    assert os.listdir(victims) == ["report.html"]
    assert (victims / "report.html").read_text() == "the victim's own report\n"
    os.lchown(planted, os.geteuid(), os.getegid())   # one's own symlink is followed
    assert main(["synth", str(spec), "--strategy", str(planted / "controller.json")]) == 0
    assert (victims / "controller.json").is_file()
