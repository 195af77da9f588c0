"""Several synth workers: the dialog spreads its queries over the live ones (least in flight
first), and a worker killed in the middle of a query has it answered by another, the dialog
saying so in its log. Worker processes of their own, killed with SIGKILL."""

from __future__ import annotations

import json
import logging
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import zenoh

from common.client import BusClient
from common.config import client_config, router_config
from common.conversation import Conversation, Question
from common.stack import free_endpoint
from services.dialog.service import build
from services.dialog.tests.test_loop import sorting_case
from services.dialog.tests.test_service import fake_services
from services.dialog.workers import NOBODY, Workers
from tests.conftest import RunningService
from tests.waiting import wait_for

ROOT = Path(__file__).resolve().parent.parent
INSTRUCTION = "Pick up the blue block with your right hand"


def test_the_least_busy_live_worker_goes_first_and_equal_ones_take_turns():
    workers = Workers()
    assert not workers.known("synth") and workers.pick("synth") is NOBODY
    for worker in ("w1", "w2", "b-w1"):
        workers.seen("synth", worker, True)
    first = workers.pick("synth")
    workers.begin("synth", first)
    second = workers.pick("synth")
    workers.begin("synth", second)
    third = workers.pick("synth")
    assert len({first, second, third}) == 3  # each of the idle ones before any twice
    workers.begin("synth", third)
    workers.end("synth", second)
    assert workers.pick("synth") == second  # the one with nothing in flight now
    assert workers.pick("synth", avoid=[second]) in {first, third}
    workers.seen("synth", first, False)
    workers.seen("synth", third, False)
    assert workers.pick("synth", avoid=[second]) is NOBODY
    assert workers.live("synth") == [second]


def _worker(worker: str, endpoint: str, marks: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "tests.stand_in_synth", "--marks", str(marks), "--worker", worker,
         "--connect", endpoint], cwd=ROOT, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL)


def test_a_synth_worker_killed_mid_query_has_it_answered_by_the_other(tmp_path, caplog):
    endpoint = free_endpoint()
    _, fake = sorting_case()
    services = fake_services(fake)
    dialog = build(speech=False, store=None)
    workers = {}
    caplog.set_level(logging.WARNING, logger="services.dialog.service")
    with zenoh.open(router_config([endpoint])), \
            RunningService(services["grounder"], endpoint), \
            RunningService(services["perception"], endpoint), \
            RunningService(services["robot"], endpoint), RunningService(dialog, endpoint):
        try:
            workers = {w: _worker(w, endpoint, tmp_path) for w in ("w1", "w2")}
            wait_for(lambda: dialog.core.workers.live("synth") == ["w1", "w2"], timeout=60,
                     what="both synth workers to be alive")

            def kill_the_holder() -> None:
                held = tmp_path / "held"
                wait_for(lambda: held.exists() and held.read_text(), timeout=60,
                         what="a worker to hold the query")
                os.kill(workers[held.read_text()].pid, signal.SIGKILL)
            killer = threading.Thread(target=kill_the_holder, daemon=True)
            killer.start()
            with BusClient(client_config([endpoint])) as client:
                talk = Conversation(client, scene="sorting-01", execute=False)
                with talk.instruct(INSTRUCTION) as session:
                    for event in session.events(within=90):
                        if isinstance(event, Question):
                            session.answer("yes")
            killer.join(timeout=5)
        finally:
            for process in workers.values():
                process.kill()
                process.wait(timeout=10)
    holder = (tmp_path / "held").read_text()
    other = {"w1": "w2", "w2": "w1"}[holder]
    assert session.result.verdict == "realizable", session.result.transcript  # by the other
    answered = (tmp_path / "answered").read_text().split()
    assert answered and set(answered) == {other}
    lost = [r.getMessage() for r in caplog.records if "lost mid-query" in r.getMessage()]
    assert lost and lost[0].startswith(f"the synth worker {holder} was lost mid-query")
    assert f"asking {other} instead" in lost[0]


def test_up_starts_the_workers_asked_for_and_status_names_them(tmp_path):
    from tests.stacks import detached_stack, specrepair
    with detached_stack(tmp_path, services=["grounder", "synth"], timeout_s=90,
                        extra=["--workers", "synth=2,grounder=2"]) as up:
        status = specrepair("status", "--json", "--connect", up.endpoint, env=up.env)
        assert json.loads(status.stdout) == {"alive": ["grounder", "synth"], "workers": {
            "grounder": ["w1", "w2"], "synth": ["w1", "w2"]}, "cells": []}
        assert "synth-w2 is alive" in up.up.stderr
        text = specrepair("status", "--connect", up.endpoint, env=up.env).stdout
        assert "synth       alive (workers w1, w2)" in text
    bad = specrepair("up", "--workers", "dialog=2", env=up.env)
    assert bad.returncode == 2
    assert bad.stderr.strip() == ("specrepair up: --workers: 'dialog' does not run as workers "
                                  "(only grounder and synth do)")
