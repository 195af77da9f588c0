"""Camera geometry: pixels and depth to points in the robot's base frame, and back.

The one statement of the camera convention perception relies on (that of
``services/robot/camera.py``, which is OpenCV's pinhole convention):

- camera frame: x to the right in the image, y down, z along the optical axis (out of the lens);
- pixel (u, v) = (column, row), the centre of the top-left pixel at (0, 0);
- depth d is the distance along the optical axis (camera z), in metres;
- a pixel with depth d is at ``((u - cx) d / fx, (v - cy) d / fy, d)`` in the camera frame;
- ``RgbdFrame.extrinsics`` (row-major 4x4) maps camera-frame points to the base frame
  (x forward, y to the robot's left, z up).

A MuJoCo camera looks down its own -z with y up; the robot turns that into the frame above
before publishing, so nothing here knows about MuJoCo.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True, eq=False)
class CameraModel:
    """Pinhole intrinsics and camera-to-base extrinsics of one camera, with per-pixel rays.

    ``ray[c]`` (H, W) float32 for c in x, y, z are the base-frame coefficients such that the
    pixel (u, v) at depth d lies at ``d * ray[c][v, u] + origin[c]``: deprojecting a whole
    image is one multiply-add per coordinate.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    camera_to_base: np.ndarray
    rays: np.ndarray = field(init=False, repr=False)   # (3, H, W) float32

    def __post_init__(self) -> None:
        u = (np.arange(self.width, dtype=np.float64) - self.cx) / self.fx
        v = (np.arange(self.height, dtype=np.float64) - self.cy) / self.fy
        rotation = self.camera_to_base[:3, :3]
        # Base-frame direction of the camera-frame vector (u', v', 1), scaled per unit depth.
        rays = (rotation[:, 0, None, None] * u[None, None, :]
                + rotation[:, 1, None, None] * v[None, :, None]
                + rotation[:, 2, None, None])
        object.__setattr__(self, "rays", rays.astype(np.float32))

    @property
    def origin(self) -> np.ndarray:
        """The camera's optical centre in the base frame."""
        return self.camera_to_base[:3, 3]

    def key(self) -> tuple:
        """What identifies this camera: equal keys give equal rays."""
        return (self.width, self.height, self.fx, self.fy, self.cx, self.cy,
                self.camera_to_base.tobytes())

    def project(self, points) -> np.ndarray:
        """Pixels (..., 3) as (u, v, depth) of base-frame points (..., 3)."""
        points = np.asarray(points, dtype=np.float64)
        cam = (points - self.origin) @ self.camera_to_base[:3, :3]
        z = cam[..., 2]
        return np.stack([self.fx * cam[..., 0] / z + self.cx, self.fy * cam[..., 1] / z + self.cy,
                         z], axis=-1)

    def pixel_area(self, depth) -> np.ndarray:
        """Area (m^2) that one pixel covers on a surface facing the camera at ``depth``."""
        depth = np.asarray(depth, dtype=np.float64)
        return depth * depth / (self.fx * self.fy)


class CameraCache:
    """Keeps the CameraModel of the last frame: the camera is fixed, its rays are reused."""

    def __init__(self) -> None:
        self._model: CameraModel | None = None

    def model(self, width: int, height: int, fx: float, fy: float, cx: float, cy: float,
              camera_to_base: np.ndarray) -> CameraModel:
        """The CameraModel for these parameters, rebuilt only when they change."""
        key = (width, height, fx, fy, cx, cy, camera_to_base.tobytes())
        if self._model is None or self._model.key() != key:
            self._model = CameraModel(width, height, fx, fy, cx, cy, camera_to_base.copy())
        return self._model
