"""``specrepair bench load --users N --cells M [--sweep] [--no-execute] [--json]``: N scripted
people against a local stack of M cells (speech off). Each person is a client of their own (a
sender of their own, as another program or another tab would be) with a built-in scene that has
one blue cube, "Pick up the blue cube with your right hand", and "yes" to every question;
they arrive over ``SPREAD_S`` seconds. Counted: completed (the task done; with ``--no-execute``
a plan found), failed, and crossed (a result that is not the person's own: another session id,
another scene, or a final world of another scene; must be 0); the time to the first question
measured from the instruction, or from "it's your turn" for one who waited (queue time not
counted), p50 / p95; the wait in line p50 / p95 and how many were told their place; sessions
per minute. ``--sweep`` does it for M = 1, 2, 3 and prints how throughput grows with cells.
"""

from __future__ import annotations

import contextlib
import os
import statistics
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

from common.conversation import Conversation, Finished, NoAnswer, Question, Waiting

SCENES = ("sorting-01", "sorting-02", "sorting-05", "sorting-06", "sorting-07")
INSTRUCTION = "Pick up the blue cube with your right hand"
SPREAD_S = 3.0
SESSION_S = 600.0  # one person's whole wait, at most
GOAL_P95_S = 1.5


@dataclass
class Person:
    index: int
    scene: str
    completed: bool = False
    crossed: str = ""
    failure: str = ""
    told: list[int] = field(default_factory=list)  # places told, in order
    waited_s: float | None = None                  # instruction -> "your turn"
    first_question_s: float | None = None          # instruction (or turn) -> first question
    cell: str | None = None


def run_bench(out: Callable[[str], None] = print, *, users: int = 12, cells: int = 2,
              execute: bool = True, sweep: bool = False) -> dict:
    if users < 1 or not 1 <= cells <= 8:
        raise ValueError("bench load needs at least 1 user and 1 to 8 cells")
    runs = [_run(users, m, execute, out) for m in ((1, 2, 3) if sweep else (cells,))]
    result = runs[-1] if not sweep else {"sweep": runs, "users": users}
    if sweep:
        out(f"{'cells':>5} {'completed':>9} {'crossed':>7} {'first q p95':>11} "
            f"{'wait p95':>8} {'sessions/min':>12}")
        for run in runs:
            out(f"{run['cells']:>5} {run['completed']:>6}/{users:<2} {run['crossed']:>7} "
                f"{run['first_question_p95_s']:>10.2f}s {run['queue_wait_p95_s']:>7.1f}s "
                f"{run['sessions_per_min']:>12.1f}")
    return result


def _run(users: int, cells: int, execute: bool, out: Callable[[str], None]) -> dict:
    people = [Person(i, SCENES[i % len(SCENES)]) for i in range(users)]
    with _stack(cells) as stack:
        started = time.monotonic()
        threads = [threading.Thread(target=_person, args=(stack, p, started, users, execute),
                                    daemon=True) for p in people]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join(SESSION_S + 60.0)
        wall = time.monotonic() - started
    firsts = [p.first_question_s for p in people if p.first_question_s is not None]
    waits = [p.waited_s for p in people if p.waited_s is not None]
    completed = sum(p.completed for p in people)
    result = {
        "users": users, "cells": cells, "execute": execute, "completed": completed,
        "failed": users - completed, "crossed": sum(bool(p.crossed) for p in people),
        "first_question_p50_s": round(_pct(firsts, 50), 3),
        "first_question_p95_s": round(_pct(firsts, 95), 3),
        "first_question_goal_p95_s": GOAL_P95_S,
        "waited": len(waits), "told_their_place": sum(bool(p.told) for p in people),
        "queue_wait_p50_s": round(_pct(waits, 50), 2),
        "queue_wait_p95_s": round(_pct(waits, 95), 2),
        "wall_s": round(wall, 1), "sessions_per_min": round(completed / wall * 60.0, 1),
        "cells_used": sorted({p.cell for p in people if p.cell}),
        "failures": [f"user {p.index}: {p.failure or p.crossed}" for p in people
                     if p.failure or p.crossed][:20],
    }
    out(f"{users} users on {cells} cell(s){'' if execute else ' (no execution)'}: completed "
        f"{completed}/{users}, crossed {result['crossed']}; first question p50 "
        f"{result['first_question_p50_s']:.2f} s, p95 {result['first_question_p95_s']:.2f} s "
        f"(goal {GOAL_P95_S:g} s); waited in line {len(waits)}, told their place "
        f"{result['told_their_place']}, wait p50 {result['queue_wait_p50_s']:.1f} s, p95 "
        f"{result['queue_wait_p95_s']:.1f} s; {result['sessions_per_min']} sessions/min "
        f"({result['wall_s']} s)")
    for line in result["failures"]:
        out(f"  {line}")
    return result


def _person(stack, person: Person, started: float, users: int, execute: bool) -> None:
    time.sleep(max(0.0, started + SPREAD_S * person.index / users - time.monotonic()))
    try:
        with stack.client() as client, Conversation(
                client, scene=person.scene, execute=execute, prefix="load") as talk:
            asked = time.monotonic()
            session = talk.instruct(INSTRUCTION, wait_s=30.0)
            deadline = asked + SESSION_S
            for event in session.events(SESSION_S):
                now = time.monotonic()
                if isinstance(event, Waiting):
                    person.told.append(event.place)
                elif event.text == "The robot is free now; it's your turn.":
                    person.waited_s, asked = now - asked, now
                elif isinstance(event, Question):
                    if person.first_question_s is None:
                        person.first_question_s = now - asked
                    session.answer("the one on your left" if event.clarification else "yes")
                if now > deadline:
                    raise NoAnswer("out of time")
            result = session.result
    except Exception as exc:  # one person's failure is counted, not the end of the bench
        person.failure = f"{type(exc).__name__}: {exc}"[:300]
        return
    if result is None:
        person.failure = "no result"
        return
    person.cell = result.cell
    if result.session_id != session.link.session_id:
        person.crossed = f"the result of session {result.session_id}"
    elif result.scene != person.scene:
        person.crossed = f"ran in {result.scene}, asked for {person.scene}"
    elif result.final_world is not None and result.final_world.name != person.scene:
        person.crossed = f"ended in the world of {result.final_world.name}"
    person.completed = not person.crossed and (
        result.task_complete if execute else result.verdict == "realizable")
    if not person.completed and not person.crossed:
        person.failure = isinstance(event, Finished) and event.text or "not completed"


def _pct(values: list[float], q: int) -> float:
    if not values:
        return 0.0
    if len(values) == 1:
        return values[0]
    return statistics.quantiles(values, n=100, method="inclusive")[q - 1]


@contextlib.contextmanager
def _stack(cells: int) -> Iterator:
    """A local stack of ``cells`` cells of its own (speech off, in a home of its own)."""
    from common.stack import local_stack

    with tempfile.TemporaryDirectory(prefix="specrepair-bench-load-") as home:
        environ = dict(os.environ, SPECREPAIR_HOME=home, SPECREPAIR_DIALOG_SPEECH="0")
        with local_stack(environ=environ, cells=cells, timeout_s=180.0) as stack:
            yield stack



