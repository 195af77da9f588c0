"""The synth service over a real Zenoh router: one slow request never holds up another, and the
slow one is stopped at its deadline with a ``timeout`` error."""

from __future__ import annotations

import threading
from pathlib import Path

import pytest

from common import keys
from common.client import RemoteError
from common.messages import SynthReply, SynthRequest
from common.slugs_files import parse_structuredslugs, read_spec
from services.synth import service as service_module
from services.synth.service import build
from tests.waiting import wait_for

# A counter to 2^20 - 1: its goal is reached only after a million steps of the inner fixpoint,
# far more than its time limit allows on any machine.
SLOW = read_spec(Path(__file__).resolve().parents[1] / "services" / "synth" / "tests" / "specs"
                 / "slow_counter.structuredslugs")
QUICK = parse_structuredslugs("[INPUT]\na\n[OUTPUT]\nb\n[SYS_TRANS]\nb' <-> !b\n"
                              "[SYS_LIVENESS]\nb\n", name="quick")


def test_a_quick_request_is_answered_while_a_slow_one_runs(serve, client, monkeypatch):
    outcome: dict = {}
    slow_started = threading.Event()
    real_run = service_module.run_in_child

    def run_and_tell(job, request, **options):
        if request.spec.name == "slow_counter":
            slow_started.set()
        return real_run(job, request, **options)

    monkeypatch.setattr(service_module, "run_in_child", run_and_tell)

    def ask_slow() -> None:
        try:
            outcome["reply"] = client.request(
                keys.SYNTHESIZE, SynthRequest(spec=SLOW, time_limit_s=8.0), timeout=120)
        except RemoteError as error:
            outcome["error"] = error.error

    with serve(build()):
        # a first quick answer: the service and its fork server are up
        assert client.request(keys.SYNTHESIZE, SynthRequest(spec=QUICK), timeout=120).verdict \
            == "realizable"
        slow = threading.Thread(target=ask_slow)
        slow.start()
        wait_for(slow_started.is_set, timeout=60, what="the slow request to be solving")
        quick = client.request(keys.SYNTHESIZE, SynthRequest(spec=QUICK), timeout=120)
        slow_still_running = slow.is_alive() and not outcome
        slow.join(150)
    assert isinstance(quick, SynthReply) and quick.verdict == "realizable"
    assert slow_still_running, "the quick request waited for the slow one"
    assert outcome["error"].code == "timeout" and "time limit of 8 s" in outcome["error"].message


def test_a_bad_spec_is_a_bad_request_and_the_service_goes_on(serve, client):
    bad = parse_structuredslugs("[INPUT]\na\n[OUTPUT]\nb\n")
    bad = bad.with_conjuncts([type(QUICK.conjuncts[0])(section="sys_trans",
                                                        formula="(" * 5_000 + "b" + ")" * 5_000)])
    with serve(build()):
        with pytest.raises(RemoteError) as raised:
            client.request(keys.SYNTHESIZE, SynthRequest(spec=bad), timeout=120)
        assert raised.value.error.code == "bad_request"
        assert "nests deeper than 1000" in raised.value.error.message
        assert client.request(keys.SYNTHESIZE, SynthRequest(spec=QUICK),
                              timeout=120).verdict == "realizable"
