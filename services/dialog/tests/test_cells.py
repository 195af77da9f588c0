"""Several cells on one stack (a real Zenoh router, the real dialog, stand-in robots and
perceptions, one pair per cell, each serving its cell's v2 keys): two conversations at once each
lease a cell of their own and run there; a third waits its turn. A cell's robot lost mid-run ends
its session with one line within 5 s, the others go on untouched, the line moves on, and the lost
cell is not leased again until it is back."""

from __future__ import annotations

import threading
import time

from common import keys
from common.conversation import Conversation, Question, Waiting
from common.messages import CellsRequest, ExecuteReply, RobotStatus, SceneReply, WorldState
from common.propositions import sensor_valuation
from common.runner import Service, ServiceError
from common.scenes import load_scene
from services.dialog.service import build
from services.dialog.tests.fakes import seen_after
from services.dialog.tests.test_loop import sorting_case
from services.dialog.tests.test_robot_queue import PICK, finish, first_event, people
from services.dialog.tests.test_service import endpoint, fake_services, on_the_bus, \
    wait_subscribed
from tests.conftest import RunningService
from tests.stand_in_robot import answer_leases
from tests.waiting import wait_for

__all__ = ["endpoint"]


class Cell:
    """A stand-in cell: its robot loads the scene asked for (what its perception then sees)
    and remembers every load and run; a run ends at once, or, with ``hold``, never."""

    def __init__(self, cell: str, *, hold: bool = False):
        self.cell, self.hold = cell, hold
        self.scene = load_scene("sorting-01")
        self.seen = WorldState(world=self.scene, sensors=sensor_valuation(self.scene))
        self.loads: list[str] = []
        self.runs: list[str] = []
        self.robot = Service("robot", instance=cell)
        self.perception = Service("perception", instance=cell)
        # checked as the robot checks: every load and run must name the cell's lease
        self.lease = answer_leases(self.robot)
        self.robot.queryable(keys.SCENE)(self._load)
        self.robot.queryable(keys.EXECUTE)(self._execute)
        self.status = self.robot.publisher(keys.STATUS)
        self.perception.queryable(keys.WORLD)(lambda request: self.seen)

    def _load(self, request):
        if request.op != "get":
            why = self.lease.refusal(request.lease, request.op)
            if why is not None:
                raise ServiceError("refused", why)
            self.loads.append(request.name)
            self.scene = load_scene(request.name)
            self.seen = WorldState(world=self.scene, sensors=sensor_valuation(self.scene))
        return SceneReply(scene=self.scene)

    def _execute(self, request):
        why = self.lease.refusal(request.lease, "run")
        if why is not None:
            return ExecuteReply(accepted=False, run_id=request.run_id, reason=why)
        self.runs.append(request.run_id)
        world = self.scene
        if not self.hold:
            def finish():  # perception sees what the run did
                self.seen = seen_after(self.seen.world, request)
                self.status(RobotStatus(run_id=request.run_id, state="done", sim_time=9.0,
                                        final_world=world))
            threading.Timer(0.05, finish).start()
        return ExecuteReply(accepted=True, run_id=request.run_id)


def shared(stack) -> list[Service]:
    """The grounder and the synth every cell shares."""
    services = fake_services(stack)
    return [services["grounder"], services["synth"]]


def test_two_conversations_each_lease_a_cell_and_a_third_waits_its_turn(endpoint):
    _, stack = sorting_case()
    c1, c2 = Cell("c1"), Cell("c2")
    with on_the_bus(endpoint, build(speech=False), *shared(stack), c1.robot, c1.perception,
                    c2.robot, c2.perception) as client, \
            people(client, 3) as (one, two, three):
        wait_subscribed(client)
        wait_for(lambda: len(client.request(keys.CELLS, CellsRequest()).cells) == 2,
                 what="the dialog to know both cells")
        first = Conversation(one, scene="sorting-01")
        second = Conversation(two, scene="sorting-02")
        third = Conversation(three, scene="sorting-03")
        a, b = first.instruct(PICK), second.instruct(PICK)
        assert isinstance(first_event(a), Question) and isinstance(first_event(b), Question)
        c = third.instruct(PICK)
        told = first_event(c)
        assert isinstance(told, Waiting) and told.text == \
            "All robots are busy; you are second in line."
        cells = {s.cell: s for s in client.request(keys.CELLS, CellsRequest()).cells}
        assert {s.state for s in cells.values()} == {"in_use"}
        assert {cells["c1"].scene, cells["c2"].scene} == {"sorting-01", "sorting-02"}
        a.answer("yes")
        done_a = finish(a)
        b.answer("yes")
        done_b = finish(b)
        # each in its own cell and its own scene: none crossed
        assert {done_a.result.cell, done_b.result.cell} == {"c1", "c2"}
        for done, scene in ((done_a, "sorting-01"), (done_b, "sorting-02")):
            assert done.result.scene == scene and done.result.final_world.name == scene
        assert sorted(c1.loads + c2.loads) == ["sorting-01", "sorting-02"]
        second.end()
        assert first_event(c).text == "The robot is free now; it's your turn."
        done_c = finish(c)
        assert done_c.result.cell == done_b.result.cell
        assert done_c.result.scene == "sorting-03"
        first.end()
        third.end()
        # every load and run named the lease its cell was under (checked as the robot does),
        # and once nobody holds them the robots are told so: a late request would be refused
        assert c1.lease.refused == c2.lease.refused == 0
        wait_for(lambda: c1.lease.lease is None and c2.lease.lease is None,
                 what="both robots told that nobody holds them")


def test_a_cell_lost_mid_run_ends_its_session_at_once_and_touches_nobody_else(endpoint):
    """c2's robot stops while its run goes on: that session is told in one line within 5 s;
    the session on c1 finishes; the one waiting is served on c1 when it is free, not on the
    lost c2; c2 back, it is leased again."""
    _, stack = sorting_case()
    c1, c2 = Cell("c1"), Cell("c2", hold=True)
    with on_the_bus(endpoint, build(speech=False), *shared(stack), c1.robot, c1.perception,
                    c2.perception) as client, \
            people(client, 3) as (one, two, three):
        wait_subscribed(client)
        robot2 = RunningService(c2.robot, endpoint)
        robot2.__enter__()
        wait_for(lambda: len(client.request(keys.CELLS, CellsRequest()).cells) == 2,
                 what="the dialog to know both cells")
        first = Conversation(one, scene="sorting-01")
        a = first.instruct(PICK)
        assert isinstance(first_event(a), Question)
        second = Conversation(two, scene="sorting-02")
        b = second.instruct(PICK)
        assert isinstance(first_event(b), Question)
        third = Conversation(three, scene="sorting-03")
        c = third.instruct(PICK)
        assert isinstance(first_event(c), Waiting)
        running_on = {s.cell: s.session for s in
                      client.request(keys.CELLS, CellsRequest()).cells}
        assert running_on["c2"] == b.link.session_id
        b.answer("yes")
        wait_for(lambda: c2.runs, what="the run on c2 to start")
        stopped = time.monotonic()
        robot2.__exit__(None, None, None)  # the robot of c2 is gone mid-run
        said = [event.text for event in b.events(10.0)]
        assert time.monotonic() - stopped < 5.0
        assert "I lost the robot: it stopped responding." in said, said
        assert not b.result.task_complete
        states = {s.cell: s.state for s in client.request(keys.CELLS, CellsRequest()).cells}
        assert states == {"c1": "in_use", "c2": "lost"}
        # the waiting one is not given the lost cell; the one on c1 goes on untouched
        a.answer("yes")
        done_a = finish(a)
        assert done_a.result.task_complete and done_a.result.cell == "c1"
        first.end()
        assert first_event(c).text == "The robot is free now; it's your turn."
        done_c = finish(c)
        assert done_c.result.cell == "c1" and done_c.result.scene == "sorting-03"
        assert c2.loads == ["sorting-02"]
        # c2 back: leased again
        c2.robot.stopping.clear()
        c2.robot.ready.clear()
        with RunningService(c2.robot, endpoint):
            wait_for(lambda: {s.cell: s.state for s in client.request(
                keys.CELLS, CellsRequest()).cells}.get("c2") == "free", what="c2 back")
            second.end()
            c2.hold = False
            again = Conversation(two, scene="sorting-02").instruct(PICK)
            assert isinstance(first_event(again), Question)
            assert {s.cell: s.session for s in client.request(
                keys.CELLS, CellsRequest()).cells}["c2"] == again.link.session_id
        third.end()
