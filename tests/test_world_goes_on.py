"""A conversation's world goes on, through ``specrepair chat`` and the dialog on a real router,
with stand-ins for the other services that keep a table: the chat opens with what the robot
sees, the second instruction is grounded in the world the first run left (the scene is loaded
once), and "start over" loads it again."""

from __future__ import annotations

import io
import threading
from dataclasses import dataclass, field

import msgspec
import pytest
import zenoh

from common import keys
from common.config import router_config
from common.messages import ExecuteReply, GroundRequest, RobotStatus, SceneReply, WorldState
from common.propositions import sensor_valuation
from common.runner import Service
from common.scenes import Scene, load_scene
from common.stack import free_endpoint
from services.cli import main
from services.dialog.service import build
from services.dialog.store import SessionStore
from services.dialog.tests.fakes import FakeSynth, grounding, paper_spec, scope
from tests.conftest import RunningService
from tests.stand_in_robot import answer_leases

SEEN = "I see a red cube on my left, two blue cubes, and two open bins."


def into_bin(world: Scene, cube: str, bin_id: str) -> Scene:
    objects = [msgspec.structs.replace(o, position=None, in_=bin_id) if o.id == cube else o
               for o in world.objects]
    return msgspec.structs.replace(world, objects=objects, events=[])


@dataclass
class Table:
    """The robot and its camera as stand-ins: a world that a scene load sets and each run
    changes (the next of ``moves``: a cube into a bin)."""

    moves: list[tuple[str, str]]
    world: Scene | None = None
    loads: list[str] = field(default_factory=list)
    grounded_in: list[Scene] = field(default_factory=list)

    def services(self) -> list[Service]:
        robot, perception = Service("robot"), Service("perception")
        grounder, synth = Service("grounder"), Service("synth")
        status = robot.publisher(keys.STATUS)

        answer_leases(robot)

        @robot.queryable(keys.SCENE)
        def load(request):
            if request.op == "get":  # the dialog asks a cell it has just found what it has
                if self.world is None:
                    raise RuntimeError("no scene loaded yet")
                return SceneReply(scene=self.world)
            self.loads.append(request.name)
            self.world = load_scene(request.name)
            return SceneReply(scene=self.world)

        @robot.queryable(keys.EXECUTE)
        def execute(request):
            cube, bin_id = self.moves.pop(0)

            def finish():
                self.world = into_bin(self.world, cube, bin_id)
                status(RobotStatus(run_id=request.run_id, state="done", sim_time=9.0,
                                   final_world=self.world))
            threading.Timer(0.05, finish).start()
            return ExecuteReply(accepted=True, run_id=request.run_id)

        perception.queryable(keys.WORLD)(lambda request: WorldState(
            world=self.world, sensors=sensor_valuation(self.world)))

        @grounder.queryable(keys.GROUND)
        def ground(request: GroundRequest):
            self.grounded_in.append(request.world)
            cube, bin_id = self.moves[0]   # what the next run will do
            return grounding("sorting", paper_spec("sort_pickup_blue"), {cube: "the cube"},
                             [scope("pickup", "right", cube, "pickup_right"),
                              scope("drop", "right", bin_id, "drop_right")])

        synth.queryable(keys.SYNTHESIZE)(FakeSynth(ranked=[], repairs=[set()]))
        return [robot, perception, grounder, synth]


@pytest.fixture
def table_stack(tmp_path):
    endpoint = free_endpoint()
    table = Table(moves=[("cube_red_1", "bin_left"), ("cube_blue_1", "bin_right")])
    dialog = build(speech=False, store=SessionStore(tmp_path / "sessions.sqlite"))
    with zenoh.open(router_config([endpoint])), RunningService(dialog, endpoint):
        running = [RunningService(s, endpoint) for s in table.services()]
        for service in running:
            service.__enter__()
        try:
            yield endpoint, table
        finally:
            for service in reversed(running):
                service.__exit__(None, None, None)


def chat(endpoint: str, lines: list[str], monkeypatch, capsys) -> tuple[int, list[str]]:
    monkeypatch.setattr("sys.stdin", io.StringIO("".join(f"{line}\n" for line in lines)))
    status = main(["chat", "--scene", "sorting-03", "--quiet", "--connect", endpoint])
    # The prompt "you> " has no newline: what the robot says next follows it on its line.
    lines = [line.replace("you> ", "") for line in capsys.readouterr().out.splitlines()]
    said = [line.removeprefix("robot: ") for line in lines if line.startswith("robot: ")]
    return status, said


def test_a_second_instruction_in_chat_starts_from_the_world_the_first_run_left(
        table_stack, monkeypatch, capsys):
    endpoint, table = table_stack
    status, said = chat(endpoint, ["put the red cube in the left bin",
                                   "now put the blue one in the right bin"], monkeypatch, capsys)
    assert status == 0
    assert said[0] == SEEN
    assert table.loads == ["sorting-03"]  # once, for the whole conversation
    first, second = table.grounded_in
    assert first.get("cube_red_1").position is not None
    assert second.get("cube_red_1").in_ == "bin_left"  # where the first run left it
    assert table.world.get("cube_blue_1").in_ == "bin_right"


def test_start_over_in_chat_loads_the_scene_again_and_says_what_the_robot_sees(
        table_stack, monkeypatch, capsys):
    endpoint, table = table_stack
    status, said = chat(endpoint, ["put the red cube in the left bin", "start over",
                                   "put the blue cube in the right bin"], monkeypatch, capsys)
    assert status == 0
    assert f"I've set the table up again. {SEEN}" in said
    assert table.loads == ["sorting-03", "sorting-03"]
    assert table.grounded_in[-1].get("cube_red_1").position is not None  # back where it was


def test_the_conversations_scene_holds_in_a_session_whose_first_words_were_no_instruction(
        table_stack, monkeypatch, capsys):
    """A stray "yes" after a run starts the next session without starting its work; the scene
    goes with every utterance, so "start over" in that session still has it."""
    endpoint, table = table_stack
    status, said = chat(endpoint, ["put the red cube in the left bin", "yes", "start over"],
                        monkeypatch, capsys)
    assert said[-2:] == ["There is no question to answer yet: tell me what to do first.",
                         f"I've set the table up again. {SEEN}"]
    assert table.loads == ["sorting-03", "sorting-03"]
