"""The service runner: replies, typed errors, bad input, liveliness, publishers, shutdown."""

from __future__ import annotations

import logging
import threading

import msgspec
import pytest

from common import keys, messages as m
from common.client import NoReply, RemoteError
from common.runner import BadInputCounter, Service, ServiceError
from tests.message_examples import EXAMPLES
from tests.waiting import wait_for


def echo_service() -> Service:
    service = Service("grounder")

    @service.queryable(keys.GROUND)
    def ground(request: m.GroundRequest) -> m.GroundReply:
        if request.text == "fail":
            raise ServiceError("refused", "I was told to refuse")
        if request.text == "crash":
            raise RuntimeError("a bug")
        return m.GroundReply(task=request.world.task, problems=[request.text])
    return service


def test_reply_and_typed_errors(serve, client):
    request = EXAMPLES[m.GroundRequest]
    with serve(echo_service()):
        reply = client.request(keys.GROUND, request)
        assert reply == m.GroundReply(task="sorting", problems=[request.text])
        with pytest.raises(RemoteError) as error:
            client.request(keys.GROUND, msgspec.structs.replace(request, text="fail"))
        assert error.value.error == m.ErrorReply(code="refused", message="I was told to refuse",
                                                 service="grounder")
        with pytest.raises(RemoteError, match="internal: RuntimeError: a bug"):
            client.request(keys.GROUND, msgspec.structs.replace(request, text="crash"))
        # Still serving after a crash of its handler.
        assert client.request(keys.GROUND, request).task == "sorting"


def test_garbage_gets_bad_request_and_service_stays(serve, client):
    service = echo_service()
    with serve(service):
        for payload in (b"", b"junk", b"{}", b'{"text": 3}'):
            replies = list(client.session.get(keys.GROUND, payload=payload, timeout=5))
            assert len(replies) == 1 and replies[0].err is not None
            error = msgspec.json.decode(replies[0].err.payload.to_bytes(), type=m.ErrorReply)
            assert error.code == "bad_request" and "GroundRequest" in error.message
        assert client.request(keys.GROUND, EXAMPLES[m.GroundRequest]).task == "sorting"
        assert service.bad_input_counts()[keys.GROUND] == 4


def test_liveliness_token_comes_and_goes(serve, client):
    service = echo_service()
    with serve(service):
        wait_for(lambda: "grounder" in client.alive(), what="grounder's token")
    wait_for(lambda: "grounder" not in client.alive(), what="grounder's token to go")


def test_no_reply_when_nobody_serves(client):
    with pytest.raises(NoReply, match="no reply on specrepair/grounder/v1/ground"):
        client.request(keys.GROUND, EXAMPLES[m.GroundRequest], timeout=0.5)


def test_subscriber_counts_bad_samples_and_handles_good_ones(serve, client):
    service = Service("dialog")
    got: list[m.Utterance] = []

    @service.subscriber(keys.UTTERANCE)
    def on_utterance(message: m.Utterance) -> None:
        got.append(message)

    with serve(service):
        for _ in range(20):
            client.session.put(keys.UTTERANCE, b"\x00garbage")
        client.publisher(keys.UTTERANCE)(EXAMPLES[m.Utterance])
        wait_for(lambda: got, what="the valid utterance")
        wait_for(lambda: service.bad_input_counts()[keys.UTTERANCE] == 20, what="20 bad samples")
    assert got == [EXAMPLES[m.Utterance]]


def test_latest_only_subscriber_keeps_up(serve, client):
    service = Service("perception")
    seen: list[int] = []
    release = threading.Event()

    @service.subscriber(keys.RGBD, latest_only=True)
    def on_frame(frame: m.RgbdFrame) -> None:
        # (held until every frame is published: on a loaded machine publishing took over the
        # 5 s this waited once, and each frame was then handled as it came)
        release.wait(60)
        seen.append(frame.seq)

    with serve(service):
        publish = client.publisher(keys.RGBD)
        frame = EXAMPLES[m.RgbdFrame]
        for seq in range(50):
            publish(msgspec.structs.replace(frame, seq=seq))
        release.set()
        wait_for(lambda: seen and seen[-1] == 49, what="the newest frame")
    assert len(seen) < 50  # stale frames were dropped, not queued


def test_publisher_and_background_loop(serve, client):
    service = Service("robot")
    publish = service.publisher(keys.STATUS)
    statuses: list[m.RobotStatus] = []

    @service.background
    def ticker(stop: threading.Event) -> None:
        tick = 0
        while not stop.wait(0.01):
            publish(m.RobotStatus(run_id="r", state="running", sim_time=tick * 0.01))
            tick += 1

    with pytest.raises(RuntimeError, match="before the service runs"):
        publish(m.RobotStatus(run_id="r", state="done", sim_time=0.0))
    with client.subscribe(keys.STATUS, statuses.append):
        with serve(service):
            wait_for(lambda: len(statuses) >= 3, what="three statuses")
    # A straggler after shutdown is dropped, not an error in a thread nobody watches.
    publish(m.RobotStatus(run_id="r", state="done", sim_time=0.0))


def test_bad_input_is_logged_at_most_once_a_second(caplog):
    now = [0.0]
    counter = BadInputCounter("k", clock=lambda: now[0])
    with caplog.at_level(logging.WARNING, logger="common.runner"):
        for i in range(100):
            now[0] = i * 0.05  # 5 s of bad samples at 20 Hz
            counter.add("junk")
    assert counter.total == 100
    assert 5 <= len(caplog.records) <= 6


def test_several_workers_answer_while_one_handler_is_busy(serve, client):
    service = Service("grounder")
    started, release = threading.Event(), threading.Event()

    @service.queryable(keys.GROUND, workers=2)
    def ground(request: m.GroundRequest) -> m.GroundReply:
        if request.text == "slow":
            started.set()
            release.wait(60)  # held until the quick request has been answered
        return m.GroundReply(task=request.world.task, problems=[request.text])

    request = EXAMPLES[m.GroundRequest]
    slow_reply: list = []
    with serve(service):
        slow = threading.Thread(target=lambda: slow_reply.append(client.request(
            keys.GROUND, msgspec.structs.replace(request, text="slow"), timeout=90)))
        slow.start()
        wait_for(started.is_set, timeout=60, what="the slow request to be handled")
        quick = client.request(keys.GROUND, msgspec.structs.replace(request, text="quick"),
                               timeout=60)
        answered_while_slow_waits = not release.is_set() and not slow_reply
        release.set()
        slow.join(90)
    assert quick.problems == ["quick"] and answered_while_slow_waits
    assert slow_reply[0].problems == ["slow"]


def test_a_queryable_needs_a_worker():
    with pytest.raises(ValueError, match="at least one worker"):
        Service("grounder").queryable(keys.GROUND, workers=0)
