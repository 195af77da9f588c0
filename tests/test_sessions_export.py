"""``specrepair sessions --export FILE.csv|.jsonl``: one row per session of the dialog's store,
read back the way a lab would (csv, json), hostile text kept as text."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import pytest

from common.messages import PromptRecord, SessionResult, TranscriptLine
from common.spec import Assumption
from services.dialog.store import SessionStore

FORMULA = '=HYPERLINK("http://x","click")'


def _store(path):
    with SessionStore(path) as store:
        store.write("web-a", "started", {"instruction": "put the red cube in the left bin",
                                         "scene": "sorting-02"})
        store.write("web-a", "clarification", {
            "index": 0, "reason": "ambiguous", "phrase": "the red cube",
            "question": "Which red cube do you mean?", "candidates": ["cube_red_1"],
            "answer": "the one on your left", "chosen": "cube_red_1"})
        store.write("web-a", "assumption", {"formula": "[]<>(observed_cube_red)",
                                            "literals": {"observed_cube_red": True},
                                            "question": "Will the red cube remain within reach?",
                                            "answer": "yes"})
        assumption = Assumption(formula="[]<>(observed_cube_red)",
                                literals={"observed_cube_red": True})
        store.write("web-a", "result", {"result": SessionResult(
            session_id="web-a", verdict="realizable", executed=True, task_complete=True,
            run_id="web-a-1", transcript=[TranscriptLine(speaker="user", text="put it")],
            prompts=[PromptRecord(text="Will the red cube remain within reach?",
                                  assumption=assumption, answer="yes")])})
        store.write("cli-b", "started", {"instruction": FORMULA, "scene": None})


def _export(store, target):
    return subprocess.run([sys.executable, "-m", "services.cli", "sessions", "--store",
                           str(store), "--export", str(target)],
                          capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize("suffix", [".csv", ".jsonl"])
def test_every_session_is_a_row_with_its_questions_answers_outcome_times_and_run(tmp_path,
                                                                                suffix):
    store = tmp_path / "sessions.sqlite"
    _store(store)
    target = tmp_path / f"study{suffix}"
    done = _export(store, target)
    assert done.returncode == 0 and "wrote 2 sessions" in done.stdout, done.stderr
    if suffix == ".csv":
        rows = list(csv.DictReader(target.open(newline="")))
        for row in rows:
            row["questions"], row["answers"] = (json.loads(row["questions"]),
                                                json.loads(row["answers"]))
    else:
        rows = [json.loads(line) for line in target.read_text().splitlines()]
    first, second = rows  # oldest first
    assert first["session_id"] == "web-a" and first["scene"] == "sorting-02"
    assert first["questions"] == ["Which red cube do you mean?",
                                  "Will the red cube remain within reach?"]
    assert first["answers"] == ["the one on your left", "yes"]
    assert first["outcome"] == "done" and str(first["status"]) == "0"
    assert first["run_id"] == "web-a-1" and first["started_at"].endswith("+00:00")
    assert float(first["seconds"]) >= 0
    assert second["outcome"] == "in progress" and second["run_id"] == ""
    # a formula stays text: a spreadsheet sees a leading quote, JSON the words as they were
    assert second["instruction"] == ("'" + FORMULA if suffix == ".csv" else FORMULA)


def test_an_export_to_another_kind_of_file_is_refused_in_one_line(tmp_path):
    done = _export(tmp_path / "none.sqlite", tmp_path / "study.xlsx")
    assert done.returncode == 2 and done.stderr.count("\n") == 1
    assert "must end in .csv or .jsonl" in done.stderr
    assert not (tmp_path / "study.xlsx").exists()
