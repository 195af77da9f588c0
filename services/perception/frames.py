"""Frame validation at perception's boundary: a frame that passes is trusted inside.

A bad frame — wrong sizes, a depth image with NaN, inf or non-positive values, a blank colour
image, extrinsics that are not a rigid transform — raises ``FrameError`` with a one-line reason;
the service counts it (``WorldState.frames_rejected``) and goes on with the next frame.
"""

from __future__ import annotations

import math

import numpy as np

from common.messages import RgbdFrame

MIN_SIDE = 32           # pixels: below this no cube is more than a few pixels wide
RIGID_TOLERANCE = 1e-4  # |R^T R - I| and |det R - 1| allowed in the extrinsics' rotation


class FrameError(ValueError):
    """A camera frame perception cannot use; the message is a one-line reason."""


def frame_arrays_checked(frame: RgbdFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """RGB (H, W, 3) uint8, depth (H, W) float32 and the 4x4 extrinsics of a valid frame.

    Raises FrameError naming the first problem found.
    """
    width, height = frame.width, frame.height
    if width < MIN_SIDE or height < MIN_SIDE:
        raise FrameError(f"frame {frame.seq}: {width}x{height} is smaller than "
                         f"{MIN_SIDE}x{MIN_SIDE}")
    # Buffer sizes match width and height: RgbdFrame checks that whenever one is made or decoded.
    for name in ("fx", "fy", "cx", "cy"):
        value = getattr(frame, name)
        if not math.isfinite(value):
            raise FrameError(f"frame {frame.seq}: intrinsic {name} is {value}")
    extrinsics = np.asarray(frame.extrinsics, dtype=np.float64).reshape(4, 4)
    _check_rigid(frame.seq, extrinsics)
    rgb = np.frombuffer(frame.rgb, dtype=np.uint8).reshape(height, width, 3)
    depth = np.frombuffer(frame.depth, dtype=np.float32).reshape(height, width)
    # One pass over the depth: min and max are NaN if any value is NaN.
    low, high = float(depth.min()), float(depth.max())
    if not (math.isfinite(low) and math.isfinite(high)):
        bad = int(np.count_nonzero(~np.isfinite(depth)))
        raise FrameError(f"frame {frame.seq}: depth has {bad} NaN/inf value(s)")
    if low <= 0.0:
        bad = int(np.count_nonzero(depth <= 0.0))
        raise FrameError(f"frame {frame.seq}: depth has {bad} value(s) <= 0 (min {low:g} m)")
    if high - low < 1e-6:
        raise FrameError(f"frame {frame.seq}: depth is constant ({low:g} m everywhere)")
    if not rgb.any():
        raise FrameError(f"frame {frame.seq}: rgb is all zero")
    return rgb, depth, extrinsics


def _check_rigid(seq: int, transform: np.ndarray) -> None:
    if not np.all(np.isfinite(transform)):
        raise FrameError(f"frame {seq}: extrinsics have NaN/inf entries")
    rotation = transform[:3, :3]
    if (np.abs(rotation.T @ rotation - np.eye(3)).max() > RIGID_TOLERANCE
            or abs(np.linalg.det(rotation) - 1.0) > RIGID_TOLERANCE
            or np.abs(transform[3] - (0.0, 0.0, 0.0, 1.0)).max() > RIGID_TOLERANCE):
        raise FrameError(f"frame {seq}: extrinsics are not a rigid transform "
                         f"(rows {np.round(transform, 4).tolist()})")
