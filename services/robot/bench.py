"""``specrepair bench sim``: simulated time over wall time while executing a sorting task.

The task: sorting-02 (a red and a blue cube), run by a hand-written controller (blue into the
right bin, red into the left), with the overhead camera rendering 640x480 RGB-D frames at 5 Hz
of simulated time as the service does. Sensors and targets come from the simulator here (no perception
service runs in the benchmark). It runs twice: without recording (the reference), and recording
as a run with ``record`` does (the viewer rendered at the video's 10 frames a second, composed
with the overhead inset and captions, and encoded). Goal, with recording on: at least 2x real
time on 2 cores, and the whole two-cube sort within 60 s of wall time. Beside wall time it
reports the process's CPU time (all threads): on a machine shared with other work the wall
ratio falls with the load, while simulated time over CPU time bounds from below what an idle
machine reaches (on one at rest the GL back end's two threads make wall time less than CPU time).
"""

from __future__ import annotations

import itertools
import resource
import tempfile
import time
from collections.abc import Callable

from common.messages import ActionBinding, ExecuteRequest
from common.scenes import load_scene
from common.strategy import Controller, StrategyState
from services.robot.camera_hook import CameraHook
from services.robot.events import Environment
from services.robot.executor import Executor, true_world_state
from services.robot.recording import Recorder
from services.robot.simulation import Simulation
from services.robot.video import VIDEO_HEIGHT, VIDEO_WIDTH, RunVideo
from services.robot.world_model import World

CAMERA_HZ = 5.0
TARGET_RATIO = 2.0
WALL_LIMIT = 60.0


def sequence_controller(inputs: list[str], steps: list[tuple[str, str | None]]) -> Controller:
    """A controller that turns on each action of ``steps`` in turn, then idles.

    ``steps`` are (action, sensor that must be true before it turns on, or None). Each action
    is its own goal, met by the move out of the action's phase (``meets_goal``, as synth marks
    it); the controller waits in a "between" phase after each action, whatever the sensors
    say, so that every valuation of ``inputs`` is allowed everywhere.
    """
    outputs = [a for a, _ in steps]
    valuations = list(itertools.product((False, True), repeat=len(inputs)))
    n = len(steps)
    # Phase 2k: waiting to run step k; phase 2k+1: step k on. A waiting phase entered from the
    # step before it ("met") is a state of its own: that move meets the step's goal.
    phases = [(p, met) for p in range(2 * n) for met in ((False, True) if p % 2 == 0
                                                          else (False,))]
    ids = {(p, v): i for i, (p, v) in enumerate(itertools.product(phases, valuations))}

    def nxt(phase: tuple[int, bool], values: tuple[bool, ...]) -> tuple[int, bool]:
        number = phase[0]
        if number % 2 == 1:
            return (number + 1) % (2 * n), True
        guard = steps[number // 2][1]
        if guard is None or values[inputs.index(guard)]:
            return number + 1, False
        return number, False

    states = []
    for (phase, values), sid in ids.items():
        number, met = phase
        on = {a: (number % 2 == 1 and number // 2 == k) for k, (a, _) in enumerate(steps)}
        states.append(StrategyState(
            id=sid, inputs=dict(zip(inputs, values)), outputs=on, goal=number // 2,
            meets_goal=(number // 2 - 1) % n if met else -1,
            successors=[ids[(nxt(phase, values), v)] for v in valuations]))
    return Controller(inputs=inputs, outputs=outputs, states=states,
                      initial=[ids[((0, False), v)] for v in valuations], goals=n)


def two_cube_sort() -> tuple[Controller, list[ActionBinding]]:
    controller = sequence_controller(
        ["observed_cube_blue", "observed_cube_red", "right_bin_clear", "left_bin_clear"],
        [("pickup_right", "observed_cube_blue"), ("drop_right", "right_bin_clear"),
         ("pickup_left", "observed_cube_red"), ("drop_left", "left_bin_clear")])
    bindings = [
        ActionBinding(proposition="pickup_right", primitive="pickup", gripper="right",
                      object="cube_blue_1"),
        ActionBinding(proposition="drop_right", primitive="drop", gripper="right",
                      object="bin_right"),
        ActionBinding(proposition="pickup_left", primitive="pickup", gripper="left",
                      object="cube_red_1"),
        ActionBinding(proposition="drop_left", primitive="drop", gripper="left",
                      object="bin_left")]
    return controller, bindings


def _cpu_seconds() -> float:
    """CPU time of this process, every thread (the GL back end renders on several)."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def run_sort(camera_hz: float = CAMERA_HZ, record_to: str | None = None) -> dict:
    """Execute the two-cube sort once, recording into the directory ``record_to`` if given;
    timings and outcome."""
    scene = load_scene("sorting-02")
    sim = Simulation(World(scene))
    env = Environment(scene, sim.world)
    sim.add_hook("environment", 0.01, env)
    camera = CameraHook(sim)
    frames = []
    camera.add_consumer("bench", camera_hz, lambda f: frames.append(f.seq))
    controller, bindings = two_cube_sort()
    request = ExecuteRequest(run_id="bench", controller=controller, bindings=bindings,
                             record=record_to is not None)
    video = None
    wall, cpu = time.perf_counter(), _cpu_seconds()
    if record_to is not None:
        recorder = Recorder(record_to, "bench", VIDEO_WIDTH, VIDEO_HEIGHT)
        video = RunVideo(sim, camera, recorder, request, scene)
    executor = Executor(sim, scene, request, lambda: true_world_state(sim, scene),
                        on_status=video.on_status if video is not None else None)
    for _ in executor.run():
        pass
    if video is not None:
        video.close()
    wall, cpu = time.perf_counter() - wall, _cpu_seconds() - cpu
    camera.close()
    final = executor.outcome
    return {"state": final.state, "message": final.message, "sim_seconds": round(sim.time, 2),
            "wall_seconds": round(wall, 2), "frames": len(frames),
            "video_frames": video.recorder.frames if video is not None else 0,
            "ratio": round(sim.time / wall, 2) if wall > 0 else None,
            "cpu_seconds": round(cpu, 2),
            "cpu_ratio": round(sim.time / cpu, 2) if cpu > 0 else None,
            "sorted": final.final_world is not None and all(
                c.in_ is not None for c in final.final_world.cubes)}


def run_bench(out: Callable[[str], None] = print) -> dict:
    plain = run_sort()
    with tempfile.TemporaryDirectory(prefix="specrepair-bench-sim-") as directory:
        result = run_sort(record_to=directory)
    result["without_recording"] = plain
    result["recording_cost"] = (round(plain["ratio"] / result["ratio"], 2)
                                if result["ratio"] and plain["ratio"] else None)
    result["target_ratio"] = TARGET_RATIO
    result["wall_limit_seconds"] = WALL_LIMIT
    result["meets_target"] = bool(result["state"] == "done" and result["ratio"] >= TARGET_RATIO
                                  and result["wall_seconds"] <= WALL_LIMIT)
    out(f"sim: without recording {plain['sim_seconds']} s simulated in "
        f"{plain['wall_seconds']} s wall = {plain['ratio']}x real time "
        f"({plain['cpu_seconds']} s CPU: {plain['cpu_ratio']}x), run {plain['state']}")
    out(f"sim: recording {result['sim_seconds']} s simulated in {result['wall_seconds']} s wall "
        f"= {result['ratio']}x real time (target {TARGET_RATIO}x; {result['cpu_seconds']} s CPU:"
        f" {result['cpu_ratio']}x), {result['frames']} camera frames at {CAMERA_HZ:g} Hz, "
        f"{result['video_frames']} video frames, run {result['state']}")
    return result


if __name__ == "__main__":
    run_bench()
