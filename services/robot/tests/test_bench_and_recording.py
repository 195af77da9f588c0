"""The benchmark's two-cube sort completes, with camera frames, and a run records a video."""

from __future__ import annotations

import cv2

from common.scenes import load_scene
from services.robot.bench import run_sort
from services.robot.camera_hook import CameraHook, rgb_of
from services.robot.recording import Recorder
from services.robot.simulation import Simulation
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
