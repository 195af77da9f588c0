"""``specrepair bench perceive``: milliseconds per 640x480 frame, against the 15 ms goal and
against a reference measured in the same run on the same frames.

Frames of several built-in scenes are rendered once up front (rendering is the robot's cost,
not perception's). Each is perceived repeatedly by a Perceiver of its own, as the service does
with a stream (validation, plane fit, segmentation, tracking, world, sensors). The reference is
the cheapest pass any colour segmenter makes over such a frame — one ``cv2.cvtColor`` to HSV
and one ``cv2.inRange`` — so the ratio says how many such passes perception costs, which
carries across machines better than milliseconds do.

It lives in the command line, not beside perception, because it renders with the robot's camera
and a service never imports another one.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

import cv2
import numpy as np

from common.scenes import load_scene

GOAL_MS = 15.0
SCENES = ("sorting-04", "sorting-05", "sorting-08", "stacking-03", "stacking-05", "stacking-08")


def _percentile(samples: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(samples), q))


def _reference_pass(rgb: np.ndarray) -> None:
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    cv2.inRange(hsv, (100, 120, 40), (130, 255, 255))


def run_bench(rounds: int = 30, out: Callable[[str], None] = print) -> dict:
    """Median and p95 ms per frame of perception and of the reference pass, and the ratios."""
    from services.perception.core import Perceiver
    from services.perception.frames import frame_arrays_checked
    from services.robot.world_model import scene_frame  # heavy (MuJoCo): only when the bench runs

    out(f"rendering {len(SCENES)} scenes once ...")
    scenes = [load_scene(name) for name in SCENES]
    frames = [scene_frame(scene) for scene in scenes]
    perceivers = [Perceiver(scene) for scene in scenes]
    rgbs = [frame_arrays_checked(f)[0] for f in frames]
    for perceiver, frame in zip(perceivers, frames):
        perceiver.perceive(frame)            # warm-up: camera rays, OpenCV's first calls
    perception_ms, reference_ms = [], []
    # Interleaved per round so that drift of the machine hits both alike.
    for _ in range(rounds):
        for perceiver, frame, rgb in zip(perceivers, frames, rgbs):
            start = time.perf_counter()
            perceiver.perceive(frame)
            perception_ms.append((time.perf_counter() - start) * 1e3)
            start = time.perf_counter()
            _reference_pass(rgb)
            reference_ms.append((time.perf_counter() - start) * 1e3)
    median = statistics.median(perception_ms)
    reference = statistics.median(reference_ms)
    result = {
        "frames": len(perception_ms),
        "width": frames[0].width,
        "height": frames[0].height,
        "median_ms": round(median, 3),
        "p95_ms": round(_percentile(perception_ms, 95), 3),
        "goal_ms": GOAL_MS,
        "ratio_to_goal": round(median / GOAL_MS, 3),
        "reference": "cv2.cvtColor(RGB2HSV) + cv2.inRange on the same frames",
        "reference_median_ms": round(reference, 3),
        "ratio_to_reference": round(median / reference, 2),
        "meets_goal": median <= GOAL_MS,
    }
    out(f"perceive: median {result['median_ms']} ms, p95 {result['p95_ms']} ms per "
        f"{result['width']}x{result['height']} frame over {result['frames']} frames; "
        f"{result['ratio_to_goal']}x the {GOAL_MS:g} ms goal; "
        f"{result['ratio_to_reference']}x the reference ({result['reference_median_ms']} ms)")
    return result
