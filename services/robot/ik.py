"""Inverse kinematics: damped least squares on ``mj_jacSite`` for one arm's grasp site.

Solves on a scratch ``MjData`` so the simulation's state is never touched. Each iteration takes
the 6-D error (position, and rotation as an axis-angle vector), solves
``dq = J^T (J J^T + lambda^2 I)^-1 e`` (Wampler's damped least squares), adds a small null-space
pull towards a rest posture, and clamps to the joint limits of Rethink's URDF.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from services.robot import baxter

POSITION_TOLERANCE = 2e-3   # m
ROTATION_TOLERANCE = 0.02   # rad
DAMPING = 0.05
MAX_STEP = 0.25             # rad per iteration, per joint
MAX_ITERATIONS = 300
NULL_SPACE_GAIN = 0.05


@dataclass(frozen=True)
class IkSolution:
    """Joint angles for one arm (JOINTS order) and how close they come to the target."""

    q: np.ndarray
    position_error: float
    rotation_error: float
    iterations: int

    @property
    def ok(self) -> bool:
        return (self.position_error <= POSITION_TOLERANCE
                and self.rotation_error <= ROTATION_TOLERANCE)


class ArmIk:
    """IK for both arms of one compiled model (the world's model; its own scratch data)."""

    def __init__(self, model: mujoco.MjModel, qpos_addresses: dict[str, np.ndarray],
                 dof_addresses: dict[str, np.ndarray], site_ids: dict[str, int]) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self._qpos = qpos_addresses
        self._dof = dof_addresses
        self._site = site_ids
        self._limits = baxter.arm_joint_limits("left")
        self._rest = np.array([baxter.NEUTRAL[j] for j in baxter.JOINTS])

    @classmethod
    def for_world(cls, world) -> "ArmIk":
        return cls(world.model,
                   {s: world.arm_qpos_addresses(s) for s in baxter.SIDES},
                   {s: world.arm_dof_addresses(s) for s in baxter.SIDES},
                   {s: world.grasp_site_id(s) for s in baxter.SIDES})

    def forward(self, side: str, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Grasp-site position and rotation matrix for arm joint angles ``q``."""
        self.data.qpos[self._qpos[side]] = q
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)  # mj_jacSite reads cdof
        site = self._site[side]
        return self.data.site_xpos[site].copy(), self.data.site_xmat[site].reshape(3, 3).copy()

    def solve(self, side: str, position: np.ndarray, rotation: np.ndarray | None,
              q_start: np.ndarray) -> IkSolution:
        """Joint angles that put ``side``'s grasp site at ``position`` (and ``rotation``)."""
        q = np.clip(np.array(q_start, dtype=float), self._limits[:, 0], self._limits[:, 1])
        site = self._site[side]
        dof = self._dof[side]
        jacp = np.zeros((3, self.model.nv))
        jacr = np.zeros((3, self.model.nv))
        position = np.asarray(position, dtype=float)
        pos_err = rot_err = np.inf
        for iteration in range(1, MAX_ITERATIONS + 1):
            current_pos, current_rot = self.forward(side, q)
            e_pos = position - current_pos
            e_rot = _rotation_error(current_rot, rotation) if rotation is not None else np.zeros(3)
            pos_err, rot_err = float(np.linalg.norm(e_pos)), float(np.linalg.norm(e_rot))
            if pos_err <= POSITION_TOLERANCE * 0.25 and rot_err <= ROTATION_TOLERANCE * 0.25:
                break
            mujoco.mj_jacSite(self.model, self.data, jacp, jacr, site)
            if rotation is not None:
                jac = np.vstack([jacp[:, dof], jacr[:, dof]])
                err = np.concatenate([e_pos, e_rot])
            else:
                jac, err = jacp[:, dof], e_pos
            jjt = jac @ jac.T + DAMPING ** 2 * np.eye(jac.shape[0])
            dq = jac.T @ np.linalg.solve(jjt, err)
            null = np.eye(7) - np.linalg.pinv(jac) @ jac
            dq += null @ (NULL_SPACE_GAIN * (self._rest - q))
            biggest = np.max(np.abs(dq))
            if biggest > MAX_STEP:
                dq *= MAX_STEP / biggest
            q = np.clip(q + dq, self._limits[:, 0], self._limits[:, 1])
        return IkSolution(q=q, position_error=pos_err, rotation_error=rot_err,
                          iterations=iteration)


def _rotation_error(current: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Axis-angle vector (world frame) that turns ``current`` into ``target``."""
    quat_current, quat_target = np.zeros(4), np.zeros(4)
    mujoco.mju_mat2Quat(quat_current, current.flatten())
    mujoco.mju_mat2Quat(quat_target, target.flatten())
    err = np.zeros(3)
    # mju_subQuat gives the rotation in current's frame; turn it into the world frame.
    mujoco.mju_subQuat(err, quat_target, quat_current)
    return current @ err


def top_down_rotation(yaw: float) -> np.ndarray:
    """Grasp-site orientation pointing the fingers straight down, closing along yaw."""
    y_axis = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    z_axis = np.array([0.0, 0.0, -1.0])
    x_axis = np.cross(y_axis, z_axis)
    return np.column_stack([x_axis, y_axis, z_axis])
