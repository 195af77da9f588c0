"""Joint-space trajectories within Baxter's joint and speed limits.

A move is a minimum-jerk profile (Flash & Hogan 1985) from one joint vector to another, timed so
that no joint exceeds ``speed_fraction`` of its URDF velocity limit: a minimum-jerk move of
amplitude d over T seconds peaks at 1.875 d / T.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.robot import baxter

MIN_JERK_PEAK = 1.875
MIN_DURATION = 0.25   # s
DEFAULT_SPEED_FRACTION = 0.6


@dataclass(frozen=True)
class JointTrajectory:
    """A minimum-jerk move of one arm; ``sample(t)`` gives position and velocity at time t."""

    start: np.ndarray
    end: np.ndarray
    duration: float

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        tau = min(max(t / self.duration, 0.0), 1.0)
        s = 10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5
        ds = (30 * tau ** 2 - 60 * tau ** 3 + 30 * tau ** 4) / self.duration
        delta = self.end - self.start
        return self.start + delta * s, delta * ds

def plan_move(start: np.ndarray, end: np.ndarray, *,
              speed_fraction: float = DEFAULT_SPEED_FRACTION,
              min_duration: float = MIN_DURATION) -> JointTrajectory:
    """A move from ``start`` to ``end`` (JOINTS order); ValueError if ``end`` is out of limits."""
    limits = baxter.arm_joint_limits("left")
    end = np.asarray(end, dtype=float)
    start = np.asarray(start, dtype=float)
    outside = (end < limits[:, 0] - 1e-9) | (end > limits[:, 1] + 1e-9)
    if np.any(outside):
        names = [baxter.JOINTS[i] for i in np.flatnonzero(outside)]
        raise ValueError(f"target outside the joint limits at {', '.join(names)}: "
                         f"{np.round(end, 3).tolist()}")
    if not 0 < speed_fraction <= 1:
        raise ValueError(f"speed_fraction {speed_fraction} is not in (0, 1]")
    vmax = baxter.arm_velocity_limits() * speed_fraction
    duration = float(np.max(MIN_JERK_PEAK * np.abs(end - start) / vmax))
    return JointTrajectory(start=start, end=end, duration=max(duration, min_duration))
