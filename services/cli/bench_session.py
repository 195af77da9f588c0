"""``specrepair bench session``: how long the robot takes to answer, over the whole stack, in
milliseconds with speech excluded (the dialog runs with SPECREPAIR_DIALOG_SPEECH=0):

- from the instruction to the first question (perceive, ground, synthesize twice, mine);
- from the answer to what comes next (re-synthesize; here the controller, as ``done`` with
  execution off).

The paper's sorting case on ``sorting-01`` ("Pick up the blue cube with your right hand"),
scene loaded once beforehand. Goals: 300 ms and 150 ms; the ratio is measured / goal.
"""

from __future__ import annotations

import contextlib
import os
import statistics
import tempfile
import time
from collections.abc import Callable, Iterator

from common.client import BusClient
from common.config import client_config
from common.conversation import Conversation, Finished, NoAnswer, Question, Said, Session

GOAL_FIRST_QUESTION_MS = 300.0
GOAL_NEXT_STEP_MS = 150.0
SCENE = "sorting-01"
INSTRUCTION = "Pick up the blue cube with your right hand"
ROUNDS = 7


class BenchUnavailable(RuntimeError):
    pass


def run_bench(out: Callable[[str], None] = print, *, endpoint: str | None = None,
              rounds: int = ROUNDS) -> dict:
    """Measure both latencies on a local stack (or the stack at ``endpoint``)."""
    try:
        with _bus(endpoint) as client:
            # One conversation: its first session loads the scene and warms every cache; the
            # others go on in the world as it is.
            with Conversation(client, scene=SCENE, execute=False, prefix="bench") as talk:
                _session(talk, timeout=120.0)
                first, after = [], []
                for _ in range(rounds):
                    ask_ms, next_ms = _session(talk, timeout=60.0)
                    first.append(ask_ms)
                    after.append(next_ms)
    except BenchUnavailable as exc:
        out(f"session: not available ({exc})")
        return {"available": False, "reason": str(exc)}
    result = {
        "available": True, "rounds": rounds, "scene": SCENE, "instruction": INSTRUCTION,
        "first_question_ms": round(statistics.median(first), 1),
        "first_question_max_ms": round(max(first), 1),
        "first_question_goal_ms": GOAL_FIRST_QUESTION_MS,
        "first_question_ratio": round(statistics.median(first) / GOAL_FIRST_QUESTION_MS, 3),
        "next_step_ms": round(statistics.median(after), 1),
        "next_step_max_ms": round(max(after), 1),
        "next_step_goal_ms": GOAL_NEXT_STEP_MS,
        "next_step_ratio": round(statistics.median(after) / GOAL_NEXT_STEP_MS, 3),
    }
    out(f"instruction -> first question: {result['first_question_ms']} ms median "
        f"(goal {GOAL_FIRST_QUESTION_MS:g}, ratio {result['first_question_ratio']})")
    out(f"answer -> controller: {result['next_step_ms']} ms median "
        f"(goal {GOAL_NEXT_STEP_MS:g}, ratio {result['next_step_ratio']})")
    return result


def _session(talk: Conversation, *, timeout: float) -> tuple[float, float]:
    """One session: milliseconds to the first question, and from "yes" to the end."""
    with talk.open(wait_s=30.0) as session:
        start = time.perf_counter()
        session.answer(INSTRUCTION)
        event = _until(session, timeout)
        if not isinstance(event, Question):
            raise BenchUnavailable(f"the session asked nothing: {event.text}")
        asked = time.perf_counter()
        session.answer("yes")
        answered = time.perf_counter()
        _until(session, timeout)
        finished = time.perf_counter()
        return (asked - start) * 1000.0, (finished - answered) * 1000.0


def _until(session: Session, timeout: float) -> Question | Finished:
    """The session's next question, or its end."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            event = session.next_event(max(0.01, deadline - time.monotonic()))
        except NoAnswer:
            raise BenchUnavailable(f"no answer from the dialog within {timeout:g} s") from None
        if isinstance(event, Said) and event.kind == "error" and "not implemented" in event.text:
            raise BenchUnavailable(event.text)
        if not isinstance(event, Said):
            return event


@contextlib.contextmanager
def _bus(endpoint: str | None) -> Iterator[BusClient]:
    """A client of the stack at ``endpoint``, or of a local stack of its own (speech off, in a
    home of its own) started for the duration."""
    if endpoint is not None:
        with BusClient(client_config([endpoint], identity="cli")) as client:
            yield client
        return
    from common.stack import StackError, local_stack

    with tempfile.TemporaryDirectory(prefix="specrepair-bench-") as home, \
            contextlib.ExitStack() as resources:
        environ = dict(os.environ, SPECREPAIR_HOME=home, SPECREPAIR_DIALOG_SPEECH="0")
        try:
            stack = resources.enter_context(local_stack(environ=environ))
        except StackError as exc:
            raise BenchUnavailable(f"cannot start a local stack: {exc}") from None
        yield resources.enter_context(stack.client())
