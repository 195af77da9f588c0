"""The viewer camera: a perspective view of the whole Baxter at its table, for recordings.

It stands in front of the table, off to the robot's right, and looks back at the robot, so
that a person watching sees Baxter's face, both arms, the table, the bins and the cubes, as in
the simulated Baxter videos the paper showed its crowd workers. Nothing reads its images but
the recorder: the overhead camera (``camera.py``) stays the one perception sees.

It draws what the overhead camera draws and the robot's visual-only detail (its body, head
and face, joint housings: ``baxter.VISUAL_GROUP``), in front of a wall only it shows. It
renders RGB only, in a GL context of its own drawn more cheaply than the overhead camera's
(``VIEWER_QUALITY``), and only when the video needs a frame (``video.py``).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from services.robot.baxter import PEDESTAL_HEIGHT, VISUAL_GROUP
from services.robot.offscreen import OffscreenCamera

VIEWER_NAME = "viewer"
WIDTH, HEIGHT = 960, 540
FOVY_DEG = 42.0
# Where the viewer looks (a point above the table's near edge, between the robot and the
# cubes), from how far, and from which direction (MuJoCo's free-camera azimuth and elevation,
# in degrees: 180 would look straight back at the robot along -x). Chosen by looking at the
# frames: the head, both grippers in the neutral pose and both bins are in view.
LOOKAT = (0.38, 0.0, 0.1)
DISTANCE = 2.5
AZIMUTH_DEG = 148.0
ELEVATION_DEG = -30.0
# The viewer's GL context draws with no multisampling and coarser round shapes (16 slices and
# 8 stacks for spheres, capsules and cylinders, not MuJoCo's 28 and 16): on this machine's
# software GL both halve the cost of a frame, and at 960x540 the shapes still read as round.
VIEWER_QUALITY = {"offsamples": 0, "numslices": 16, "numstacks": 8}
# The room behind the robot: a light wall (visual only, drawn by the viewer alone), so that the
# black head and shoulders stand out; cheaper on software GL than a textured sky.
WALL_X = -1.4
WALL_RGBA = (0.70, 0.72, 0.75, 1.0)


def viewer_pose() -> tuple[list[float], list[float]]:
    """The viewer's position and its MuJoCo ``xyaxes`` (image right, image up) in the base
    frame, from ``LOOKAT``, ``DISTANCE``, ``AZIMUTH_DEG`` and ``ELEVATION_DEG``."""
    az, el = math.radians(AZIMUTH_DEG), math.radians(ELEVATION_DEG)
    forward = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    position = np.array(LOOKAT) - DISTANCE * forward
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    return position.tolist(), [*right.tolist(), *up.tolist()]


def project(point, width: int = WIDTH, height: int = HEIGHT) -> tuple[float, float]:
    """The viewer pixel (column, row) a point of the base frame is drawn at."""
    position, xyaxes = viewer_pose()
    right, up = np.array(xyaxes[:3]), np.array(xyaxes[3:])
    forward = np.cross(up, right)   # MuJoCo cameras look along -z, and z = right x up
    offset = np.asarray(point, dtype=float) - np.array(position)
    depth = float(offset @ forward)
    focal = (height / 2) / math.tan(math.radians(FOVY_DEG) / 2)
    return (width / 2 + focal * float(offset @ right) / depth,
            height / 2 - focal * float(offset @ up) / depth)


def add_viewer(spec: mujoco.MjSpec) -> None:
    """Add the viewer camera and the room it sees (the wall behind the robot, the floor out
    to it) to a spec."""
    position, xyaxes = viewer_pose()
    spec.worldbody.add_camera(name=VIEWER_NAME, pos=position, xyaxes=xyaxes, fovy=FOVY_DEG)
    floor = -PEDESTAL_HEIGHT
    # Lit mostly by its own glow: the ceiling light points down along it.
    spec.add_material(name="viewer_wall", rgba=list(WALL_RGBA), emission=0.6)
    spec.worldbody.add_geom(name="viewer_wall", type=mujoco.mjtGeom.mjGEOM_BOX,
                            pos=[WALL_X, 0.0, floor + 3.0], size=[0.02, 10.0, 3.0],
                            material="viewer_wall", contype=0, conaffinity=0,
                            group=VISUAL_GROUP)
    # The floor beyond the scene's floor plane (4 m), which the viewer sees out to the wall.
    spec.worldbody.add_geom(name="viewer_floor", type=mujoco.mjtGeom.mjGEOM_BOX,
                            pos=[0.0, 0.0, floor - 0.02], size=[10.0, 10.0, 0.01],
                            rgba=[0.3, 0.32, 0.35, 1.0], contype=0, conaffinity=0,
                            group=VISUAL_GROUP)


class ViewerRenderer:
    """Renders the viewer camera of one model as RGB; one GL context, used from one thread."""

    def __init__(self, model: mujoco.MjModel, width: int = WIDTH, height: int = HEIGHT) -> None:
        self.width, self.height = width, height
        options = mujoco.MjvOption()
        options.geomgroup[VISUAL_GROUP] = 1   # the robot's visual-only detail
        self._camera = OffscreenCamera(model, VIEWER_NAME, width, height, options=options,
                                       quality=VIEWER_QUALITY)

    def render(self, data: mujoco.MjData) -> np.ndarray:
        """RGB (H, W, 3) uint8 of the current state from the viewer."""
        return self._camera.render(data)[0]

    def close(self) -> None:
        self._camera.close()
