"""Two and three conversations at once on one stack with one robot (a real Zenoh router, the
real dialog, stand-in services whose robot keeps the scene loaded last and whose perception
sees it): neither crosses — the second is told it is second in line, the third third and then
second, each is served in turn when the one before ends, and each result names the scene it
asked for, which it ran in. A conversation that does nothing is warned and let go."""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Iterator

from common import keys
from common.client import BusClient
from common.conversation import Conversation, Finished, NoAnswer, Question, Waiting
from common.messages import CellsRequest, RobotStatus, SceneReply, WorldState
from common.propositions import sensor_valuation
from common.scenes import load_scene
from services.dialog.lease import LeaseLimits
from services.dialog.service import build
from services.dialog.tests.fakes import seen_after
from services.dialog.tests.test_loop import sorting_case
from services.dialog.tests.test_service import Listener, endpoint, fake_services, on_the_bus, \
    wait_subscribed

from tests.stand_in_robot import answer_leases
from tests.waiting import wait_for

__all__ = ["endpoint"]

PICK = "Pick up the blue block with your right hand"


def one_robot(stack, execute=None):
    """The stand-ins, the robot loading the scene asked for (what perception then sees) and
    remembering every load; a run ends in the world it has (or as ``execute`` says)."""
    services = fake_services(stack)
    robot = services["robot"] = type(services["robot"])("robot")
    loads: list[str] = []

    def scene(request):
        if request.op == "get":  # (the dialog asks once what a new cell has)
            return SceneReply(scene=stack.scene)
        loads.append(request.name)
        stack.scene = load_scene(request.name)
        stack.perceived.append(WorldState(world=stack.scene,
                                          sensors=sensor_valuation(stack.scene)))
        return SceneReply(scene=stack.scene)
    answer_leases(robot)
    robot.queryable(keys.SCENE)(scene)
    status = robot.publisher(keys.STATUS)

    def run(request):
        world = stack.scene

        def finish():  # perception sees what the run did
            stack.perceived.append(seen_after(stack.perceived[-1].world, request))
            status(RobotStatus(run_id=request.run_id, state="done", sim_time=9.0,
                               final_world=world))
        threading.Timer(0.05, finish).start()
        from common.messages import ExecuteReply
        return ExecuteReply(accepted=True, run_id=request.run_id)
    robot.queryable(keys.EXECUTE)(run if execute is None else execute)
    return services, loads


@contextlib.contextmanager
def people(client: BusClient, n: int) -> Iterator[list[BusClient]]:
    """``n`` people, each with a client of their own (a sender holds one robot, or one place in
    line, at a time)."""
    with contextlib.ExitStack() as own:
        yield [own.enter_context(BusClient(client._config)) for _ in range(n)]


def first_event(session, within=20.0):
    return next(iter(session.events(within)))


def finish(session) -> Finished:
    for event in session.events(30.0):
        if isinstance(event, Question):
            session.answer("yes")
    return event


def test_the_second_waits_its_turn_and_each_runs_in_the_scene_it_asked_for(endpoint):
    _, stack = sorting_case()
    services, loads = one_robot(stack)
    with on_the_bus(endpoint, build(speech=False), *services.values()) as client, \
            people(client, 3) as (one, two, three):
        wait_subscribed(client)
        first = Conversation(one, scene="sorting-01")
        second = Conversation(two, scene="sorting-02")
        third = Conversation(three, scene="sorting-01")
        a = first.instruct(PICK)
        asked = first_event(a)
        assert isinstance(asked, Question)  # the first holds the robot, asking
        b = second.instruct(PICK)
        told = first_event(b)
        assert isinstance(told, Waiting) and told.place == 2
        assert told.text == "All robots are busy; you are second in line."
        c = third.instruct(PICK)
        assert first_event(c).text == "All robots are busy; you are third in line."
        # words that need no robot are answered at once, not put in line
        idle = Listener(client, "no-instruction")
        idle.utter("yes")
        assert idle.next(timeout=20).text.startswith("There is no question to answer yet")
        a.answer("yes")
        done_a = finish(a)
        assert done_a.result.task_complete and done_a.result.scene == "sorting-01"
        assert done_a.result.final_world.name == "sorting-01"
        # between its sessions the robot stays the first conversation's: it goes on in it
        again = first.instruct(PICK)
        done_again = finish(again)
        assert done_again.result.scene == "sorting-01"
        assert done_again.result.final_world.name == "sorting-01"
        assert loads == ["sorting-01"]
        first.end()
        served = first_event(b)
        assert served.text == "The robot is free now; it's your turn."
        moved = first_event(c)
        assert isinstance(moved, Waiting) and moved.place == 2
        done_b = finish(b)
        assert done_b.result.task_complete and done_b.result.scene == "sorting-02"
        assert done_b.result.final_world.name == "sorting-02"
        second.end()
        done_c = finish(c)
        assert done_c.result.scene == "sorting-01" and done_c.result.final_world.name == "sorting-01"
        third.end()
    assert loads == ["sorting-01", "sorting-02", "sorting-01"]


def test_a_conversation_that_does_nothing_is_warned_and_let_go_for_the_next(endpoint):
    _, stack = sorting_case()
    services, loads = one_robot(stack)
    dialog = build(speech=False, lease=LeaseLimits(idle_s=1.5, warn_s=0.5))
    with on_the_bus(endpoint, dialog, *services.values()) as client, \
            people(client, 2) as (one, two):
        wait_subscribed(client)
        idle = Conversation(one, scene="sorting-01")
        later = Conversation(two, scene="sorting-02")
        a = idle.instruct(PICK)
        assert isinstance(first_event(a), Question)
        b = later.instruct(PICK)
        assert isinstance(first_event(b), Waiting)
        said = [first_event(a).text, first_event(a).text]  # nobody answers
        assert said[0].startswith("Are you still there? I'll let the robot go in")
        assert said[1].startswith("I've let the robot go: nothing happened for 2 seconds")
        assert first_event(b).text == "The robot is free now; it's your turn."
        done_b = finish(b)
        assert done_b.result.scene == "sorting-02" and done_b.result.final_world.name == "sorting-02"
        # the one let go asks again: it waits for nobody now, and its scene is loaded again
        back = idle.instruct(PICK)
        later.end()
        done = finish(back)
        assert done.result.scene == "sorting-01" and done.result.final_world.name == "sorting-01"
        idle.end()
    assert loads == ["sorting-01", "sorting-02", "sorting-01"]


def test_one_sender_holds_one_robot_or_one_place_in_line_at_a_time(endpoint):
    """A second conversation from the client that holds the robot is turned away in one line,
    and so is one from a client waiting in line; once its conversation ends it may start
    another."""
    _, stack = sorting_case()
    services, _ = one_robot(stack)
    with on_the_bus(endpoint, build(speech=False), *services.values()) as client, \
            people(client, 1) as (other,):
        wait_subscribed(client)
        holding = Conversation(client, scene="sorting-01")
        assert isinstance(first_event(holding.instruct(PICK)), Question)
        again = first_event(Conversation(client, scene="sorting-02").instruct(PICK))
        assert again.kind == "error" and again.text.startswith(
            "You already have a conversation with the robot")
        waiting = Conversation(other, scene="sorting-02")
        assert isinstance(first_event(waiting.instruct(PICK)), Waiting)
        refused = first_event(Conversation(other, scene="sorting-01").instruct(PICK))
        assert refused.text.startswith("You already have a conversation with the robot")
        holding.end()
        waiting.end()
        wait_for(lambda: [c.state for c in client.request(keys.CELLS, CellsRequest()).cells]
                 == ["free"], what="the robot free again")
        later = Conversation(client, scene="sorting-02")
        assert isinstance(first_event(later.instruct(PICK)), Question)
        later.end()


def test_a_session_alone_ended_by_its_client_lets_the_robot_go_to_the_next(endpoint):
    """A session outside any conversation (``DialogClient``) holds the one robot while it asks
    its question; ``end()`` lets it go, and the one waiting is served at once."""
    from common.conversation import DialogClient
    _, stack = sorting_case()
    services, _ = one_robot(stack)
    with on_the_bus(endpoint, build(speech=False), *services.values()) as client, \
            people(client, 2) as (one, two):
        wait_subscribed(client)
        alone = DialogClient(one, "alone-1")
        alone.wait_for_dialog()
        alone.utter(PICK, scene="sorting-01")
        assert alone.next_say(timeout=20).kind == "prompt"  # it holds the robot, asking
        waiting = Conversation(two, scene="sorting-02").instruct(PICK)
        assert first_event(waiting).text == "All robots are busy; you are second in line."
        alone.end()
        assert first_event(waiting).text == "The robot is free now; it's your turn."
        assert isinstance(first_event(waiting), Question)
        alone.close()


def test_an_answer_after_the_end_plans_nothing(endpoint):
    """``end()`` while the session asks its question abandons it: an answer after the end
    starts no planning for a robot it no longer holds (before: it planned, the robot gone)."""
    from common.conversation import DialogClient
    _, stack = sorting_case()
    services, _ = one_robot(stack)
    with on_the_bus(endpoint, build(speech=False), *services.values()) as client, \
            people(client, 1) as (one,):
        wait_subscribed(client)
        alone = DialogClient(one, "alone-2")
        alone.wait_for_dialog()
        alone.utter(PICK, scene="sorting-01")
        assert alone.next_say(timeout=20).kind == "prompt"
        alone.end()
        alone.utter("yes")
        said = alone.next_say(timeout=20)
        assert said.kind == "error" and "is over" in said.text, said
        alone.close()


def test_a_conversation_ended_during_its_run_stops_the_run_before_the_next_is_served(endpoint):
    """``end()`` while the robot runs the conversation's controller: the run is stopped first,
    and only once it has ended does the one waiting get the robot (before: the robot was given
    to the next at once, whose scene load the busy robot refused)."""
    from common.messages import ExecuteReply, StopReply
    _, stack = sorting_case()
    runs: list[str] = []
    stopped: list[str] = []

    def execute(request):   # a run that goes on until it is stopped
        runs.append(request.run_id)
        return ExecuteReply(accepted=True, run_id=request.run_id)
    services, loads = one_robot(stack, execute)
    robot = services["robot"]
    status = robot.publisher(keys.STATUS)

    def stop(request):
        stopped.append(request.run_id)
        threading.Timer(0.3, lambda: status(RobotStatus(
            run_id=request.run_id, state="stopped", sim_time=2.0,
            final_world=stack.scene))).start()
        return StopReply(accepted=True, run_id=request.run_id)
    robot.queryable(keys.STOP)(stop)
    with on_the_bus(endpoint, build(speech=False), *services.values()) as client, \
            people(client, 2) as (one, two):
        wait_subscribed(client)
        first = Conversation(one, scene="sorting-01")
        session = first.instruct(PICK)
        deadline = time.monotonic() + 30
        while not runs and time.monotonic() < deadline:   # yes to each question, to the run
            try:
                if isinstance(session.next_event(0.5), Question):
                    session.answer("yes")
            except NoAnswer:
                pass
        assert runs, "the run never started"
        waiting = Conversation(two, scene="sorting-02").instruct(PICK)
        assert first_event(waiting).text == "All robots are busy; you are second in line."
        first.end()
        assert wait_for(lambda: stopped == runs, timeout=20), (stopped, runs)
        assert first_event(waiting).text == "The robot is free now; it's your turn."
        assert isinstance(first_event(waiting), Question)
        assert loads == ["sorting-01", "sorting-02"]   # loaded only once the run had ended
