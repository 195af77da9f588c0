"""The benchmark's two-cube sort completes, with camera frames, and a run records a video."""

from __future__ import annotations

import logging

import cv2
import numpy as np
import pytest

from common.messages import ExecuteRequest
from common.scenes import load_scene
from services.robot.bench import run_sort
from services.robot.camera_hook import CameraHook, rgb_of
from services.robot.recording import Recorder
from services.robot.simulation import Simulation
from services.robot.tests.test_executor import BINDINGS, one_cube_sort
from services.robot.video import VIDEO_HEIGHT, VIDEO_WIDTH, RunVideo
from services.robot.world_model import World


def test_the_two_cube_sort_of_the_benchmark_completes():
    result = run_sort()
    assert result["state"] == "done", result["message"]
    assert result["sorted"]
    assert result["frames"] >= int(result["sim_seconds"] * 5) - 1


def test_recording_writes_a_playable_video_and_a_png(tmp_path):
    sim = Simulation(World(load_scene("sorting-02")))
    camera = CameraHook(sim)
    recorder = Recorder(tmp_path, "run", 640, 480)
    camera.add_consumer("video", 10.0, lambda f: recorder.add(rgb_of(f)))
    sim.advance(1.0)
    recorder.close()
    camera.close()
    video = cv2.VideoCapture(str(recorder.video_path))
    count = 0
    while video.read()[0]:
        count += 1
    assert count == recorder.frames >= 10
    assert cv2.imread(str(recorder.png_path)).shape == (480, 640, 3)


def test_a_frame_of_another_size_is_refused_and_the_video_stays_whole(tmp_path):
    recorder = Recorder(tmp_path, "run", 64, 48)
    recorder.add(np.zeros((48, 64, 3), np.uint8))
    with pytest.raises(ValueError, match="a frame of 640x480 in a video of 64x48"):
        recorder.add(np.zeros((480, 640, 3), np.uint8))
    recorder.add(np.full((48, 64, 3), 200, np.uint8))
    recorder.close()
    video = cv2.VideoCapture(str(recorder.video_path))
    frames = []
    while (read := video.read())[0]:
        frames.append(read[1])
    assert len(frames) == recorder.frames == 2
    assert frames[-1].mean() > 150     # the frames in the order they came


def test_a_video_that_cannot_be_written_ends_the_recording_not_the_run(tmp_path, caplog):
    scene = load_scene("sorting-01")
    sim = Simulation(World(scene))
    camera = CameraHook(sim)
    recorder = Recorder(tmp_path, "run", VIDEO_WIDTH, VIDEO_HEIGHT)

    class FullDisk:
        def write(self, frame):
            raise OSError("No space left on device")

        def release(self):
            pass

    # the encoder swapped for one that finds the disk full (a private name, on purpose: a full
    # disk cannot be made here without mounting a file system)
    recorder._writer = FullDisk()
    video = RunVideo(sim, camera, recorder, ExecuteRequest(run_id="run", controller=one_cube_sort(),
                                                     bindings=BINDINGS), scene)
    with caplog.at_level(logging.ERROR):
        sim.advance(1.0)       # the simulation runs on
        video.close()
    camera.close()
    assert "No space left on device" in caplog.text
    assert not any(hook.name == "video" for hook in sim.hooks)
