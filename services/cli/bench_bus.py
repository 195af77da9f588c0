"""``specrepair bench bus``: what the service runner adds to a raw Zenoh round trip.

On one router, in one run: a raw queryable that answers a query with a fixed payload from its
Zenoh callback, and the project's ``Service`` answering a ground-sized request through its worker
thread, codec and ``reply``. Both serve from one server process of their own, as a deployed
service would, so that the client's work does not compete with theirs for the GIL. The client sends the same ground-sized payload to both, alternating
in rounds so that drift of the machine hits both alike, and reports medians and the ratio.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import threading
import time
from collections.abc import Callable

import zenoh

from common import keys, messages as m
from common.client import BusClient
from common.codec import reply_codec, request_codec
from common.config import client_config, router_config
from common.runner import Service
from common.scenes import load_scene
from common.stack import free_endpoint, wait_until

RAW_KEY = "specrepair/bench/raw"
GOAL_RATIO = 1.20


def _ground_sized() -> tuple[m.GroundRequest, m.GroundReply]:
    world = load_scene("sorting-04")
    request = m.GroundRequest(text="Pick up the remaining red cube and drop it in the left bin, "
                                   "then put the blue block in the box on your right.", world=world)
    return request, m.GroundReply(task=world.task, problems=[request.text])


def _time_pairs(first: Callable[[], None], second: Callable[[], None],
                count: int) -> tuple[list[float], list[float]]:
    """Round trips of ``first`` and ``second``, called alternately ``count`` times each."""
    times_first, times_second = [], []
    for _ in range(count):
        for call, samples in ((first, times_first), (second, times_second)):
            start = time.perf_counter()
            call()
            samples.append(time.perf_counter() - start)
    return times_first, times_second


def serve(endpoint: str) -> None:
    """The server side: the raw queryable and the runner's service, until stdin closes."""
    request, reply = _ground_sized()
    reply_bytes = reply_codec(keys.GROUND).encode(reply)
    service = Service("grounder")

    @service.queryable(keys.GROUND)
    def ground(_: m.GroundRequest) -> m.GroundReply:
        return reply

    def raw_answer(query: zenoh.Query) -> None:
        with query:
            query.reply(query.key_expr, reply_bytes)

    with zenoh.open(client_config([endpoint])) as raw_session, \
            raw_session.declare_queryable(RAW_KEY, raw_answer):
        server = threading.Thread(target=service.serve, args=(client_config([endpoint]),),
                                  daemon=True)
        server.start()
        sys.stdin.read()  # the benchmark closes our stdin when it is done
        service.stop()
        server.join(timeout=10)


def run_bench(rounds: int = 10, per_round: int = 200, warmup_s: float = 1.0,
              out: Callable[[str], None] = print) -> dict:
    """Median round trips (ms) of raw Zenoh and of the runner, and their ratio."""
    request, _ = _ground_sized()
    payload = request_codec(keys.GROUND).encode(request)
    endpoint = free_endpoint()
    with zenoh.open(router_config([endpoint])), \
            subprocess.Popen([sys.executable, "-m", "services.cli.bench_bus", endpoint],
                             stdin=subprocess.PIPE) as server, \
            BusClient(client_config([endpoint])) as client:
        try:
            wait_until(lambda: "grounder" in client.alive(timeout=0.5), 30,
                       "the benchmark's server process")

            def raw() -> None:
                replies = list(client.session.get(RAW_KEY, payload=payload, timeout=5))
                if not replies or replies[0].ok is None:
                    raise RuntimeError("the raw queryable did not answer")

            def runner() -> None:
                client.request(keys.GROUND, request, timeout=5)

            warmup_end = time.monotonic() + warmup_s
            while time.monotonic() < warmup_end:
                _time_pairs(raw, runner, 20)
            raw_samples, runner_samples, round_ratios = [], [], []
            for index in range(rounds):
                raw_round, runner_round = _time_pairs(raw, runner, per_round)
                raw_samples += raw_round
                runner_samples += runner_round
                raw_median, runner_median = statistics.median(raw_round), statistics.median(runner_round)
                round_ratios.append(runner_median / raw_median)
                out(f"  round {index + 1}/{rounds}: raw {raw_median * 1e3:.3f} ms, "
                    f"runner {runner_median * 1e3:.3f} ms ({round_ratios[-1]:.2f}x)")
        finally:
            server.stdin.close()
            server.wait(timeout=20)
    raw_ms = statistics.median(raw_samples) * 1e3
    runner_ms = statistics.median(runner_samples) * 1e3
    result = {"payload_bytes": len(payload), "raw_median_ms": round(raw_ms, 4),
              "runner_median_ms": round(runner_ms, 4), "ratio": round(runner_ms / raw_ms, 3),
              "round_ratios": [min(round_ratios), max(round_ratios)],
              "goal_ratio": GOAL_RATIO, "samples": len(raw_samples)}
    out(f"bus: raw get {raw_ms:.3f} ms, runner {runner_ms:.3f} ms, ratio {result['ratio']:.2f} "
        f"(rounds {min(round_ratios):.2f}-{max(round_ratios):.2f}; goal <= {GOAL_RATIO}), "
        f"{len(payload)}-byte request")
    return result


if __name__ == "__main__":
    serve(sys.argv[1])
