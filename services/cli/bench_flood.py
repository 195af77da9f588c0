"""``specrepair bench flood``: what one client's flood costs the next person, over the whole
stack (speech off). An honest session's time from instruction to first question is measured
alone, then right after one client published ``FLOOD`` instructions with fresh session ids and
tokens as fast as it can (about 0.1 s here), ``ROUNDS`` times in turn (medians); goal: at most 3
times the time alone. Also
counted: the flood's sessions the dialog took on, and those it turned away as busy.
"""

from __future__ import annotations

import queue
import statistics
import time
from collections.abc import Callable

from common import keys
from common.client import BusClient
from common.conversation import (Conversation, DialogClient, new_session_id,
                                 new_session_token)
from common.messages import Say, Utterance
from services.cli.bench_session import (INSTRUCTION, SCENE, BenchUnavailable, _bus, _session)

FLOOD = 500
GOAL_RATIO = 3.0
ROUNDS = 5


def run_bench(out: Callable[[str], None] = print, *, endpoint: str | None = None,
              flood: int = FLOOD, rounds: int = ROUNDS) -> dict:
    try:
        # the flood comes from a client of its own, as from another program: the next person
        # is someone else
        with _bus(endpoint) as client, BusClient(client._config) as flooder:
            # one conversation: its first session loads the scene and warms every cache
            talk = Conversation(client, scene=SCENE, execute=False, prefix="bench")
            _session(talk, timeout=120.0)
            says: queue.SimpleQueue = queue.SimpleQueue()
            flooded_ids: set[str] = set()
            subscriber = flooder.subscribe(keys.SESSION_SAY, lambda say: says.put(say)
                                           if say.session_id in flooded_ids else None)
            with DialogClient(flooder, new_session_id("bench")) as probe:
                probe.wait_for_dialog(timeout=30.0)
            publish = flooder.publisher(keys.UTTERANCE)
            alone, after, sent = [], [], []
            for _ in range(rounds):  # alone and after a flood in turn: the load drifts alike
                alone.append(_session(talk, timeout=60.0)[0])
                started = time.perf_counter()
                for _ in range(flood):
                    session_id = new_session_id("flood")
                    flooded_ids.add(session_id)
                    publish(Utterance(session_id=session_id, text=INSTRUCTION, execute=False,
                                      token=new_session_token()))
                sent.append(time.perf_counter() - started)
                after.append(_session(talk, timeout=600.0)[0])
                time.sleep(1.0)  # the flood's own sessions ask their question and wait
            first_words = _first_words(says)
            subscriber.undeclare()
    except BenchUnavailable as exc:
        out(f"flood: not available ({exc})")
        return {"available": False, "reason": str(exc)}
    after_ms, sent_s = statistics.median(after), statistics.median(sent)
    normal_ms = statistics.median(alone)
    result = {
        "available": True, "flood": flood, "rounds": rounds, "flood_sent_s": round(sent_s, 3),
        "first_question_alone_ms": round(normal_ms, 1),
        "first_question_after_flood_ms": round(after_ms, 1),
        "ratio": round(after_ms / normal_ms, 2), "goal_ratio": GOAL_RATIO,
        "flood_taken_on": sum(1 for kind in first_words.values() if kind != "busy"),
        "flood_turned_away": sum(1 for kind in first_words.values() if kind == "busy"),
    }
    out(f"{rounds} floods of {flood}, each sent in {sent_s:.2f} s (median); the next person's "
        f"first question: {after_ms:.0f} ms against {normal_ms:.0f} ms alone (medians) ({result['ratio']}x, goal "
        f"{GOAL_RATIO:g}x); the flood's sessions taken on {result['flood_taken_on']}, turned "
        f"away as busy {result['flood_turned_away']}")
    return result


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
            first[say.session_id] = "busy" if say.retry_after_s is not None else say.kind
