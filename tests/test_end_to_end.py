"""End to end over the whole stack (`specrepair up --detach` on a free port): the paper's two
cases with their questions, an unsatisfiable instruction explained, "no" to everything, bad
input, the robot killed mid-run and restarted, a conversation of two runs in simulation, the
second from the world the first left, two people at ``chat`` on the one robot; and, behind
``slow``, sortings and stackings carried out in simulation, one or two instructions on every
built-in scene.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from contextlib import contextmanager
from pathlib import Path

import msgspec
import pytest

from common import keys
from common.client import NoReply, RemoteError
from common.messages import GroundRequest, SceneRequest, SynthRequest, Utterance, WorldQuery
from common.scenes import load_scene
from common.spec import Conjunct, Spec, Variable
from common.stack import StackRecord, is_running
from common.conversation import Conversation, DialogClient
from tests.chats import chats
from tests.conftest import stack_client
from tests.stacks import detached_stack, specrepair
from tests.waiting import wait_for

PAPER_SORTING = "Pick up the blue cube with your right hand"
SCENES = Path(__file__).parent / "scenes"
PAPER_STACKING = "Take the red cube"


PROBES = {
    "grounder": (keys.GROUND, lambda: GroundRequest(text="pick up the blue cube",
                                                    world=load_scene("sorting-01"))),
    "synth": (keys.SYNTHESIZE, lambda: SynthRequest(spec=Spec(
        inputs=[Variable(name="x", role="sensor")], outputs=[Variable(name="y", role="action")],
        conjuncts=[Conjunct(section="sys_liveness", formula="y")]))),
    # cell c1's keys: a query on the cell key's "*" reaches no cell (each answers its own only)
    "perception": (keys.at(keys.WORLD, "c1"), WorldQuery),
    "robot": (keys.at(keys.SCENE, "c1"), lambda: SceneRequest(op="get")),
}


@contextmanager
def running_stack(home: Path):
    """`specrepair up --detach` on a free port under ``home``, every service answering; down
    again on leaving."""
    with detached_stack(home) as up, stack_client(up.endpoint, home, "dialog") as client:  # the dialog asks them
        for name, (key, example) in PROBES.items():
            try:
                client.request(key, example(), timeout=60)
            except RemoteError:
                pass   # it answers ("no camera frame yet" is an answer)
            except NoReply as exc:
                pytest.fail(f"the {name} service of the stack does not answer: {exc}")
        yield {"endpoint": up.endpoint, "env": up.env, "home": home}


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    with running_stack(tmp_path_factory.mktemp("specrepair-e2e")) as running:
        yield running


@pytest.fixture
def own_stack(tmp_path):
    """A stack of its own, for a test that kills one of its services."""
    with running_stack(tmp_path) as running:
        yield running


def session(stack, scene: str, instruction: str, *extra: str, status: int = 0) -> dict:
    """The session's JSON; its exit status must be ``status`` (0: the task done, or a plan
    found with --no-execute; 2: the robot could not accept it)."""
    run = specrepair("session", "--scene", scene, "--instruction", instruction, "--json",
                     "--connect", stack["endpoint"], *extra, env=stack["env"], timeout=900)
    assert run.returncode == status, run.stderr
    return json.loads(run.stdout)


def robot_lines(result: dict) -> list[str]:
    return [line["text"] for line in result["transcript"] if line["speaker"] == "robot"]


def test_paper_sorting_case_asks_whether_the_blue_cube_remains_within_reach(stack):
    result = session(stack, "sorting-01", PAPER_SORTING, "--answer", "yes", "--no-execute")
    assert [p["text"] for p in result["prompts"]][:1] == [
        "Will the blue cube remain within reach?"]
    assert result["prompts"][0]["assumption"]["literals"] == {"observed_cube_blue": True}
    assert result["verdict"] == "realizable" and not result["executed"]
    assert "[ENV_LIVENESS]" in result["spec"]


def test_paper_stacking_case_asks_about_reach_and_the_block_on_top_in_one_question(stack):
    result = session(stack, "stacking-03", PAPER_STACKING, "--answer", "yes", "--no-execute")
    assert result["prompts"], robot_lines(result)
    assert result["prompts"][0]["text"] == (
        "Will the red cube remain within reach and will you remove the block on top of the "
        "red cube?")
    assert result["verdict"] == "realizable"


def test_no_to_every_question_ends_in_a_clear_refusal(stack):
    result = session(stack, "sorting-01", PAPER_SORTING, "--answer", "no", status=2)
    assert result["prompts"] and all(p["answer"] == "no" for p in result["prompts"])
    assert not result["executed"] and result["verdict"] == "unrealizable"
    assert robot_lines(result)[-1].startswith("I can't guarantee")


def test_an_unsatisfiable_instruction_is_explained_with_its_phrases(stack):
    # A drop with no pickup before it is unsatisfiable, as in the paper.
    result = session(stack, "sorting-02", "Drop it in the right bin", "--answer", "yes",
                     "--no-execute", status=2)
    assert result["verdict"] == "unsatisfiable", robot_lines(result)
    assert robot_lines(result)[-2] == (
        "I can't drop it in the right bin: you didn't ask me to pick anything up first.")
    assert not result["executed"] and not result["prompts"]


def test_an_instruction_it_cannot_understand_ends_the_session_with_status_2(stack):
    run = specrepair("session", "--scene", "sorting-02", "--instruction", "Pick up the green cube",
                     "--json", "--connect", stack["endpoint"], env=stack["env"], timeout=120)
    assert run.returncode == 2, run.stderr
    result = json.loads(run.stdout)
    assert result["problems"] == ["I don't see a green cube (you said 'the green cube')"]
    assert result["verdict"] is None and not result["executed"] and not result["prompts"]
    assert run.stderr.strip().splitlines()[-1] == (
        "specrepair session: the instruction was not understood: I don't see a green cube "
        "(you said 'the green cube')")


def test_garbage_and_an_unknown_session_get_clear_replies(stack):
    with stack_client(stack["endpoint"], stack["home"], "cli") as client, \
            DialogClient(client) as dialog:
        dialog.wait_for_dialog()
        dialog.utter("zxq blorp vvv")
        assert dialog.next_say(timeout=120).text == ("Sorry. I could not understand the instruction: "
                                                      "I know none of its words. Please tell me "
                                                      "again what to do.")
        dialog.utter("yes")
        assert dialog.next_say(timeout=30).text.startswith("There is no question")
        # it waits for another instruction, holding the one robot: let it go for the next test
        # (leaving the block would too; else it idles out after 5 minutes)
        dialog.end()


def test_a_spoken_instruction_and_spoken_answers_run_a_whole_session(stack):
    from services.dialog.speech_out import synthesize
    with stack_client(stack["endpoint"], stack["home"], "cli") as client, \
            DialogClient(client, "e2e-spoken") as dialog:
        dialog.wait_for_dialog(timeout=30)
        dialog.utter(audio_wav=synthesize(PAPER_SORTING, voice="en-us+f2"), scene="sorting-01",
                     execute=False)
        questions = []
        while True:
            say = dialog.next_say(timeout=300)
            if say.kind == "prompt":
                questions.append(say.text)
                dialog.utter(audio_wav=synthesize("yes it will", voice="en-us"))
            if say.kind == "done":
                break
    assert questions[:1] == ["Will the blue cube remain within reach?"]
    assert say.result.verdict == "realizable"
    said = [line.text for line in say.result.transcript if line.speaker == "user"]
    assert said == [PAPER_SORTING.lower()] + ["yes it will"] * len(questions)


@pytest.mark.slow
def test_chat_with_a_spoken_instruction_runs_a_whole_session(stack, tmp_path):
    from services.dialog.speech_out import synthesize
    wav = tmp_path / "instruction.wav"
    wav.write_bytes(synthesize(PAPER_SORTING, voice="en-us+f2"))
    run = subprocess.run([sys.executable, "-m", "services.cli", "chat", "--wav", str(wav),
                          "--scene", "sorting-01", "--quiet", "--connect", stack["endpoint"]],
                         env=stack["env"], input="yes\n\n", text=True, capture_output=True,
                         timeout=900)
    assert run.returncode == 0, run.stderr
    assert "robot: Will the blue cube remain within reach?" in run.stdout
    assert "robot: Done: the task is complete." in run.stdout, run.stdout


def test_two_chats_on_one_cell_the_second_is_told_its_place_and_served_once_the_first_ends(
        stack):
    """Two people at ``chat`` (real processes, stdin scripted) on the stack's one robot: the one
    who came first has it; the second is told "second in line", and is served, in its own
    scene, once the first's chat ended. (Two cells: ``test_two_chats``.)"""
    with chats(stack["endpoint"], stack["env"]) as start:
        first = start("sorting-01")
        assert "red" not in first.until("I see ")  # it holds the robot now, waiting for words
        second = start("sorting-02")
        assert second.until("All robots are busy") == \
            "All robots are busy; you are second in line."
        first.say(PAPER_SORTING, "yes", "")
        first.until("Done: the task is complete.")
        assert first.finish()[0] == 0
        second.until("The robot is free now; it's your turn.")
        assert "red cube" in second.until("I see ")  # its own scene loaded for it
        second.say(PAPER_SORTING, "yes", "")
        second.until("Done: the task is complete.")
        status, err = second.finish()
        assert status == 0, err
        assert not [line for line in first.lines if "in line" in line]


def test_a_robot_killed_mid_run_is_said_at_once_exit_1_and_up_restarts_it(own_stack):
    home, env, endpoint = own_stack["home"], own_stack["env"], own_stack["endpoint"]
    record = msgspec.json.decode((home / "run" / "stack.json").read_bytes(), type=StackRecord)
    (robot,) = [p for p in record.processes if p.name == "robot"]
    command = subprocess.Popen(
        [sys.executable, "-m", "services.cli", "session", "--scene", "sorting-01",
         "--instruction", PAPER_SORTING, "--answer", "yes", "--connect", endpoint],
        env=dict(env, PYTHONUNBUFFERED="1"), text=True, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE)
    try:
        lines = []
        for line in command.stdout:  # the conversation, as it comes
            lines.append(line.strip())
            if "you: yes" in lines and line.startswith("robot: Okay, I'll"):
                break  # the run starts now
        assert lines and lines[-1].startswith("robot: Okay, I'll"), lines
        os.kill(robot.pid, signal.SIGKILL)
        # Told at once, not after the run's limit of minutes.
        out, err = command.communicate(timeout=30)
    finally:
        command.kill()
    assert "robot: I lost the robot: it stopped responding." in out, out
    assert command.returncode == 1, err
    last = err.strip().splitlines()[-1]
    assert last.startswith("specrepair session: ") and last.endswith(
        "I lost the robot: it stopped responding."), last
    # The stack's `up` started it again: a new session works.
    wait_for(lambda: specrepair("status", "--connect", endpoint, env=env).returncode == 0,
             timeout=120, what="the robot to be restarted")
    result = session(own_stack, "sorting-01", PAPER_SORTING, "--answer", "yes", "--no-execute")
    assert result["verdict"] == "realizable"


def test_a_reference_that_fits_two_cubes_is_asked_about_before_anything_else(stack):
    result = session(stack, str(SCENES / "two-blue-sorting.json"),
                     "Put the blue cube in the left bin.", "--answer", "the one on your right",
                     "--answer", "yes", "--no-execute")
    first = robot_lines(result)[0]
    assert first.startswith("Which blue cube do you mean") and "left" in first \
        and "right" in first
    assert result["clarifications"][0]["chosen"] == "cube_blue_2"
    assert result["verdict"] == "realizable"
    assert "observed_cube_blue_2" in result["spec"]


@pytest.mark.slow
@pytest.mark.parametrize("scene,instruction,answer,expected", [
    ("two-blue-stacking.json", "Put the red cube on the blue cube.", "the one on your left",
     {"cube_red_1": ("on", "cube_blue_1")}),
    ("two-blue-sorting.json", "Put the blue cube in the left bin.", "the one on your right",
     {"cube_blue_2": ("in", "bin_left"), "cube_blue_1": ("in", None)}),
])
def test_the_answer_to_which_one_is_what_the_robot_does(stack, scene, instruction, answer,
                                                        expected):
    result = session(stack, str(SCENES / scene), instruction, "--answer", answer,
                     "--answer", "yes")
    assert robot_lines(result)[0].startswith("Which blue cube do you mean")
    assert result["executed"] and result["task_complete"], robot_lines(result)
    final = {o["id"]: o for o in result["final_world"]["objects"]}
    for cube, (relation, other) in expected.items():
        assert final[cube].get(relation) == other, final[cube]


def test_the_bottom_of_a_tower_needs_the_blocks_on_it_taken_off_first(stack):
    result = session(stack, str(SCENES / "tower-of-three.json"), "Pick up the bottom cube",
                     "--answer", "yes", "--no-execute")
    assert [p["text"] for p in result["prompts"]] == [
        "Will the bottom cube remain within reach and will you remove the blocks on top of the "
        "bottom cube?"]
    assert result["verdict"] == "realizable"


@pytest.mark.slow
def test_sorting_two_cubes_is_carried_out_in_simulation(stack, tmp_path):
    result = session(stack, "sorting-02",
                     "Put the blue cube in the right bin and put the red cube in the left bin",
                     "--answer", "yes", "--out", str(tmp_path))
    assert result["executed"] and result["task_complete"], robot_lines(result)
    final = {o["id"]: o for o in result["final_world"]["objects"]}
    assert final["cube_blue_1"].get("in") == "bin_right"
    assert final["cube_red_1"].get("in") == "bin_left"
    for name in ("transcript.json", "spec.structuredslugs", "controller.json", "controller.dot",
                 "report.html"):
        assert (tmp_path / name).stat().st_size > 0
    page = (tmp_path / "report.html").read_text()
    media = [p.name for p in tmp_path.iterdir() if p.suffix in (".webm", ".png")]
    assert media and all(f'src="{name}"' in page for name in media)
    assert "Put the blue cube in the right bin" in page


def test_a_conversation_goes_on_in_the_world_the_last_run_left(stack):
    """Two instructions through the Python API, in simulation: the second run starts with the
    red cube where the first one put it."""
    with stack_client(stack["endpoint"], stack["home"], "cli") as client:
        with Conversation(client, scene="sorting-02") as talk:
            first = talk.instruct("Put the red cube in the left bin").run(lambda q: "yes",
                                                                          within=600)
            second = talk.instruct("Put the blue cube in the right bin").run(lambda q: "yes",
                                                                           within=600)
    assert first.task_complete and second.task_complete, second.transcript
    assert first.scene == second.scene == "sorting-02"
    assert first.final_world.get("cube_red_1").in_ == "bin_left"
    final = second.final_world
    assert final.get("cube_red_1").in_ == "bin_left" and final.get("cube_blue_1").in_ == "bin_right"


@pytest.mark.slow
def test_the_person_takes_the_block_off_after_yes_and_the_stack_is_built(stack):
    result = session(stack, "stacking-03", "Take the red cube and put it on the green cube",
                     "--answer", "yes")
    assert result["prompts"] and result["prompts"][0]["answer"] == "yes"
    assert result["executed"] and result["task_complete"], robot_lines(result)
    final = {o["id"]: o for o in result["final_world"]["objects"]}
    assert final["cube_red_1"].get("on") == "cube_green_1"
    assert final.get("cube_blue_1", {}).get("on") != "cube_red_1"

# Instructions over all 16 scenes, answered "yes" (after which cube, where asked): each once failed in a way a unit test did not
# catch (a plan started in a world still settling, the person carrying off the robot's cube, a
# cube renamed in flight, two cubes named alike in a question).
SWEEP = [
    ("sorting-01", "Pick up the blue cube and drop it in the right bin"),
    ("sorting-02", "Put the red cube in the left bin and the blue cube in the right bin"),
    ("sorting-02", "Pick up the red cube with your left hand and drop it in the left bin"),
    ("sorting-03", "Put the blue cubes in the right bin and the red cube in the left bin"),
    ("sorting-03", "Put the red cube in the right bin"),
    ("sorting-04", "Put all the red cubes in the left bin"),
    ("sorting-04", "Put the blue cube on the right in the right bin"),
    ("sorting-05", "Put the red cube in the left bin and the blue cube in the right bin"),
    ("sorting-06", "Put both red cubes in the left bin"),
    ("sorting-06", "Put the blue cube in the right bin and both red cubes in the left bin"),
    ("sorting-07", "Put the blue cube in the right bin, then put the red cube in the left bin"),
    ("sorting-08", "Put the red cube closest to you in the left bin"),
    ("sorting-08", "Put the blue cubes in the right bin and the red cubes in the left bin"),
    ("stacking-01", "Put the red cube on the green cube"),
    ("stacking-02", "Take the green cube and put it on the blue cube"),
    ("stacking-02", "Take the green cube with your left hand and put it on the blue cube"),
    ("stacking-03", "Put the red cube on the green cube"),
    ("stacking-04", "Stack the blue cube on the red cube"),
    ("stacking-04", "Take the top cube and put it on the green cube"),
    ("stacking-05", "Put the blue cube on the red cube, then put the green cube on the blue cube"),
    ("stacking-06", "Put the green cube on the blue cube", "the one on your right"),
    ("stacking-06", "Put the red cube on the blue cube"),
    ("stacking-07", "Put the green cube on the blue cube"),
    ("stacking-08", "Put the red cube on the green cube"),
]


@pytest.mark.slow
@pytest.mark.parametrize("attempt", range(5))  # each must pass 5 times out of 5
@pytest.mark.parametrize("case", SWEEP, ids=lambda case: f"{case[0]}: {case[1]}")
def test_every_scene_carries_out_an_instruction_after_yes(stack, case, attempt):
    scene, instruction, *which = case  # answers to which cube is meant come before "yes"
    answers = [a for answer in which for a in ("--answer", answer)]
    result = session(stack, scene, instruction, *answers, "--answer", "yes")
    assert result["verdict"] == "realizable" and result["task_complete"], robot_lines(result)
    questions = [p["text"] for p in result["prompts"]]
    assert len(questions) == len(set(questions))
    assert not any("remain within reach and remain within reach" in q for q in questions)



def _watch_for_pickups():
    """The robot's statuses as they come, and an event set when a pickup begins: a list, the
    event, and the subscriber's callback."""
    import threading

    statuses, picking = [], threading.Event()

    def on_status(status) -> None:
        statuses.append(status)
        if status.state == "running" and status.message.startswith("pickup"):
            picking.set()
    return statuses, picking, on_status


def _ended(statuses, run_id: str, within: float = 30.0) -> list:
    """The statuses of the run ``run_id`` that end it, once one has come (``within`` seconds)."""
    import time

    deadline = time.monotonic() + within
    while True:
        ended = [s for s in list(statuses) if s.run_id == run_id and s.state != "running"]
        if ended or time.monotonic() > deadline:
            return ended
        time.sleep(0.05)


def _until_the_arm_picks(session, picking, within: float = 600) -> None:
    """Answer yes until the robot starts the run, then wait for its first pickup to begin."""
    from common.conversation import Question, Said

    for event in session.events(within):
        if isinstance(event, Question):
            session.answer("yes")
        elif isinstance(event, Said) and event.text.startswith("Okay, I'll"):
            break
    else:
        pytest.fail(f"the session ended before its run: {session.result.transcript}")
    assert picking.wait(300), "the robot never began its pickup"
    picking.clear()


def test_the_person_stops_a_run_and_the_conversation_goes_on_from_the_world_it_left(stack):
    """``Conversation.stop()`` while the arm moves: the robot ends that run at its next tick
    ("stopped"), the session ends "Stopped." (never "Done") as stopped; another stop, with no
    run going, is answered "Nothing is running."; a stop with another token and one straight to
    the robot with the command line's credential stop nothing; the next instruction runs from
    the world as the stop left it (the scene not loaded again) and is done."""
    from common.conversation import Said, outcome, new_session_token
    from common.messages import StopRequest

    (statuses, picking, on_status), epochs = _watch_for_pickups(), []

    with stack_client(stack["endpoint"], stack["home"], "cli") as client, \
            client.subscribe(keys.STATUS, on_status), \
            client.subscribe(keys.WORLD, lambda world: epochs.append(world.scene_epoch)), \
            Conversation(client, scene="sorting-02") as talk:
        first = talk.instruct("Put the red cube in the left bin")
        _until_the_arm_picks(first, picking)
        talk.stop()
        events = list(first.events(300))
        stopped = first.result
        assert events[-1].text.startswith("Stopped.") and "Done" not in events[-1].text
        assert stopped.stopped and stopped.executed and not stopped.task_complete
        assert outcome(stopped).status == 2
        assert stopped.final_world.get("cube_red_1").in_ is None   # it never got there
        # the robot's status and the dialog's "Stopped." are messages on two keys: under load
        # the status may come after the session has ended
        ended = _ended(statuses, stopped.run_id)
        assert [(s.state, s.message) for s in ended] == [("stopped", "stopped by the person")]
        talk.stop()   # nothing runs now
        said = first.next_event(60)
        assert isinstance(said, Said) and said.text == "Nothing is running."
        left_in = epochs[-1]
        seen_from = len(epochs)

        second = talk.instruct("Put the red cube in the left bin")
        _until_the_arm_picks(second, picking)
        stranger = client.publisher(keys.UTTERANCE)
        stranger(Utterance(session_id=second.id, token=new_session_token(), stop=True))
        with pytest.raises(NoReply):  # only the dialog may ask a robot to stop (the ACL)
            client.request(keys.at(keys.STOP, stopped.cell), StopRequest(
                run_id=f"{second.id}-1"), timeout=3)
        done = second.run(lambda q: "yes", within=600)
    assert done.task_complete and not done.stopped, done.transcript
    assert done.final_world.get("cube_red_1").in_ == "bin_left"
    assert set(epochs[seen_from:]) == {left_in}, "the scene was loaded again"
    assert not any(s.state == "stopped" for s in statuses if s.run_id == done.run_id)


def test_ctrl_c_in_chat_while_the_arm_moves_stops_the_run_and_chat_goes_on(stack):
    """Ctrl-C (SIGINT) while the robot works stops its run, chat says so and goes on with the
    next instruction; its input ending then, chat exits 2 (its last session stopped)."""
    import queue as queue_module
    import threading

    statuses, picking, on_status = _watch_for_pickups()
    with stack_client(stack["endpoint"], stack["home"], "cli") as client, \
            client.subscribe(keys.STATUS, on_status):
        chat = subprocess.Popen([sys.executable, "-m", "services.cli", "chat", "--scene",
                                 "sorting-02", "--quiet", "--connect", stack["endpoint"]],
                                env=stack["env"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        lines: queue_module.Queue = queue_module.Queue()
        threading.Thread(target=lambda: [lines.put(line) for line in chat.stdout],
                         daemon=True).start()

        def until(text: str) -> list[str]:
            seen = []
            while not (seen and text in seen[-1]):
                try:
                    seen.append(lines.get(timeout=300))
                except queue_module.Empty:   # what chat said and wrote, to know why
                    if chat.poll() is None:
                        chat.kill()
                    pytest.fail(f"no {text!r} from chat (exit {chat.wait(10)}); it said "
                                f"{seen!r}; on stderr: {chat.stderr.read()[-2000:]!r}")
            return seen

        try:
            chat.stdin.write("put the red cube in the left bin\nyes\n")
            chat.stdin.flush()
            until("robot: Okay, I'll put the red cube in the left bin.")
            assert picking.wait(300), "the robot never began its pickup"
            chat.send_signal(signal.SIGINT)
            said = until("robot: Stopped.")
            assert not any("Done" in line for line in said), said
            chat.stdin.close()   # no next instruction: chat ends
            assert chat.wait(60) == 2
        finally:
            if chat.poll() is None:
                chat.kill()
                chat.wait(10)
        assert "stopping the robot (Ctrl-C again ends chat)" in chat.stderr.read()
    assert [s.state for s in statuses if s.state != "running"][-1:] == ["stopped"]
