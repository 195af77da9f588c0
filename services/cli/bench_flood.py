"""``specrepair bench flood``: what one client's flood costs the next person, over the whole
stack (speech off). An honest session's time from instruction to first question is measured
alone, then right after one client published ``FLOOD`` instructions with fresh session ids and
tokens as fast as it can (about 0.1 s here) the time to the honest person's first word back:
on one robot the flood's first conversation has it (first come, first served) and the person
is told their place in line; with a robot free, the first question. ``ROUNDS`` times in turn
(medians); goal: at most 3 times the first question alone. After each round the flood's
conversation that had the robot ends, and the honest one is served and finishes. Also
counted: the flood's sessions that had the robot, and those told they were turned away.
"""

from __future__ import annotations

import queue
import statistics
import time
from collections.abc import Callable

from common import keys
from common.client import BusClient
from common.conversation import (Conversation, DialogClient, Question, Waiting,
                                 new_session_id, new_session_token)
from common.messages import Say, Utterance
from services.cli.bench_session import (INSTRUCTION, SCENE, BenchUnavailable, _bus, _session,
                                        _until)

FLOOD = 500
GOAL_RATIO = 3.0
ROUNDS = 5


def run_bench(out: Callable[[str], None] = print, *, endpoint: str | None = None,
              flood: int = FLOOD, rounds: int = ROUNDS) -> dict:
    try:
        # the flood comes from a client of its own, as from another program: the next person
        # is someone else
        with _bus(endpoint) as client, BusClient(client._config) as flooder:
            # one conversation first: it loads the scene and warms every cache
            with Conversation(client, scene=SCENE, execute=False, prefix="bench") as warm:
                _session(warm, timeout=120.0)
            says: queue.SimpleQueue = queue.SimpleQueue()
            tokens: dict[str, str] = {}
            subscriber = flooder.subscribe(keys.SESSION_SAY, lambda say: says.put(say)
                                           if say.session_id in tokens else None)
            with DialogClient(flooder, new_session_id("bench")) as probe:
                probe.wait_for_dialog(timeout=30.0)
            publish = flooder.publisher(keys.UTTERANCE)
            alone, after, sent, placed, first_words = [], [], [], [], {}
            for _ in range(rounds):  # alone and after a flood in turn: the load drifts alike
                with Conversation(client, scene=SCENE, execute=False, prefix="bench") as talk:
                    alone.append(_session(talk, timeout=60.0)[0])
                started = time.perf_counter()
                for _ in range(flood):
                    session_id = new_session_id("flood")
                    tokens[session_id] = new_session_token()
                    publish(Utterance(session_id=session_id, text=INSTRUCTION, execute=False,
                                      token=tokens[session_id]))
                sent.append(time.perf_counter() - started)
                with Conversation(client, scene=SCENE, execute=False, prefix="bench") as talk:
                    ms, waited = _told_or_asked(talk, lambda: _let_go_of_the_flood(
                        publish, says, tokens, first_words))
                after.append(ms)
                placed.append(waited)
                _let_go_of_the_flood(publish, says, tokens, first_words)
            subscriber.undeclare()
    except BenchUnavailable as exc:
        out(f"flood: not available ({exc})")
        return {"available": False, "reason": str(exc)}
    after_ms, sent_s = statistics.median(after), statistics.median(sent)
    normal_ms = statistics.median(alone)
    result = {
        "available": True, "flood": flood, "rounds": rounds, "flood_sent_s": round(sent_s, 3),
        "first_question_alone_ms": round(normal_ms, 1),
        # on one robot the flood's first conversation has it: the next person is told their
        # place in line (and served when it lets go); with a robot free, their first question
        "told_place_or_asked_after_flood_ms": round(after_ms, 1),
        "told_place_rounds": sum(placed),
        "ratio": round(after_ms / normal_ms, 2), "goal_ratio": GOAL_RATIO,
        "flood_taken_on": sum(1 for kind in first_words.values() if kind != "busy"),
        "flood_turned_away": sum(1 for kind in first_words.values() if kind == "busy"),
    }
    out(f"{rounds} floods of {flood}, each sent in {sent_s:.2f} s (median); the next person "
        f"told their place or asked (told {sum(placed)} of {rounds} times): {after_ms:.0f} ms "
        f"against the first question alone {normal_ms:.0f} ms (medians) ({result['ratio']}x, "
        f"goal {GOAL_RATIO:g}x); the flood's sessions that had the robot "
        f"{result['flood_taken_on']}, told they were turned away {result['flood_turned_away']}")
    return result


def _told_or_asked(talk: Conversation, let_go: Callable[[], None]) -> tuple[float, bool]:
    """Milliseconds from the instruction to the person's first word back (their place in line,
    or the first question), and whether it was their place; then, once ``let_go`` has freed
    the robot, the session served and answered to its end."""
    started = time.perf_counter()
    session = talk.instruct(INSTRUCTION, wait_s=30.0)
    event = session.next_event(60.0)
    ms = (time.perf_counter() - started) * 1000.0
    waited = isinstance(event, Waiting)
    if waited:
        let_go()
        event = _until(session, 60.0)
    if isinstance(event, Question):
        session.answer("yes")
        _until(session, 60.0)
    return ms, waited


def _let_go_of_the_flood(publish: Callable, says: queue.SimpleQueue, tokens: dict[str, str],
                         first_words: dict[str, str]) -> None:
    """The flood's sessions that have the robot (or wait for it) end their conversations."""
    time.sleep(0.5)  # the flood's own first session asks its question
    first_words.update(_first_words(says))
    for session_id, kind in first_words.items():
        token = tokens.pop(session_id, None)
        if kind in ("prompt", "waiting") and token is not None:
            publish(Utterance(session_id=session_id, ends=True, token=token))
    for session_id in [s for s in tokens if s not in first_words]:
        tokens.pop(session_id)


def _first_words(says: queue.SimpleQueue) -> dict[str, str]:
    """For each flooded session that heard anything: ``busy`` if it was turned away, else the
    kind of the first thing it heard."""
    first: dict[str, str] = {}
    while True:
        try:
            say: Say = says.get_nowait()
        except queue.Empty:
            return first
        if say.session_id not in first:
            first[say.session_id] = ("busy" if say.retry_after_s is not None or say.kind
                                     == "error" else "waiting" if say.place else say.kind)
