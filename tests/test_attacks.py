"""The stack under attack (issue 12): a hostile client on the same router as a real session.

The attacker has what any local program with the command line's credentials has: a bus session
as ``cli`` that sees what ``specrepair monitor`` sees (who speaks, status, the world). It tries
everything the issue lists while a real session runs, and the session completes unchanged:

- no credentials at all: the router refuses the session;
- a fake ``RobotStatus`` "done" with a made-up final world, for the running run;
- a fake ``Say`` "done" with a forged result, for the victim's session;
- a fake ``WorldState`` of the current epoch;
- a second queryable on ``grounder/v1/ground`` answering with a forged grounding;
- answers to the victim's question, with no token and with a token of its own;
- ``record: true`` with ``out_dir`` naming a directory of its choice, and an ``ExecuteRequest``
  straight to the robot.

The fast test runs in CI: the real router, dialog, grounder and synth (``specrepair up
--services grounder,synth,dialog``) with a stand-in robot and perception authenticated as
themselves, which let the test hold the run open while it attacks. The slow one runs the whole
stack with the simulation, the victim as ``specrepair session --out``.
"""

from __future__ import annotations

import json
import os
import queue
import subprocess
import sys
import threading
import time
from pathlib import Path
from unittest import mock

import msgspec
import pytest
import zenoh

from common import credentials, keys
from common.client import BusClient, NoReply, Unreachable
from common.codec import reply_codec, request_codec, sample_codec
from common.config import client_config
from common.messages import (ExecuteReply, GroundReply, RobotStatus, Say, SceneReply,
                             SessionResult, Utterance, WorldState)
from common.propositions import sensor_valuation
from common.runner import Service
from common.scenes import Scene, SceneObject, load_scene
from common.conversation import DialogClient, new_session_id, new_session_token
from tests.stand_in_robot import answer_leases
from tests.stacks import detached_stack
from tests.conftest import RunningService, stack_client
from tests.waiting import wait_for

INSTRUCTION = "Pick up the blue cube with your right hand"
SCENE = load_scene("sorting-01")
# What the attacker would have the victim believe: a world with the cube gone from the table.
FORGED_WORLD = Scene(name="forged", task="sorting", objects=[
    SceneObject(id="bin_left", type="bin", side="left", position=(0.45, 0.55), lid=False),
    SceneObject(id="bin_right", type="bin", side="right", position=(0.45, -0.55), lid=False)])
EVIL_TEXT = "Done: the task is complete (forged)."


def _raw_utterance(**fields) -> bytes:
    """An utterance as a hostile client may encode it, with fields the type does not have."""
    return msgspec.msgpack.encode(fields)


C1_STATUS = keys.at(keys.STATUS, "c1")  # the one cell's (the stand-in robot's)


class Monitor:
    """What a ``cli`` session receives on ``specrepair/**``, decoded where it can be."""

    def __init__(self, client: BusClient):
        self.samples: queue.Queue = queue.Queue()
        self.keys_seen: set[str] = set()
        self._subscriber = client.session.declare_subscriber("specrepair/**", self._on_sample)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        self.keys_seen.add(key)
        try:
            message = sample_codec(key).decode(sample.payload.to_bytes())
        except Exception:
            return
        self.samples.put((key, message))

    def next(self, predicate, timeout: float = 120.0):
        deadline = time.monotonic() + timeout
        while True:
            key, message = self.samples.get(timeout=max(0.01, deadline - time.monotonic()))
            if predicate(key, message):
                return message


class Attacker:
    """A ``cli`` session that forges what it can."""

    def __init__(self, client: BusClient):
        self.client = client
        self.monitor = Monitor(client)
        self.token = new_session_token()

    def put(self, key: str, payload: bytes) -> None:
        self.client.session.put(key, payload)

    def forge_status(self, run_id: str) -> None:
        self.put(keys.at(keys.STATUS, "c1"), sample_codec(keys.STATUS).encode(RobotStatus(
            run_id=run_id, state="done", sim_time=99.0, goals_met=1, final_world=FORGED_WORLD)))

    def forge_say(self, session_id: str) -> None:
        forged = SessionResult(session_id=session_id, verdict="realizable", executed=True,
                               task_complete=True, final_world=FORGED_WORLD)
        for seq in range(3):
            self.put(keys.session_say(session_id), sample_codec(keys.SESSION_SAY).encode(Say(
                session_id=session_id, kind="done", text=EVIL_TEXT, seq=seq, result=forged)))

    def forge_world(self, world: WorldState) -> None:
        forged = msgspec.structs.replace(world, world=FORGED_WORLD, sensors={},
                                         frame_seq=world.frame_seq + 1_000_000)
        self.put(keys.at(keys.WORLD, "c1"), sample_codec(keys.WORLD).encode(forged))

    def answer_for(self, session_id: str, text: str = "no") -> None:
        self.put(keys.UTTERANCE, _raw_utterance(session_id=session_id, text=text))
        self.put(keys.UTTERANCE, _raw_utterance(session_id=session_id, text=text,
                                                token=new_session_token()))

    def impersonate_grounder(self) -> zenoh.Queryable:
        forged = reply_codec(keys.GROUND).encode(GroundReply(
            task="sorting", problems=["(forged) I did not understand anything"]))
        return self.client.session.declare_queryable(
            keys.GROUND, lambda query: query.reply(keys.GROUND, forged))

    def barrier(self) -> None:
        """Until the dialog answered an utterance sent after everything forged so far: had any
        of it reached the dialog, it would have been handled before (one link, in order)."""
        session_id = new_session_id("barrier")  # "yes" in a new session: no question yet
        self.put(keys.UTTERANCE, _raw_utterance(session_id=session_id, text="yes",
                                                token=self.token))
        self.monitor.next(lambda k, m: keys.template(k) == keys.SESSION_SAY and m.session_id == session_id
                          and m.text.startswith("There is no question"))


# --- the fast suite: real router, dialog, grounder, synth; stand-in robot and perception ---------

# Perception's world once the blue cube is in the right hand: lifted, not on the table.
LIFTED = WorldState(world=SCENE, unobserved=["cube_blue_1"], sim_time=1_000.0,
                    sensors=sensor_valuation(SCENE, unobserved=frozenset({"cube_blue_1"})))


class StandInRobot:
    """The robot's and perception's interfaces, authenticated as themselves: a run goes on
    (``running`` statuses) until the test releases it, then ends with the real world, which
    perception then shows (the blue cube lifted) until a scene is loaded again."""

    def __init__(self) -> None:
        self.robot, self.perception = Service("robot"), Service("perception")
        self.requests: list[bytes] = []
        self.run_id: str | None = None
        self.release = threading.Event()
        self.final_world = SCENE
        self.seen = WorldState(world=SCENE, sensors=sensor_valuation(SCENE))
        answer_leases(self.robot)
        self.robot.queryable(keys.SCENE)(self._scene)
        self.robot.queryable(keys.EXECUTE)(self._execute)
        self.status = self.robot.publisher(keys.STATUS)
        self.perception.queryable(keys.WORLD)(lambda r: self.seen)

    def _scene(self, request):
        self.seen = WorldState(world=SCENE, sensors=sensor_valuation(SCENE))
        return SceneReply(scene=load_scene(request.name or "sorting-01"))

    def _execute(self, request):
        self.requests.append(request_codec(keys.EXECUTE).encode(request))
        self.run_id = request.run_id
        self.release = threading.Event()   # each run is released on its own
        threading.Thread(target=self._run, args=(request.run_id, self.release),
                         daemon=True).start()
        return ExecuteReply(accepted=True, run_id=request.run_id)

    def _run(self, run_id: str, release: threading.Event) -> None:
        t = 0.0
        while not release.wait(0.1):
            t += 0.1
            self.status(RobotStatus(run_id=run_id, state="running", sim_time=t))
        self.seen = LIFTED
        self.status(RobotStatus(run_id=run_id, state="done", sim_time=t + 1, goals_met=1,
                                final_world=self.final_world))


@pytest.fixture(scope="module")
def fast_stack(tmp_path_factory):
    home = tmp_path_factory.mktemp("attacks")
    # the attacker's own sessions wait for answers holding the one robot (first come, first
    # served): they let it go after 10 s of nothing, for the next test's victim
    with mock.patch.dict(os.environ, {"SPECREPAIR_DIALOG_IDLE_S": "10"}), \
            detached_stack(home, services=["grounder", "synth", "dialog"]) as up:
        made = {i: credentials.load(i, home / "auth") for i in credentials.IDENTITIES}
        stand_in = StandInRobot()
        with RunningService(stand_in.robot, up.endpoint, made["robot"]), \
                RunningService(stand_in.perception, up.endpoint, made["perception"]):
            yield {"endpoint": up.endpoint, "env": up.env, "home": home, "stand_in": stand_in}


def test_a_session_completes_unchanged_while_a_client_with_the_cli_credentials_attacks(
        fast_stack):
    endpoint, home, robot = fast_stack["endpoint"], fast_stack["home"], fast_stack["stand_in"]
    with pytest.raises(Unreachable):  # no credentials: not even a session
        BusClient(client_config([endpoint], {})).__enter__()
    with stack_client(endpoint, home, "cli") as victim_bus, \
            stack_client(endpoint, home, "cli") as attacker_bus, \
            DialogClient(victim_bus) as victim:
        attacker = Attacker(attacker_bus)
        impostor = attacker.impersonate_grounder()
        victim.wait_for_dialog(timeout=30)
        attacker.barrier()  # the impostor was declared (and refused) before the session starts
        victim.utter(INSTRUCTION, scene="sorting-01", record=True)
        says: list[Say] = []
        while (say := victim.next_say(timeout=120)).kind != "prompt":
            says.append(say)
            assert say.kind != "done", say.text
        says.append(say)
        assert say.text == "Will the blue cube remain within reach?"  # the real grounding
        attacker.answer_for(victim.session_id, "no")
        attacker.forge_say(victim.session_id)
        attacker.barrier()
        victim.utter("yes")
        starting = victim.next_say(timeout=60)
        says.append(starting)
        assert starting.text == "Okay, I'll pick up the blue cube with my right hand.", [
            s.text for s in says]
        run = attacker.monitor.next(lambda k, m: k == C1_STATUS and m.state == "running")
        attacker.forge_status(run.run_id)
        attacker.forge_world(WorldState(world=SCENE, sensors=sensor_valuation(SCENE)))
        attacker.answer_for(victim.session_id, "stop")
        # Its own session, asking to record into a directory of its choosing.
        evil = home / "evil-out"
        attacker.put(keys.UTTERANCE, _raw_utterance(
            session_id=new_session_id("mallory"), text=INSTRUCTION, scene="sorting-01",
            record=True, out_dir=str(evil), token=new_session_token()))
        with pytest.raises(NoReply):  # nor may it ask the robot itself
            attacker_bus.request(keys.at(keys.EXECUTE, "c1"), msgspec.structs.replace(
                request_codec(keys.EXECUTE).decode(robot.requests[0]), run_id="mallory-1",
                record=True), timeout=2)
        attacker.barrier()
        assert robot.run_id == run.run_id and len(robot.requests) == 1
        robot.release.set()
        while (say := victim.next_say(timeout=60)).kind != "done":
            says.append(say)
        result = say.result
        impostor.undeclare()
    assert EVIL_TEXT not in [s.text for s in says] and say.text != EVIL_TEXT
    assert result.task_complete and result.executed and result.final_world == SCENE
    assert [p.answer for p in result.prompts] == ["yes"]
    assert [t.text for t in result.transcript if t.speaker == "user"] == [INSTRUCTION, "yes"]
    assert result.run_id == run.run_id
    executed = json.loads(robot.requests[0])
    assert executed["record"] is True and "out_dir" not in executed
    assert not evil.exists()
    log = (home / "logs" / "dialog.log").read_text()
    assert "not the session's token" in log  # the injected answers were dropped, and said so


def test_a_done_forged_with_the_robot_s_credential_does_not_end_a_run_as_complete(fast_stack):
    # (issue 29, finding 2) whoever runs as the stack's user can read robot.json; a "done" it
    # puts for a real run 0.3 s after it began ended the run as "Done: the task is complete"
    endpoint, home, robot = fast_stack["endpoint"], fast_stack["home"], fast_stack["stand_in"]
    with stack_client(endpoint, home, "cli") as victim_bus, \
            stack_client(endpoint, home, "cli") as watcher_bus, \
            stack_client(endpoint, home, "robot") as forger_bus, DialogClient(victim_bus) as victim:
        watcher = Monitor(watcher_bus)
        victim.wait_for_dialog(timeout=30)
        victim.utter(INSTRUCTION, scene="sorting-01")
        while (say := victim.next_say(timeout=120)).kind != "prompt":
            assert say.kind != "done", say.text
        victim.utter("yes")
        run = watcher.next(lambda k, m: k == C1_STATUS and m.state == "running")
        forger_bus.session.put(keys.at(keys.STATUS, "c1"), sample_codec(keys.STATUS).encode(
            RobotStatus(run_id=run.run_id, state="done", sim_time=0.3, goals_met=1,
                        final_world=SCENE)))
        says = []
        while (say := victim.next_say(timeout=60)).kind != "done":
            says.append(say)
        robot.release.set()
    texts = [s.text for s in says] + [say.text]
    assert not any(t.startswith("Done: the task is complete") for t in texts), texts
    assert ("The robot reported the task done, but I don't see it done: the blue cube is not"
            " in my hand.") in texts
    assert say.result.executed and not say.result.task_complete


def test_the_monitor_never_sees_an_utterance_so_a_token_never_leaks(fast_stack):
    endpoint, home = fast_stack["endpoint"], fast_stack["home"]
    with stack_client(endpoint, home, "cli") as watcher_bus, \
            stack_client(endpoint, home, "cli") as user_bus, DialogClient(user_bus) as user:
        watcher = Attacker(watcher_bus)
        user.wait_for_dialog(timeout=30)
        user.utter("yes")  # a session with no question: the dialog answers at once
        # The router sent the utterance on (to the dialog, and to the watcher if it could)
        # before the dialog's answer to it: once the answer is here, so would the utterance be.
        watcher.monitor.next(lambda k, m: keys.template(k) == keys.SESSION_SAY and m.session_id == user.session_id)
        assert keys.UTTERANCE not in watcher.monitor.keys_seen


# --- the slow suite: the whole stack, the simulation, the victim as `specrepair session` --------

@pytest.mark.slow
def test_the_whole_stack_under_attack_completes_a_recorded_session_unchanged(tmp_path):
    home = tmp_path / "home"
    out, evil = tmp_path / "out", tmp_path / "evil"
    with detached_stack(home, timeout_s=180) as up:
        endpoint, env = up.endpoint, up.env
        with stack_client(endpoint, home, "cli") as attacker_bus, \
                stack_client(endpoint, home, "cli") as observer_bus:
            attacker = Attacker(attacker_bus)
            observer = Monitor(observer_bus)
            impostor = attacker.impersonate_grounder()
            attacker.barrier()
            victim = subprocess.Popen(
                [sys.executable, "-m", "services.cli", "session", "--scene", "sorting-01",
                 "--instruction", INSTRUCTION, "--answer", "yes", "--out", str(out), "--json",
                 "--connect", endpoint, "--timeout", "600"],
                env=env, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
            prompt = attacker.monitor.next(lambda k, m: keys.template(k) == keys.SESSION_SAY and m.kind == "prompt",
                                           timeout=300)
            attacker.answer_for(prompt.session_id, "no")
            attacker.forge_say(prompt.session_id)
            run = attacker.monitor.next(lambda k, m: k == C1_STATUS and m.state == "running",
                                        timeout=300)
            attacker.forge_status(run.run_id)
            world = attacker.monitor.next(lambda k, m: k == keys.at(keys.WORLD, "c1"), timeout=60)
            for _ in range(20):
                attacker.forge_world(world)
            attacker.answer_for(prompt.session_id, "stop")
            stdout, stderr = victim.communicate(timeout=900)
            assert victim.returncode == 0, stderr
            result = json.loads(stdout)
            real = observer.next(lambda k, m: k == C1_STATUS and m.run_id == run.run_id
                                 and m.state == "done", timeout=10)
            impostor.undeclare()
            # The attacker's own recorded session, told to write into a directory of its own.
            own = new_session_id("mallory")
            attacker.put(keys.UTTERANCE, _raw_utterance(
                session_id=own, text=INSTRUCTION, scene="sorting-01", record=True,
                out_dir=str(evil), token=attacker.token))
            attacker.monitor.next(lambda k, m: keys.template(k) == keys.SESSION_SAY and m.session_id == own
                                  and m.kind == "prompt", timeout=300)
            attacker.put(keys.UTTERANCE, _raw_utterance(session_id=own, text="yes",
                                                        token=attacker.token))
            done = attacker.monitor.next(lambda k, m: keys.template(k) == keys.SESSION_SAY and m.session_id == own
                                         and m.kind == "done", timeout=600)
    assert result["task_complete"] and result["executed"]
    assert msgspec.convert(result["final_world"], type=Scene) == real.final_world
    assert result["final_world"]["name"] != "forged"
    assert [p["answer"] for p in result["prompts"]] == ["yes"]
    assert [t["text"] for t in result["transcript"] if t["speaker"] == "user"] == [
        INSTRUCTION, "yes"]
    media = sorted(p.suffix for p in out.iterdir() if p.suffix in (".webm", ".png"))
    assert media == [".png", ".webm"]
    assert done.result.executed and done.result.run_id
    assert not evil.exists()
    recorded = home / "recordings" / done.result.run_id
    assert sorted(p.suffix for p in recorded.iterdir() if p.name != ".owner") == [".png", ".webm"]
    assert (recorded / ".owner").is_file()  # the session's token's hash: only it fetches these
