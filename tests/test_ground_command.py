"""`specrepair ground`: its exit status tells an instruction it understood from one it did not."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

SCENES = Path(__file__).parent / "scenes"


def ground(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "services.cli", "ground", *args], text=True,
                          capture_output=True, timeout=120)


def test_an_understood_instruction_exits_0_with_its_scopes():
    run = ground("--scene", "sorting-01", "--json", "Pick up the blue cube")
    assert run.returncode == 0, run.stderr
    assert [s["object"] for s in json.loads(run.stdout)["scopes"]] == ["cube_blue_1"]


def test_an_instruction_it_cannot_understand_exits_2_saying_why():
    run = ground("--scene", "sorting-01", "Pick up the yellow cube")
    assert run.returncode == 2
    assert "! I don't see a yellow cube" in run.stdout
    assert run.stderr.startswith("specrepair ground: not understood: I don't see a yellow cube")
    run = ground("--scene", "sorting-01", "--json", "qwx zzv")
    assert run.returncode == 2 and json.loads(run.stdout)["scopes"] == []
    assert len(run.stderr.strip().splitlines()) == 1


def test_a_phrase_to_ask_about_is_no_failure():
    run = ground("--scene", str(SCENES / "two-blue-sorting.json"), "Pick up the blue cube")
    assert run.returncode == 0, run.stderr
    assert run.stdout.startswith("? ambiguous 'the blue cube'")


def test_a_reader_that_stops_early_gets_no_traceback(tmp_path):
    # `specrepair ground --batch F | head -1`: the pipe closes while it still writes
    batch = tmp_path / "many.jsonl"
    batch.write_text('{"scene": "sorting-01", "text": "Pick up the blue cube"}\n' * 300)
    run = subprocess.Popen([sys.executable, "-m", "services.cli", "ground", "--batch", str(batch)],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert run.stdout.readline().startswith(b"# sorting-01")
    run.stdout.close()
    stderr = run.stderr.read().decode()
    assert run.wait(timeout=120) == 0
    assert "Traceback" not in stderr and "BrokenPipe" not in stderr
