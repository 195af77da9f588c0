"""``session --out`` copies the recording itself: the robot serves its files over
``robot/<cell>/v2/recording`` and the command line writes them into ``--out``, chunk by chunk."""

from __future__ import annotations

import os

import pytest

from common import keys
from common.messages import RECORDING_CHUNK_BYTES, RecordedFile, RecordingReply
from common.runner import Service, ServiceError
from common.recordings import RecordingUnavailable, fetch_recording
from services.robot import recording


def _robot(root) -> Service:
    robot = Service("robot")

    @robot.queryable(keys.RECORDING)
    def on_recording(request):
        try:
            return recording.answer(root, request)
        except recording.RecordingError as exc:
            raise ServiceError("refused", str(exc)) from None
    return robot


def test_every_file_of_the_run_is_copied_whole(serve, client, tmp_path):
    root, out = tmp_path / "robot", tmp_path / "out"
    (root / "run-7").mkdir(parents=True)
    out.mkdir()
    video = os.urandom(2 * RECORDING_CHUNK_BYTES + 123)  # three chunks
    (root / "run-7" / "run-7.mp4").write_bytes(video)
    (root / "run-7" / "run-7.png").write_bytes(b"\x89PNG tiny")
    with serve(_robot(root)):
        written = fetch_recording(client, "run-7", out)
        assert sorted(p.name for p in written) == ["run-7.mp4", "run-7.png"]
        assert (out / "run-7.mp4").read_bytes() == video
        assert sorted(os.listdir(out)) == ["run-7.mp4", "run-7.png"]  # no temporary left
        with pytest.raises(RecordingUnavailable, match="no recording of run 'run-8'"):
            fetch_recording(client, "run-8", out)


def test_a_robot_that_answers_for_another_file_is_not_believed(serve, client, tmp_path):
    robot = Service("robot")

    @robot.queryable(keys.RECORDING)
    def on_recording(request):
        if request.name is None:
            return RecordingReply(run_id=request.run_id, files=[
                RecordedFile(name="a.png", size=4)])
        return RecordingReply(run_id=request.run_id, name="b.png", size=4, data=b"abcd")
    with serve(robot):
        with pytest.raises(RecordingUnavailable, match="not a.png"):
            fetch_recording(client, "run-1", tmp_path)
    assert os.listdir(tmp_path) == []
