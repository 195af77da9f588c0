"""A run's recording is its session's (issue 29, finding 10): the run id is the session id plus
``-1`` and the session id is in every broadcast ``done``, so any holder of the ``cli``
credential could fetch any run's video. The dialog now hands the robot the SHA-256 of the
session's token with the run, the robot keeps it with the recording, and serves the recording
only to a request with that token. Through the real ``session --out`` command, the real dialog
service and the robot's real recording module, and a stranger as a client on the bus."""

from __future__ import annotations

import os
import threading

import pytest

from common import keys
from common.client import BusClient, RemoteError
from common.config import client_config
from common.messages import ExecuteReply, RecordingRequest, RobotStatus, SceneReply
from common.runner import Service, ServiceError
from common.scenes import load_scene
from services.cli import main
from services.dialog.service import build
from services.dialog.store import SessionStore
from services.dialog.tests.fakes import seen_after
from services.dialog.tests.test_clarify import PICK, blue_cubes, case, picked
from services.dialog.tests.test_service import fake_services
from services.robot import recording
from tests.conftest import dialog_on_fake_stack
from tests.stand_in_robot import answer_leases

PNG = b"\x89PNG the final picture"


def recording_robot(fake, root) -> Service:
    """The fake robot, recording each run with the robot's own recording module."""
    robot = Service("robot")
    answer_leases(robot)
    robot.queryable(keys.SCENE)(lambda request: SceneReply(scene=load_scene(request.name)))
    status = robot.publisher(keys.STATUS)

    def execute(request):
        if request.record:
            recorder = recording.start_recording(root, request.run_id, 64, 48,
                                                 token_hash=request.token_hash)
            recorder.close()
            (root / request.run_id / f"{request.run_id}.png").write_bytes(PNG)

        def finish():
            fake.perceived.append(seen_after(fake.perceived[-1].world, request))
            status(RobotStatus(run_id=request.run_id, state="done", sim_time=9.0,
                               final_world=fake.scene))
        threading.Timer(0.05, finish).start()
        return ExecuteReply(accepted=True, run_id=request.run_id)

    def on_recording(request):
        try:
            return recording.answer(root, request)
        except recording.RecordingError as exc:
            raise ServiceError("refused", str(exc)) from None
    robot.queryable(keys.EXECUTE)(execute)
    robot.queryable(keys.RECORDING)(on_recording)
    return robot


@pytest.fixture
def recorded_session(tmp_path, capsys):
    _, fake, _ = case([blue_cubes(2, 5)], picked((2, 5)))
    dialog = build(speech=False, store=SessionStore(tmp_path / "sessions.sqlite"))
    root = tmp_path / "recordings"
    out = tmp_path / "out"
    with dialog_on_fake_stack(dialog, fake_services(fake),
                              robot=recording_robot(fake, root)) as endpoint:
        status = main(["session", "--scene", "sorting-03", "--instruction", PICK,
                       "--answer", "the one on your left", "--answer", "yes",
                       "--out", str(out), "--connect", endpoint])
        err = capsys.readouterr().err
        assert status == 0, err
        runs = os.listdir(root)
        assert len(runs) == 1
        with BusClient(client_config([endpoint])) as stranger:
            yield out, runs[0], stranger, root


def test_the_session_itself_gets_its_recording(recorded_session):
    out, run_id, _, root = recorded_session
    assert (out / f"{run_id}.png").read_bytes() == PNG
    assert len((root / run_id / recording.OWNER_FILE).read_text()) == 64
    assert recording.OWNER_FILE not in os.listdir(out)  # the owner is never served


@pytest.mark.parametrize("token", [None, "a" * 43])
def test_a_stranger_with_the_cli_credential_gets_no_recording(recorded_session, token):
    _, run_id, stranger, _ = recorded_session
    for request in (RecordingRequest(run_id=run_id, token=token),
                    RecordingRequest(run_id=run_id, name=f"{run_id}.png", token=token)):
        with pytest.raises(RemoteError, match="no recording of run"):
            stranger.request(keys.RECORDING, request, timeout=10)


def test_a_run_recorded_for_a_session_without_a_token_stays_open(tmp_path):
    """(A client older than tokens started it: the recording is served as before.)"""
    recorder = recording.start_recording(tmp_path, "old-1", 64, 48, token_hash=None)
    recorder.close()
    (tmp_path / "old-1" / "old-1.png").write_bytes(PNG)
    reply = recording.answer(tmp_path, RecordingRequest(run_id="old-1", name="old-1.png"))
    assert reply.data == PNG
