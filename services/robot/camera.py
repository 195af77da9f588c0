"""The fixed overhead RGB-D camera: placement, rendering, intrinsics and extrinsics.

Frames follow OpenCV's pinhole convention, which perception uses: in the camera frame x points
right in the image, y down and z along the optical axis; pixel (u, v) = (column, row) with the
centre of the top-left pixel at (0, 0). A pixel with depth d (metres along the optical axis, the
z-buffer made metric) is at ``((u - cx) d / fx, (v - cy) d / fy, d)`` in the camera frame, and
``extrinsics`` (row-major 4x4) maps camera-frame points to the robot's base frame.

Rendering is headless: the package's ``__init__`` makes ``MUJOCO_GL`` default to ``egl`` before
MuJoCo is imported; ``osmesa`` is the fallback.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from common.messages import RgbdFrame
from services.robot.offscreen import OffscreenCamera

CAMERA_NAME = "overhead"
WIDTH, HEIGHT = 640, 480
FOVY_DEG = 60.0
# Over the middle of the table's usable area (x 0.30-1.00, y -0.80-0.80 in the base frame), high
# enough that the 60 degree vertical field covers x and the wider horizontal field covers y
# with the bins and their open lids.
CAMERA_POS = (0.65, 0.0, 0.95)
# Image "up" points away from the robot (+x): the robot's left (+y) is on the image's left.
_CAMERA_XAXIS = np.array([0.0, -1.0, 0.0])   # MuJoCo camera x (image right) in the base frame
_CAMERA_YAXIS = np.array([1.0, 0.0, 0.0])    # MuJoCo camera y (image up)


def _camera_quat() -> list[float]:
    """MuJoCo camera orientation: x right, y up, looking along its -z (here straight down)."""
    z = np.cross(_CAMERA_XAXIS, _CAMERA_YAXIS)
    rot = np.column_stack([_CAMERA_XAXIS, _CAMERA_YAXIS, z])
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot.flatten())
    return quat.tolist()


def add_overhead_camera(world: mujoco.MjsBody) -> None:
    """Add the fixed overhead camera to a spec's world body."""
    world.add_camera(name=CAMERA_NAME, pos=list(CAMERA_POS), quat=_camera_quat(),
                     fovy=FOVY_DEG)


def intrinsics(width: int = WIDTH, height: int = HEIGHT,
               fovy_deg: float = FOVY_DEG) -> tuple[float, float, float, float]:
    """(fx, fy, cx, cy) in pixels of a MuJoCo camera with square pixels and vertical fovy."""
    fy = (height / 2) / math.tan(math.radians(fovy_deg) / 2)
    return fy, fy, width / 2 - 0.5, height / 2 - 0.5


def extrinsics(model: mujoco.MjModel, data: mujoco.MjData,
               camera: str = CAMERA_NAME) -> np.ndarray:
    """Camera-to-base 4x4 transform, camera frame in OpenCV's convention."""
    cam = model.camera(camera).id
    rot_mujoco = data.cam_xmat[cam].reshape(3, 3)
    # OpenCV's camera frame is MuJoCo's turned half a turn about x (y and z flipped).
    rot = rot_mujoco @ np.diag([1.0, -1.0, -1.0])
    transform = np.eye(4)
    transform[:3, :3] = rot
    transform[:3, 3] = data.cam_xpos[cam]
    return transform


# The overhead camera draws without multisampling: on software GL a multisampled draw costs
# about three times as much, and a depth camera's edges are not smoothed either (its depth is the
# same as before; only colour at object edges loses its blend).
OVERHEAD_QUALITY = {"offsamples": 0}


class CameraRenderer:
    """Renders the overhead camera of one model; reuses its GL context between frames.

    Colour and depth come from one draw (``offscreen.py``). One renderer belongs to one thread
    (GL contexts are per thread).
    """

    def __init__(self, model: mujoco.MjModel, width: int = WIDTH, height: int = HEIGHT) -> None:
        self.model = model
        self.width, self.height = width, height
        self._camera = OffscreenCamera(model, CAMERA_NAME, width, height,
                                       quality=OVERHEAD_QUALITY)

    def render(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """RGB (H, W, 3) uint8 and metric depth (H, W) float32 of the current state."""
        rgb, depth = self._camera.render(data, depth=True)
        return rgb, depth

    def frame(self, data: mujoco.MjData, seq: int, scene_epoch: int = 0) -> RgbdFrame:
        """The current state as an RgbdFrame message, stamped with the scene epoch it shows."""
        rgb, depth = self.render(data)
        fx, fy, cx, cy = intrinsics(self.width, self.height)
        return RgbdFrame(seq=seq, sim_time=float(data.time), width=self.width,
                         height=self.height, rgb=rgb.tobytes(), depth=depth.tobytes(),
                         fx=fx, fy=fy, cx=cx, cy=cy,
                         extrinsics=extrinsics(self.model, data).flatten().tolist(),
                         scene_epoch=scene_epoch)

    def close(self) -> None:
        self._camera.close()


def frame_arrays(frame: RgbdFrame) -> tuple[np.ndarray, np.ndarray]:
    """RGB (H, W, 3) uint8 and depth (H, W) float32 views of a frame's bytes."""
    rgb = np.frombuffer(frame.rgb, dtype=np.uint8).reshape(frame.height, frame.width, 3)
    depth = np.frombuffer(frame.depth, dtype=np.float32).reshape(frame.height, frame.width)
    return rgb, depth


def render_frame(sim, seq: int) -> RgbdFrame:
    """One frame of a ``World`` (anything with ``model`` and ``data``), with a fresh renderer.

    For repeated frames keep a ``CameraRenderer``; this one is for one-off frames.
    """
    renderer = CameraRenderer(sim.model)
    try:
        return renderer.frame(sim.data, seq)
    finally:
        renderer.close()
