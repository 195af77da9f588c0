"""Sessions as rows for a study: one row per session, the same fields in CSV and in JSON Lines
(``specrepair sessions --export FILE.csv|.jsonl``), so that a lab reads them with pandas.

A row: ``session_id``, ``scene``, ``instruction``, ``questions`` and ``answers`` (every question
the robot asked, which-questions first, in order, and the answer each got), ``n_questions``,
``verdict``, ``executed``, ``task_complete``, ``outcome`` (``done``, ``not understood``,
``called off``, ``stopped``, ``impossible``, ``failed``, ``in progress``), ``status`` (the exit status the
session ended with, as every command gives it; empty while it has not ended), ``started_at``
and ``ended_at`` (UTC, ISO 8601), ``seconds``, ``run_id``. In CSV the lists are JSON arrays,
and a text cell that a spreadsheet would take for a formula (``=``, ``+``, ``-``, ``@`` first)
is written with a ``'`` before it.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Iterable, Mapping
from datetime import datetime, timezone
from typing import Any

import msgspec

from common.conversation import outcome
from common.messages import SessionResult

FIELDS = ("session_id", "scene", "instruction", "questions", "answers", "n_questions",
          "verdict", "executed", "task_complete", "outcome", "status", "started_at",
          "ended_at", "seconds", "run_id")
FORMATS = (".csv", ".jsonl")
_FORMULA_START = ("=", "+", "-", "@", "\t", "\r")


def _when(seconds: float | None) -> str:
    if seconds is None:
        return ""
    return datetime.fromtimestamp(seconds, timezone.utc).isoformat(timespec="seconds")


def _outcome(result: SessionResult | None) -> tuple[str, int | None]:
    """In words and as an exit status; a plan found and not run counts as done (the
    store does not say whether the session was to run it)."""
    if result is None:
        return "in progress", None
    ended = outcome(result, execute=result.executed)
    if result.problems:
        word = "not understood"
    elif result.cancelled:
        word = "called off"
    elif result.stopped:
        word = "stopped"
    elif ended.status == 0:
        word = "done"
    elif ended.status == 2:
        word = "impossible"
    else:
        word = "failed"
    return word, ended.status


def row_of(stored: Mapping[str, Any]) -> dict[str, Any]:
    """The row of one session as the dialog's store gives it (``SessionStore.session``)."""
    result = None
    if stored.get("result"):
        try:
            result = msgspec.convert(stored["result"], SessionResult)
        except msgspec.ValidationError:
            result = None
    asked = [(c["question"], c["answer"]) for c in stored.get("clarifications", [])]
    asked += [(a["question"], a["answer"]) for a in stored.get("assumptions", [])]
    word, status = _outcome(result)
    started, ended = stored.get("started_at"), stored.get("updated_at")
    return {"session_id": stored["id"], "scene": stored.get("scene") or "",
            "instruction": stored.get("instruction") or "",
            "questions": [q for q, _ in asked], "answers": [a for _, a in asked],
            "n_questions": len(asked), "verdict": stored.get("verdict") or "",
            "executed": bool(stored.get("executed")),
            "task_complete": bool(stored.get("task_complete")),
            "outcome": word, "status": status, "started_at": _when(started),
            "ended_at": _when(ended) if result is not None else "",
            "seconds": round(ended - started, 3) if result is not None and started else None,
            "run_id": (result.run_id if result is not None else None) or ""}


def _cell(value: Any) -> str:
    if isinstance(value, list):
        return json.dumps(value, ensure_ascii=False)
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    text = str(value)
    return "'" + text if isinstance(value, str) and text.startswith(_FORMULA_START) else text


def write_rows(rows: Iterable[Mapping[str, Any]], suffix: str) -> str:
    """The rows as the text of a ``suffix`` file (``.csv`` or ``.jsonl``)."""
    if suffix == ".jsonl":
        return "".join(json.dumps({f: row[f] for f in FIELDS}, ensure_ascii=False) + "\n"
                       for row in rows)
    if suffix != ".csv":
        raise ValueError(f"an export is {' or '.join(FORMATS)}, not {suffix!r}")
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(FIELDS)
    for row in rows:
        writer.writerow([_cell(row[f]) for f in FIELDS])
    return out.getvalue()
