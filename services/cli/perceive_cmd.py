"""``specrepair perceive --scene S [--json]``: render a scene with the robot's overhead camera
and run perception on the frame.

JSON: the detected world in the scene format, plus ``sensors`` (proposition -> bool).
``--prior`` says what perception knows beforehand: the scene's names and bins (``scene``, as
when the robot loads it), only its bins' places (``bins``, the paper's a-priori bins), or
nothing (``none``: frames only).
"""

from __future__ import annotations

import argparse

import msgspec

from common.messages import WorldState
from common.propositions import initial_state_formula
from common.scenes import Scene
from services.cli.errors import CommandError
from services.cli.output import print_json, scene_argument, terminal_text


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "perceive", help="render a scene and run perception on the frame",
        description="Render the scene in MuJoCo with the overhead RGB-D camera and print the "
                    "world perception detects and its sensor propositions.")
    parser.add_argument("--scene", required=True, metavar="S",
                        help="a built-in scene's name or a scene file's path")
    parser.add_argument("--prior", choices=["scene", "bins", "none"], default="scene",
                        help="known beforehand: the scene's ids and bins (default), only "
                             "the bins' places, or nothing")
    parser.add_argument("--json", action="store_true", help="one JSON document on stdout")
    parser.set_defaults(func=run)


def perceive_scene(scene: Scene, prior: str = "scene") -> WorldState:
    """Render ``scene`` once and perceive it with the given prior knowledge."""
    from services.perception.core import FrameError, perceive
    from services.robot.world_model import scene_frame

    try:
        frame = scene_frame(scene)
    except RuntimeError as exc:
        raise CommandError(f"cannot render scene {scene.name!r}: {exc}", status=1) from None
    try:
        return perceive(frame, None if prior == "none" else scene, task=scene.task,
                        seed_cubes=prior == "scene")
    except FrameError as exc:
        raise CommandError(f"perception rejected the frame of {scene.name!r}: {exc}",
                           status=1) from None


def run(args: argparse.Namespace) -> int:
    state = perceive_scene(scene_argument(args.scene), args.prior)
    if args.json:
        document = msgspec.to_builtins(state.world)
        document["sensors"] = state.sensors
        print_json(document)
        return 0
    world = state.world
    name = terminal_text(world.name, one_line=True)  # (a scene file names itself)
    print(f"{name} ({world.task}), frame {state.frame_seq} at {state.sim_time:.2f} s")
    for obj in world.objects:
        if obj.type == "bin":
            print(f"  {obj.id:<14} bin at ({obj.position[0]:.3f}, {obj.position[1]:.3f}), "
                  f"lid {'closed' if obj.lid else 'open'}")
        elif obj.position is not None:
            print(f"  {obj.id:<14} {obj.color} cube at ({obj.position[0]:.3f}, "
                  f"{obj.position[1]:.3f})")
        else:
            where = f"on {obj.on}" if obj.on else f"in {obj.in_}"
            print(f"  {obj.id:<14} {obj.color} cube {where}")
    if state.unobserved:
        print(f"  unobserved: {', '.join(state.unobserved)}")
    print(f"initial state: {initial_state_formula(state.sensors)}")
    return 0
