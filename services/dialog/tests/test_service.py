"""The dialog adapter on a real Zenoh router, with fake grounder, synth, perception and robot
services: a whole session, a which-question and its answer, a planner that goes away
mid-session and comes back, bad input."""

from __future__ import annotations

import contextlib

import queue
import threading
from collections.abc import Iterator

import pytest
import zenoh

from common import keys
from common.client import BusClient
from common.config import client_config, router_config
from common.messages import (ExecuteReply, RobotStatus, Say, SceneReply, Utterance, WorldState)
from common.propositions import sensor_valuation
from common.runner import Service
from common.scenes import load_scene
from services.dialog.actions import Limits
from services.dialog.service import build
from services.dialog.store import SessionStore
from services.dialog.tests.fakes import FakeGrounder, seen_after
from services.dialog.tests.test_clarify import PICK, WHICH_BLUE, blue_cubes, case, picked
from services.dialog.tests.test_loop import sorting_case
from common.stack import free_endpoint
from tests.conftest import RunningService
from tests.stand_in_robot import answer_leases
from tests.waiting import wait_for


@pytest.fixture
def endpoint() -> Iterator[str]:
    address = free_endpoint()
    with zenoh.open(router_config([address])):
        yield address


@contextlib.contextmanager
def on_the_bus(endpoint: str, *services: Service) -> Iterator[BusClient]:
    """The services running on the router at ``endpoint`` (stopped in reverse on leaving), and
    a client of it."""
    with contextlib.ExitStack() as running:
        for service in services:
            running.enter_context(RunningService(service, endpoint))
        yield running.enter_context(BusClient(client_config([endpoint])))


def without(services: dict[str, Service], name: str) -> list[Service]:
    return [s for key, s in services.items() if key != name]


def fake_services(stack) -> dict[str, Service]:
    """Grounder, synth, perception and robot answering from the loop test's fakes; perception
    sees the table as the last run that ended "done" left it."""
    grounder, synth = Service("grounder"), Service("synth")
    perception, robot = Service("perception"), Service("robot")
    grounder.queryable(keys.GROUND)(lambda request: stack.ground(request) if isinstance(
        stack.ground, FakeGrounder) else stack.ground)
    synth.queryable(keys.SYNTHESIZE)(stack.synth)
    stack.perceived[:] = [WorldState(world=stack.scene, sensors=sensor_valuation(stack.scene))]
    perception.queryable(keys.WORLD)(lambda request: stack.perceived[-1])
    answer_leases(robot)
    robot.queryable(keys.SCENE)(lambda request: SceneReply(
        scene=stack.scene if request.op == "get" else load_scene(request.name)))
    status = robot.publisher(keys.STATUS)

    def execute(request):
        def finish():
            status(RobotStatus(run_id=request.run_id, state="running", sim_time=0.5))
            stack.perceived.append(seen_after(stack.perceived[-1].world, request))
            status(RobotStatus(run_id=request.run_id, state="done", sim_time=9.0,
                               final_world=stack.scene))
        threading.Timer(0.05, finish).start()
        return ExecuteReply(accepted=True, run_id=request.run_id)
    robot.queryable(keys.EXECUTE)(execute)
    return {"grounder": grounder, "synth": synth, "perception": perception, "robot": robot}


class Listener:
    """Says of one session, in order."""

    def __init__(self, client: BusClient, session_id: str):
        self.session_id = session_id
        self.says: queue.Queue[Say] = queue.Queue()
        self.subscriber = client.subscribe(keys.session_say(session_id), self._on_say)
        self.send = client.publisher(keys.UTTERANCE)

    def _on_say(self, say: Say) -> None:
        if say.session_id == self.session_id:
            self.says.put(say)

    def next(self, kind: str | None = None, timeout: float = 120.0) -> Say:
        while True:
            say = self.says.get(timeout=timeout)
            if kind is None or say.kind == kind:
                return say

    def utter(self, text: str, **options) -> None:
        self.send(Utterance(session_id=self.session_id, text=text, **options))


def wait_subscribed(client: BusClient) -> None:
    probe = client.session.declare_publisher(keys.UTTERANCE)
    wait_for(lambda: probe.matching_status.matching, what="the dialog's subscription")
    probe.undeclare()


def test_a_whole_session_over_the_bus_is_spoken_shown_and_stored(endpoint, tmp_path):
    _, stack = sorting_case()
    store = SessionStore(tmp_path / "sessions.sqlite")
    dialog_service = build(speech=True, store=store)
    services = fake_services(stack)
    with on_the_bus(endpoint, dialog_service, *services.values()) as client:
        wait_subscribed(client)
        listener = Listener(client, "bus-1")
        listener.utter("Pick up the blue block with your right hand", scene="sorting-01")
        prompt = listener.next("prompt")
        assert prompt.text == "Will the blue block remain within reach?"
        assert prompt.wav is not None and prompt.wav[:4] == b"RIFF"
        assert prompt.assumption.formula == "observed_cube_blue"
        listener.utter("yes")
        done = listener.next("done")
        assert done.result.task_complete and done.result.executed
        assert done.result.final_world.name == "sorting-01"
    stored = store.session("bus-1")
    assert stored["state"] == "done" and stored["task_complete"]
    assert [a["answer"] for a in stored["assumptions"]] == ["pending", "yes"]


def test_a_which_question_carries_its_clarification_over_the_bus_and_is_stored(endpoint,
                                                                              tmp_path):
    _, stack, grounder = case([blue_cubes(2, 5)], picked((2, 5)), ranked=[], repairs=[],
                              realizable_with_init=True)
    store = SessionStore(tmp_path / "s.sqlite")
    dialog_service = build(speech=False, store=store)
    services = fake_services(stack)
    with on_the_bus(endpoint, dialog_service, *services.values()) as client:
        wait_subscribed(client)
        listener = Listener(client, "bus-which")
        listener.utter(PICK, scene="sorting-03")
        prompt = listener.next("prompt")
        assert prompt.text == WHICH_BLUE and prompt.assumption is None
        assert prompt.clarification.reason == "ambiguous"
        assert [c.object for c in prompt.clarification.candidates] == ["cube_blue_1",
                                                                       "cube_blue_2"]
        listener.utter("the one on your left")
        done = listener.next("done")
    assert done.result.task_complete
    assert [(c.answer, c.chosen) for c in done.result.clarifications] == [
        ("the one on your left", "cube_blue_1")]
    assert grounder.requests[-1].choices[0].answer == "the one on your left"
    stored = store.session("bus-which")
    assert [(c["answer"], c["chosen"]) for c in stored["clarifications"]] == [
        ("the one on your left", "cube_blue_1")]


def test_a_spoken_answer_to_a_which_question_is_heard_as_one(endpoint, tmp_path):
    from services.dialog.speech_out import synthesize
    _, stack, grounder = case([blue_cubes(2, 5)], picked((2, 5)), ranked=[], repairs=[],
                              realizable_with_init=True)
    dialog_service = build(speech=False, store=SessionStore(tmp_path / "s.sqlite"))
    services = fake_services(stack)
    with on_the_bus(endpoint, dialog_service, *services.values()) as client:
        wait_subscribed(client)
        listener = Listener(client, "bus-which-spoken")
        listener.utter(PICK, scene="sorting-03")
        assert listener.next("prompt").text == WHICH_BLUE
        # While the robot asks which one, the recording is heard with that grammar first.
        listener.send(Utterance(session_id="bus-which-spoken",
                                audio_wav=synthesize("the one on your right", voice="en-us")))
        done = listener.next("done", timeout=240)
    (clarification,) = done.result.clarifications
    assert clarification.answer.endswith("one on your right"), clarification
    assert clarification.chosen == "cube_blue_2"
    assert grounder.requests[-1].choices[0].answer == clarification.answer


def test_a_planner_that_goes_away_is_announced_and_the_session_resumes(endpoint, tmp_path):
    _, stack = sorting_case()
    dialog_service = build(speech=False, store=SessionStore(tmp_path / "s.sqlite"),
                              limits=Limits(retry_first_s=0.1, retry_max_s=0.3))
    services = fake_services(stack)
    synth = RunningService(services["synth"], endpoint)
    with on_the_bus(endpoint, dialog_service, *without(services, "synth")) as client:
        wait_subscribed(client)
        listener = Listener(client, "bus-2")
        with synth:
            listener.utter("Pick up the blue block with your right hand")
            assert listener.next("prompt").text == "Will the blue block remain within reach?"
        listener.utter("yes")  # the planner is gone now
        assert listener.next().text == "I can't reach the planner, trying again."
        again = fake_services(stack)["synth"]
        with RunningService(again, endpoint):
            assert listener.next().text == "The planner is back; continuing."
            done = listener.next("done")
        assert done.result.task_complete
        assert [p.answer for p in done.result.prompts] == ["yes"]


def test_bad_input_gets_clear_replies_and_the_service_keeps_going(endpoint, tmp_path):
    store = SessionStore(tmp_path / "s.sqlite")
    store.write("old-1", "started", {"instruction": "take the red cube", "scene": None})
    dialog_service = build(speech=False, store=store)
    dialog = dialog_service.core
    with RunningService(dialog_service, endpoint), BusClient(client_config([endpoint])) as client:
        wait_subscribed(client)
        listener = Listener(client, "bus-3")
        listener.utter("yes")
        assert listener.next().text == ("There is no question to answer yet: tell me what to do "
                                        "first.")
        old = Listener(client, "old-1")
        old.utter("no")
        assert "over or was lost" in old.next("error").text
        client.session.put(keys.UTTERANCE, b"\x00garbage")
        silent = Listener(client, "bus-4")
        silent.send(Utterance(session_id="bus-4", audio_wav=b"RIFF not a wav"))
        assert silent.next().text == "Sorry, I didn't catch that. Please say it again."
        assert dialog_service.bad_input_counts()[keys.UTTERANCE] == 1


def test_a_spoken_session_hears_the_instruction_and_the_answer(endpoint, tmp_path):
    from services.dialog.speech_out import synthesize
    _, stack = sorting_case()
    dialog_service = build(speech=False, store=SessionStore(tmp_path / "s.sqlite"))
    services = fake_services(stack)
    with on_the_bus(endpoint, dialog_service, *services.values()) as client:
        wait_subscribed(client)
        listener = Listener(client, "bus-5")
        listener.send(Utterance(session_id="bus-5", scene="sorting-01", audio_wav=synthesize(
            "pick up the blue block with your right hand", voice="en-us+f2")))
        first = listener.next(timeout=240)
        # the first reply to a recording tells what was heard in it, the others nothing
        assert first.heard == "pick up the blue block with your right hand"
        asked = first if first.kind == "prompt" else listener.next("prompt", timeout=240)
        assert asked.text == "Will the blue block remain within reach?"
        assert asked is first or asked.heard is None
        # While the robot asks, the recording is heard as an answer.
        listener.send(Utterance(session_id="bus-5",
                                audio_wav=synthesize("yes it will", voice="en-us")))
        assert listener.next(timeout=240).heard == "yes it will"
        done = listener.next("done", timeout=240)
        listener.utter("yes")   # typed: nothing to tell
        assert listener.next(timeout=60).heard is None
    said = [line.text for line in done.result.transcript if line.speaker == "user"]
    assert said == ["pick up the blue block with your right hand", "yes it will"]
    assert [p.answer for p in done.result.prompts] == ["yes"]


def test_speech_not_for_the_robot_is_not_caught(endpoint, tmp_path):
    from services.dialog.speech_out import synthesize
    dialog_service = build(speech=False, store=SessionStore(tmp_path / "s.sqlite"))
    with RunningService(dialog_service, endpoint), BusClient(client_config([endpoint])) as client:
        wait_subscribed(client)
        listener = Listener(client, "bus-6")
        listener.send(Utterance(session_id="bus-6", audio_wav=synthesize(
            "call my mother tomorrow morning", voice="en-us+f2")))
        assert listener.next(timeout=240).text == \
            "Sorry, I didn't catch that. Please say it again."


def test_a_planner_lost_while_it_plans_is_said_at_once_and_ends_the_session(endpoint, tmp_path):
    _, stack = sorting_case()
    dialog_service = build(speech=False, store=SessionStore(tmp_path / "s.sqlite"))
    services = fake_services(stack)
    planning, release = threading.Event(), threading.Event()

    def stuck(request):  # takes the request and never answers before it is gone
        planning.set()
        release.wait(30)
        raise RuntimeError("too late")
    synth = Service("synth")
    synth.queryable(keys.SYNTHESIZE)(stuck)
    running = RunningService(synth, endpoint)
    with on_the_bus(endpoint, dialog_service, *without(services, "synth")) as client:
        wait_subscribed(client)
        listener = Listener(client, "bus-lost")
        running.__enter__()
        try:
            listener.utter("Pick up the blue block with your right hand")
            wait_for(planning.is_set, what="the planner to get the request")
            synth.stop()  # its token goes; the request it holds is never answered
            # Told long before the call's own limit (70 s) would have said anything.
            lost = listener.next(timeout=5.0)
            assert (lost.kind, lost.text) == ("error", "I lost the planner: it stopped responding.")
            done = listener.next("done", timeout=5.0)
            assert done.result.verdict is None and not done.result.executed
        finally:
            release.set()
            running.thread.join(timeout=10)
