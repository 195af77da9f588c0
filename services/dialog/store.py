"""The session store: every session's transcript, specs, which-questions, assumptions,
controllers and result in
SQLite, written as they happen (one transaction per record, WAL mode), so that a crash of the
dialog loses nothing that was already said or computed.

Default place: ``<state dir>/sessions.sqlite`` (``common.paths.state_dir``).
"""

from __future__ import annotations

import json
import sqlite3
import threading
import time
from pathlib import Path
from typing import Any

import msgspec

from common.paths import state_dir

SCHEMA = """
CREATE TABLE IF NOT EXISTS sessions (
    id TEXT PRIMARY KEY,
    started_at REAL NOT NULL,
    updated_at REAL NOT NULL,
    scene TEXT,
    instruction TEXT NOT NULL DEFAULT '',
    state TEXT NOT NULL DEFAULT 'new',
    verdict TEXT,
    executed INTEGER NOT NULL DEFAULT 0,
    task_complete INTEGER NOT NULL DEFAULT 0,
    result TEXT
);
CREATE TABLE IF NOT EXISTS lines (
    session_id TEXT NOT NULL REFERENCES sessions(id),
    seq INTEGER NOT NULL,
    at REAL NOT NULL,
    speaker TEXT NOT NULL,
    text TEXT NOT NULL,
    PRIMARY KEY (session_id, seq)
);
CREATE TABLE IF NOT EXISTS specs (
    session_id TEXT NOT NULL REFERENCES sessions(id),
    seq INTEGER NOT NULL,
    at REAL NOT NULL,
    reason TEXT NOT NULL,
    text TEXT NOT NULL,
    PRIMARY KEY (session_id, seq)
);
CREATE TABLE IF NOT EXISTS verdicts (
    session_id TEXT NOT NULL REFERENCES sessions(id),
    seq INTEGER NOT NULL,
    at REAL NOT NULL,
    stage TEXT NOT NULL,
    verdict TEXT NOT NULL,
    seconds REAL NOT NULL,
    PRIMARY KEY (session_id, seq)
);
CREATE TABLE IF NOT EXISTS assumptions (
    session_id TEXT NOT NULL REFERENCES sessions(id),
    seq INTEGER NOT NULL,
    at REAL NOT NULL,
    formula TEXT NOT NULL,
    literals TEXT NOT NULL,
    question TEXT NOT NULL,
    answer TEXT NOT NULL,
    PRIMARY KEY (session_id, seq)
);
-- One row per which-question (seq: its index in the session), updated when it is answered and
-- when the object it chose is known.
CREATE TABLE IF NOT EXISTS clarifications (
    session_id TEXT NOT NULL REFERENCES sessions(id),
    seq INTEGER NOT NULL,
    at REAL NOT NULL,
    reason TEXT NOT NULL,
    phrase TEXT NOT NULL,
    question TEXT NOT NULL,
    candidates TEXT NOT NULL,
    answer TEXT NOT NULL DEFAULT '',
    chosen TEXT,
    PRIMARY KEY (session_id, seq)
);
CREATE TABLE IF NOT EXISTS controllers (
    session_id TEXT NOT NULL REFERENCES sessions(id),
    seq INTEGER NOT NULL,
    at REAL NOT NULL,
    controller TEXT NOT NULL,
    PRIMARY KEY (session_id, seq)
);
"""


def default_path() -> Path:
    return state_dir() / "sessions.sqlite"


class StoreError(RuntimeError):
    """The store cannot be opened or read; the message names the file."""


class SessionStore:
    """One SQLite file; safe to use from several threads (one connection, one lock)."""

    def __init__(self, path: str | Path | None = None):
        self.path = Path(path) if path is not None else default_path()
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None,
                                       timeout=10.0)
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=NORMAL")
            self._db.executescript(SCHEMA)
            columns = {row[1] for row in self._db.execute("PRAGMA table_info(sessions)")}
            if "token_hash" not in columns:  # a store made before sessions had owners
                self._db.execute("ALTER TABLE sessions ADD COLUMN token_hash TEXT")
        except (OSError, sqlite3.Error) as exc:
            raise StoreError(f"cannot open the session store {self.path}: {exc}") from None
        self._lock = threading.Lock()

    def close(self) -> None:
        with self._lock:
            self._db.close()

    def __enter__(self) -> "SessionStore":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- writing ----------------------------------------------------------------------

    def _write(self, sql: str, args: tuple) -> None:
        with self._lock:
            self._db.execute(sql, args)

    def _next_seq(self, table: str, session_id: str) -> int:
        row = self._db.execute(f"SELECT COALESCE(MAX(seq), -1) + 1 FROM {table} "
                               f"WHERE session_id = ?", (session_id,)).fetchone()
        return int(row[0])

    def _append(self, table: str, session_id: str, columns: tuple[str, ...], values: tuple) -> None:
        now = time.time()
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                seq = self._next_seq(table, session_id)
                names = ", ".join(("session_id", "seq", "at", *columns))
                marks = ", ".join("?" * (3 + len(columns)))
                self._db.execute(f"INSERT INTO {table} ({names}) VALUES ({marks})",
                                 (session_id, seq, now, *values))
                self._db.execute("UPDATE sessions SET updated_at = ? WHERE id = ?",
                                 (now, session_id))
                self._db.execute("COMMIT")
            except BaseException:
                self._db.execute("ROLLBACK")
                raise

    def open_session(self, session_id: str, scene: str | None = None) -> None:
        """Create the session's row if it is new."""
        now = time.time()
        self._write("INSERT OR IGNORE INTO sessions (id, started_at, updated_at, scene) "
                    "VALUES (?, ?, ?, ?)", (session_id, now, now, scene))

    def set_owner(self, session_id: str, token_hash: str | None) -> None:
        """Record the hash of the token that owns the session (``services.dialog.ownership``);
        the token itself is never stored."""
        self.open_session(session_id)
        self._write("UPDATE sessions SET token_hash = ? WHERE id = ?", (token_hash, session_id))

    def owner(self, session_id: str) -> tuple[bool, str | None]:
        """Whether the session is stored, and the hash of the token that owns it."""
        with self._lock:
            row = self._db.execute("SELECT token_hash FROM sessions WHERE id = ?",
                                   (session_id,)).fetchone()
        return (False, None) if row is None else (True, row[0])

    def write(self, session_id: str, kind: str, data: dict[str, Any]) -> None:
        """Write one of the loop's records (``services.dialog.loop.Record``)."""
        if kind == "started":
            self.open_session(session_id, data.get("scene"))
            self._write("UPDATE sessions SET instruction = ?, scene = COALESCE(scene, ?), "
                        "updated_at = ? WHERE id = ?",
                        (data["instruction"], data.get("scene"), time.time(), session_id))
        elif kind == "line":
            self.open_session(session_id)
            self._append("lines", session_id, ("speaker", "text"),
                         (data["speaker"], data["text"]))
        elif kind == "spec":
            self._append("specs", session_id, ("reason", "text"), (data["reason"], data["text"]))
        elif kind == "verdict":
            self._append("verdicts", session_id, ("stage", "verdict", "seconds"),
                         (data["stage"], data["verdict"], float(data["seconds"])))
            self._write("UPDATE sessions SET verdict = ? WHERE id = ?",
                        (data["verdict"], session_id))
        elif kind == "assumption":
            self._append("assumptions", session_id,
                         ("formula", "literals", "question", "answer"),
                         (data["formula"], json.dumps(data["literals"], sort_keys=True),
                          data["question"], data["answer"]))
        elif kind == "clarification":
            self.open_session(session_id)
            now = time.time()
            self._write("INSERT INTO clarifications (session_id, seq, at, reason, phrase, "
                        "question, candidates, answer, chosen) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?) "
                        "ON CONFLICT (session_id, seq) DO UPDATE SET at = excluded.at, "
                        "answer = excluded.answer, chosen = excluded.chosen",
                        (session_id, int(data["index"]), now, data["reason"], data["phrase"],
                         data["question"], json.dumps(list(data["candidates"])),
                         data.get("answer", ""), data.get("chosen")))
        elif kind == "controller":
            self._append("controllers", session_id, ("controller",),
                         (json.dumps(data["controller"]),))
        elif kind == "state":
            self.open_session(session_id)
            self._write("UPDATE sessions SET state = ?, updated_at = ? WHERE id = ?",
                        (data["state"], time.time(), session_id))
        elif kind == "result":
            result = data["result"]
            self._write("UPDATE sessions SET result = ?, verdict = ?, executed = ?, "
                        "task_complete = ?, state = 'done', updated_at = ? WHERE id = ?",
                        (msgspec.json.encode(result).decode(), result.verdict,
                         int(result.executed), int(result.task_complete), time.time(),
                         session_id))
        else:
            raise ValueError(f"unknown record kind {kind!r}")

    # --- reading ----------------------------------------------------------------------

    def sessions(self, limit: int = 1000) -> list[dict[str, Any]]:
        """The sessions, newest first, with their outcome and counts."""
        with self._lock:
            rows = self._db.execute(
                "SELECT s.id, s.started_at, s.updated_at, s.scene, s.instruction, s.state, "
                "s.verdict, s.executed, s.task_complete, "
                "(SELECT COUNT(*) FROM assumptions a WHERE a.session_id = s.id "
                " AND a.answer != 'pending') "
                "FROM sessions s ORDER BY s.started_at DESC, s.id LIMIT ?", (limit,)).fetchall()
        return [{"id": r[0], "started_at": r[1], "updated_at": r[2], "scene": r[3],
                 "instruction": r[4], "state": r[5], "verdict": r[6], "executed": bool(r[7]),
                 "task_complete": bool(r[8]), "answers": r[9]} for r in rows]

    def session(self, session_id: str) -> dict[str, Any] | None:
        """Everything stored about one session, or None if there is no such session."""
        with self._lock:
            row = self._db.execute("SELECT id, started_at, updated_at, scene, instruction, "
                                   "state, verdict, executed, task_complete, result "
                                   "FROM sessions WHERE id = ?", (session_id,)).fetchone()
            if row is None:
                return None
            lines = self._db.execute("SELECT speaker, text FROM lines WHERE session_id = ? "
                                     "ORDER BY seq", (session_id,)).fetchall()
            specs = self._db.execute("SELECT reason, text FROM specs WHERE session_id = ? "
                                     "ORDER BY seq", (session_id,)).fetchall()
            verdicts = self._db.execute("SELECT stage, verdict, seconds FROM verdicts "
                                        "WHERE session_id = ? ORDER BY seq",
                                        (session_id,)).fetchall()
            which = self._db.execute("SELECT reason, phrase, question, candidates, answer, "
                                     "chosen FROM clarifications WHERE session_id = ? "
                                     "ORDER BY seq", (session_id,)).fetchall()
            asked = self._db.execute("SELECT formula, literals, question, answer FROM "
                                     "assumptions WHERE session_id = ? ORDER BY seq",
                                     (session_id,)).fetchall()
            controllers = self._db.execute("SELECT controller FROM controllers WHERE "
                                           "session_id = ? ORDER BY seq",
                                           (session_id,)).fetchall()
        return {
            "id": row[0], "started_at": row[1], "updated_at": row[2], "scene": row[3],
            "instruction": row[4], "state": row[5], "verdict": row[6],
            "executed": bool(row[7]), "task_complete": bool(row[8]),
            "transcript": [{"speaker": s, "text": t} for s, t in lines],
            "specs": [{"reason": r, "text": t} for r, t in specs],
            "verdicts": [{"stage": s, "verdict": v, "seconds": x} for s, v, x in verdicts],
            "clarifications": [{"reason": r, "phrase": p, "question": q,
                                "candidates": json.loads(c), "answer": a, "chosen": x}
                               for r, p, q, c, a, x in which],
            "assumptions": [{"formula": f, "literals": json.loads(lit), "question": q,
                             "answer": a} for f, lit, q, a in asked],
            "controllers": [json.loads(c) for (c,) in controllers],
            "result": json.loads(row[9]) if row[9] else None,
        }
