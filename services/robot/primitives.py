"""Motion primitives on the simulated Baxter: pick up, drop into a bin, stack, retreat.

Every primitive moves the arm along joint-space trajectories to IK solutions, uses real contact
physics only (fingers squeeze the cube, friction holds it; nothing is welded or teleported),
checks its outcome (contacts on both pads and the finger gap for a grasp, where the cube came to
rest for a release) and returns a ``PrimitiveResult``; a failure says what went wrong.

A primitive aims at a ``Target``: the object's pose as perception saw it (the executor builds it
from the latest WorldState). The simulator's ground truth never steers the arm: the only
correction on the final approach is what the gripper itself senses, its pads' contacts and the
finger gap, and closing the fingers centres a cube that is off by up to half the opening. What
a release achieved (the cube in the bin, on the cube below) is for perception to confirm; the
executor checks it on the next WorldState. ``true_target`` gives the simulator's pose instead,
for tests and benchmarks only.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from common.scenes import CUBE_SIZE
from services.robot import baxter
from services.robot.ik import IkSolution, top_down_rotation
from services.robot.simulation import Simulation
from services.robot.trajectory import plan_move
from services.robot.world_model import BIN_WALL_HEIGHT, TABLE_TOP_Z

log = logging.getLogger(__name__)

APPROACH_HEIGHT = 0.12        # pre-grasp / pre-place height above the target, m
LIFT_HEIGHT = 0.15
DROP_CLEARANCE = 0.10         # cube centre above the bin walls when released
STACK_GAP = 0.004             # held cube's bottom above the target's top when released
GAP_TOLERANCE = (-0.006, 0.004)   # finger gap minus cube size that counts as a grasp
FAST, SLOW = 0.6, 0.3         # fractions of the URDF velocity limits
SETTLE_TIMEOUT = 0.6          # s to let the arm come to rest at a way-point
RELEASE_SETTLE = 0.6          # s after a release before the arm leaves (a cube falls 10 cm in 0.15 s)
NEUTRAL_Q = np.array([baxter.NEUTRAL[j] for j in baxter.JOINTS])


@dataclass(frozen=True)
class Target:
    """Where a primitive aims: ``id`` of the object, ``position`` the cube's centre (or the bin's
    centre on the table top) in the base frame, ``yaw`` about the vertical."""

    id: str
    position: tuple[float, float, float]
    yaw: float = 0.0

    @property
    def point(self) -> np.ndarray:
        return np.asarray(self.position, dtype=float)


def cube_centre(x: float, y: float, level: int) -> tuple[float, float, float]:
    """The centre of a cube standing at (x, y) with ``level`` cubes under it."""
    return (float(x), float(y), TABLE_TOP_Z + CUBE_SIZE / 2 + level * CUBE_SIZE)


def true_target(sim: Simulation, object_id: str) -> Target:
    """The simulator's own pose of a cube or bin: for tests and benchmarks only, never for a run
    on perceived sensors."""
    world = sim.world
    if object_id in world.bin_ids:
        bx, by = world.bin_position(object_id)
        return Target(object_id, (bx, by, TABLE_TOP_Z))
    if not world.has_cube(object_id):
        raise KeyError(f"no cube or bin {object_id!r}")
    return Target(object_id, tuple(float(v) for v in world.cube_position(object_id)),
                  world.cube_yaw(object_id))


@dataclass(frozen=True)
class PrimitiveResult:
    primitive: str
    side: str
    target: str
    ok: bool
    reason: str = ""
    seconds: float = 0.0


class _Failed(Exception):
    """Raised inside a primitive to end it with a reason."""


def _side_ok(side: str) -> None:
    if side not in baxter.SIDES:
        raise _Failed(f"no {side!r} arm (arms: left, right)")


def _run(name: str, side: str, target: str, sim: Simulation, body) -> PrimitiveResult:
    start = sim.time
    try:
        _side_ok(side)
        body()
    except _Failed as exc:
        log.info("%s %s %s failed: %s", name, side, target, exc)
        return PrimitiveResult(name, side, target, False, str(exc), sim.time - start)
    return PrimitiveResult(name, side, target, True, "", sim.time - start)


# --- motion helpers ----------------------------------------------------------------------

def move_arm(sim: Simulation, side: str, q: np.ndarray, speed: float) -> None:
    """Follow a joint trajectory to ``q`` and settle; _Failed if an arm link strikes the table,
    a bin or the other arm on the way (the arm is stopped where it is)."""
    trajectory = plan_move(sim.arm_setpoint(side), q, speed_fraction=speed)
    sim.move_arm(side, trajectory)
    world = sim.world
    sim.advance_until(lambda: not sim.arm_busy(side) or bool(world.link_contacts()),
                      trajectory.duration + 1.0)
    struck = world.link_contacts()
    if struck:
        sim.stop_arm(side)
        link, other = struck[0]
        raise _Failed(f"the {side} arm's {link} struck {other}")
    sim.advance_until(lambda: float(np.max(np.abs(world.arm_qpos(side) - q))) < 0.01
                      and float(np.max(np.abs(world.arm_qvel(side)))) < 0.05, SETTLE_TIMEOUT)


def _yaw_candidates(yaw: float) -> list[float]:
    return [yaw + k * math.pi / 2 for k in range(4)]


def _solve(sim: Simulation, side: str, position: np.ndarray, yaws: list[float],
           seed: np.ndarray | None = None, what: str = "target") -> tuple[IkSolution, float]:
    """The IK solution nearest the arm's set-point over the candidate yaws, or _Failed."""
    seeds = [seed] if seed is not None else [sim.arm_setpoint(side), NEUTRAL_Q]
    best: tuple[float, IkSolution, float] | None = None
    closest: IkSolution | None = None
    for yaw in yaws:
        rotation = top_down_rotation(yaw)
        for start in seeds:
            solution = sim.ik.solve(side, position, rotation, start)
            if closest is None or solution.position_error < closest.position_error:
                closest = solution
            if solution.ok:
                cost = float(np.sum(np.abs(solution.q - sim.arm_setpoint(side))))
                if best is None or cost < best[0]:
                    best = (cost, solution, yaw)
    if best is None:
        raise _Failed(f"{what} at {np.round(position, 3).tolist()} is out of reach of the {side} "
                      f"arm (closest IK solution misses by "
                      f"{closest.position_error * 100:.1f} cm)")
    return best[1], best[2]


def _solve_at(sim: Simulation, side: str, position: np.ndarray, yaw: float,
              seed: np.ndarray, what: str) -> np.ndarray:
    solution = sim.ik.solve(side, position, top_down_rotation(yaw), seed)
    if not solution.ok:
        raise _Failed(f"{what} at {np.round(position, 3).tolist()} is out of reach of the "
                      f"{side} arm (IK misses by {solution.position_error * 100:.1f} cm)")
    return solution.q


def _grasp_state(sim: Simulation, side: str) -> tuple[str | None, float]:
    return sim.world.held_cube(side), sim.world.finger_gap(side)


def holding(sim: Simulation, side: str) -> str | None:
    """The cube ``side``'s gripper holds: both pads touch it and the gap fits a cube."""
    cube, gap = _grasp_state(sim, side)
    if cube is None:
        return None
    if not GAP_TOLERANCE[0] <= gap - CUBE_SIZE <= GAP_TOLERANCE[1]:
        return None
    return cube


def _open(sim: Simulation, side: str, rate: float = 0.2) -> None:
    sim.command_gripper(side, baxter.FINGER_OPEN, rate=rate)
    sim.advance_until(lambda: sim.world.finger_gap(side) > 2 * baxter.FINGER_OPEN - 0.004, 1.0)




# --- the primitives ----------------------------------------------------------------------

def pickup(sim: Simulation, side: str, target: Target) -> PrimitiveResult:
    """Approach the target cube from above, descend, close, lift, check the grasp, carry it
    back. The grasp is checked by the gripper alone: both pads on the cube, the gap a cube's."""
    cube_id = target.id

    def body() -> None:
        held = holding(sim, side)
        if held is not None:
            raise _Failed(f"the {side} gripper already holds {held}")
        centre = target.point
        pre = centre + np.array([0, 0, APPROACH_HEIGHT])
        solution, yaw = _solve(sim, side, pre, _yaw_candidates(target.yaw),
                               what=f"the approach to {cube_id}")
        q_grasp = _solve_at(sim, side, centre, yaw, solution.q, f"{cube_id}")
        _open(sim, side)
        move_arm(sim, side, solution.q, FAST)
        move_arm(sim, side, q_grasp, SLOW)
        sim.command_gripper(side, 0.0, rate=baxter.FINGER_VELOCITY)
        sim.advance(2 * baxter.FINGER_OPEN / baxter.FINGER_VELOCITY * 0.5 + 0.3)
        # The gripper senses that its pads touch a cube, not which one: the cube it closed on
        # is the one perception placed there.
        grasped, gap = _grasp_state(sim, side)
        if grasped is None:
            _open(sim, side)
            raise _Failed(f"closing on {cube_id} at {np.round(centre, 3).tolist()} the pads "
                          f"touch nothing (finger gap {gap * 100:.1f} cm)")
        q_lift = _solve_at(sim, side, centre + np.array([0, 0, LIFT_HEIGHT]), yaw, q_grasp,
                           "the lift")
        move_arm(sim, side, q_lift, SLOW)
        if holding(sim, side) != grasped:
            _, gap = _grasp_state(sim, side)
            raise _Failed(f"{cube_id} slipped out while lifting (finger gap {gap * 100:.1f} cm)")
        move_arm(sim, side, NEUTRAL_Q, FAST)
        if holding(sim, side) != grasped:
            raise _Failed(f"{cube_id} fell out of the {side} gripper on the way back")

    return _run("pickup", side, cube_id, sim, body)


def drop(sim: Simulation, side: str, target: Target) -> PrimitiveResult:
    """Carry the held cube over the target bin, release it, come back. Whether it landed in
    the bin is perception's to see."""
    bin_id = target.id

    def body() -> None:
        cube_id = holding(sim, side)
        if cube_id is None:
            raise _Failed(f"the {side} gripper holds no cube")
        bx, by, bz = target.position
        over = np.array([bx, by, bz + BIN_WALL_HEIGHT + DROP_CLEARANCE])
        solution, _ = _solve(sim, side, over, _yaw_candidates(0.0), what=f"the drop over {bin_id}")
        move_arm(sim, side, solution.q, FAST)
        _open(sim, side)
        sim.advance(RELEASE_SETTLE)
        if holding(sim, side) == cube_id:
            raise _Failed(f"{cube_id} stuck to the {side} gripper")
        move_arm(sim, side, NEUTRAL_Q, FAST)

    return _run("drop", side, bin_id, sim, body)


def stack(sim: Simulation, side: str, target: Target) -> PrimitiveResult:
    """Put the held cube on the target cube, aligned with it, release, retreat. Whether it
    stands on the target is perception's to see."""
    target_id = target.id

    def body() -> None:
        cube_id = holding(sim, side)
        if cube_id is None:
            raise _Failed(f"the {side} gripper holds no cube")
        if cube_id == target_id:
            raise _Failed(f"cannot stack {cube_id} on itself")
        place = target.point + np.array([0, 0, CUBE_SIZE + STACK_GAP])
        pre = place + np.array([0, 0, APPROACH_HEIGHT])
        solution, yaw = _solve(sim, side, pre, _yaw_candidates(target.yaw),
                               what=f"the approach over {target_id}")
        q_place = _solve_at(sim, side, place, yaw, solution.q, f"the place on {target_id}")
        move_arm(sim, side, solution.q, FAST)
        move_arm(sim, side, q_place, SLOW * 0.7)
        sim.advance(0.2)
        _open(sim, side, rate=0.05)
        q_up = _solve_at(sim, side, pre, yaw, q_place, "the retreat")
        move_arm(sim, side, q_up, SLOW)
        if holding(sim, side) == cube_id:
            raise _Failed(f"{cube_id} stuck to the {side} gripper")
        sim.advance(RELEASE_SETTLE)
        move_arm(sim, side, NEUTRAL_Q, FAST)

    return _run("stack", side, target_id, sim, body)


def retreat(sim: Simulation, side: str) -> PrimitiveResult:
    """Bring the arm back to the neutral pose, out of the camera's view of the table."""
    return _run("retreat", side, "neutral", sim, lambda: move_arm(sim, side, NEUTRAL_Q, FAST))


PRIMITIVES = {"pickup": pickup, "drop": drop, "stack": stack}


def check_reachable(sim: Simulation, side: str, primitive: str, target: Target) -> str | None:
    """Why ``primitive`` at ``target`` with ``side``'s arm cannot be done from here, or None."""
    try:
        _side_ok(side)
        if primitive == "drop":
            bx, by, bz = target.position
            _solve(sim, side, np.array([bx, by, bz + BIN_WALL_HEIGHT + DROP_CLEARANCE]),
                   _yaw_candidates(0.0), seed=NEUTRAL_Q, what=f"the drop over {target.id}")
        elif primitive in ("pickup", "stack"):
            centre = target.point
            if primitive == "stack":
                centre = centre + np.array([0, 0, CUBE_SIZE + STACK_GAP])
            solution, yaw = _solve(sim, side, centre + np.array([0, 0, APPROACH_HEIGHT]),
                                   _yaw_candidates(target.yaw),
                                   seed=NEUTRAL_Q, what=f"the approach to {target.id}")
            _solve_at(sim, side, centre, yaw, solution.q, target.id)
        else:
            return f"unknown primitive {primitive!r}"
    except _Failed as exc:
        return str(exc)
    return None
