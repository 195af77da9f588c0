"""The robot's recordings stay in its own directory: run ids that are not plain names are
refused, links are never followed, files are served in bounded chunks, old runs are pruned."""

from __future__ import annotations

import os

import numpy as np
import pytest

from common.messages import RECORDING_CHUNK_BYTES, RecordingRequest
from services.robot import recording
from services.robot.recording import RecordingError


@pytest.mark.parametrize("run_id", ["..", ".", ".hidden", "a/b", "../../etc", "", "a" * 129])
def test_a_run_id_that_is_not_a_plain_name_names_no_recording(tmp_path, run_id):
    with pytest.raises(RecordingError, match="cannot name a recording"):
        recording.run_directory(tmp_path, run_id)
    with pytest.raises(RecordingError):
        recording.start_recording(tmp_path, run_id, 8, 8)


def test_a_recording_is_made_under_the_root_and_served_in_chunks(tmp_path):
    root = tmp_path / "recordings"
    recorder = recording.start_recording(root, "cli-abc-1", 32, 24)
    for shade in range(5):
        recorder.add(np.full((24, 32, 3), shade * 40, dtype=np.uint8))
    recorder.close()
    assert (root / "cli-abc-1").stat().st_mode & 0o777 == 0o700
    listing = recording.answer(root, RecordingRequest(run_id="cli-abc-1"))
    assert [f.name for f in listing.files] == ["cli-abc-1.png", "cli-abc-1.webm"]
    png = root / "cli-abc-1" / "cli-abc-1.png"
    whole = recording.answer(root, RecordingRequest(run_id="cli-abc-1", name=png.name))
    assert whole.data == png.read_bytes() and whole.size == png.stat().st_size
    tail = recording.read_chunk(root, "cli-abc-1", png.name, 10, limit=7)
    assert tail.data == png.read_bytes()[10:17] and tail.offset == 10
    big = root / "cli-abc-1" / "big.bin"
    big.write_bytes(os.urandom(RECORDING_CHUNK_BYTES + 5))
    first = recording.read_chunk(root, "cli-abc-1", "big.bin", 0)
    assert len(first.data) == RECORDING_CHUNK_BYTES and first.size == RECORDING_CHUNK_BYTES + 5
    with pytest.raises(RecordingError, match="past the end"):
        recording.read_chunk(root, "cli-abc-1", "big.bin", RECORDING_CHUNK_BYTES + 6)


def test_links_out_of_the_directory_are_never_followed(tmp_path):
    root, outside = tmp_path / "recordings", tmp_path / "outside"
    (root / "run-1").mkdir(parents=True)
    outside.mkdir()
    (outside / "secret.txt").write_text("not the robot's")
    os.symlink(outside / "secret.txt", root / "run-1" / "secret.txt")
    os.symlink(outside, root / "run-2")
    assert recording.list_files(root, "run-1") == []
    with pytest.raises(RecordingError, match="no recorded file"):
        recording.read_chunk(root, "run-1", "secret.txt", 0)
    with pytest.raises(RecordingError, match="no recording"):
        recording.list_files(root, "run-2")
    with pytest.raises(RecordingError, match="no recording"):
        recording.read_chunk(root, "run-2", "secret.txt", 0)
    with pytest.raises(RecordingError, match="no recording"):
        recording.list_files(root, "run-3")
    recorder = recording.start_recording(root, "run-2", 8, 8)  # the link is replaced, not used
    recorder.close()
    assert not (root / "run-2").is_symlink() and sorted(os.listdir(outside)) == ["secret.txt"]


def test_only_the_newest_runs_are_kept(tmp_path):
    for i in range(5):
        (tmp_path / f"run-{i}").mkdir()
        os.utime(tmp_path / f"run-{i}", (1_000 + i, 1_000 + i))
    assert sorted(recording.prune(tmp_path, keep=2)) == ["run-0", "run-1", "run-2"]
    assert sorted(os.listdir(tmp_path)) == ["run-3", "run-4"]
