"""Motion primitives on the simulated Baxter: pick up, drop into a bin, stack, retreat.

Every primitive moves the arm along joint-space trajectories to IK solutions, uses real contact
physics only (fingers squeeze the cube, friction holds it; nothing is welded or teleported),
checks its outcome (contacts on both pads and the finger gap for a grasp, where the cube came to
rest for a release) and returns a ``PrimitiveResult``; a failure says what went wrong.

Target poses are the objects' poses in the simulator: they stand in for the visual servoing on
the final approach that the paper's robot used. The controller's sensor propositions, which
decide *whether* a primitive runs, come from perception, never from here.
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
REST_SPEED = 0.01             # m/s below which a released cube is at rest
NEUTRAL_Q = np.array([baxter.NEUTRAL[j] for j in baxter.JOINTS])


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

def _move(sim: Simulation, side: str, q: np.ndarray, speed: float) -> None:
    trajectory = plan_move(sim.arm_setpoint(side), q, speed_fraction=speed)
    sim.move_arm(side, trajectory)
    sim.advance_until(lambda: not sim.arm_busy(side), trajectory.duration + 1.0)
    world = sim.world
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


def _wait_at_rest(sim: Simulation, cube_id: str, timeout: float = 1.5) -> None:
    sim.advance(0.1)
    sim.advance_until(lambda: sim.world.cube_speed(cube_id) < REST_SPEED, timeout)


# --- the primitives ----------------------------------------------------------------------

def pickup(sim: Simulation, side: str, cube_id: str) -> PrimitiveResult:
    """Approach the cube from above, descend, close, lift, check the grasp, carry it back."""
    def body() -> None:
        world = sim.world
        if not world.has_cube(cube_id) or cube_id in world.parked:
            raise _Failed(f"there is no cube {cube_id!r} on the table")
        held = holding(sim, side)
        if held is not None:
            raise _Failed(f"the {side} gripper already holds {held}")
        above = world.cube_under(cube_id)
        if above is not None:
            raise _Failed(f"{above} rests on {cube_id}")
        if world.cube_in_bin(cube_id) is not None:
            raise _Failed(f"{cube_id} lies in {world.cube_in_bin(cube_id)}")
        centre = world.cube_position(cube_id)
        start_z = centre[2]
        pre = centre + np.array([0, 0, APPROACH_HEIGHT])
        solution, yaw = _solve(sim, side, pre, _yaw_candidates(world.cube_yaw(cube_id)),
                               what=f"the approach to {cube_id}")
        q_grasp = _solve_at(sim, side, centre, yaw, solution.q, f"{cube_id}")
        _open(sim, side)
        _move(sim, side, solution.q, FAST)
        _move(sim, side, q_grasp, SLOW)
        sim.command_gripper(side, 0.0, rate=baxter.FINGER_VELOCITY)
        sim.advance(2 * baxter.FINGER_OPEN / baxter.FINGER_VELOCITY * 0.5 + 0.3)
        cube, gap = _grasp_state(sim, side)
        if cube != cube_id:
            raise _Failed(f"closing on {cube_id} the pads touch {cube or 'nothing'} "
                          f"(finger gap {gap * 100:.1f} cm)")
        q_lift = _solve_at(sim, side, centre + np.array([0, 0, LIFT_HEIGHT]), yaw, q_grasp,
                           "the lift")
        _move(sim, side, q_lift, SLOW)
        if holding(sim, side) != cube_id:
            _, gap = _grasp_state(sim, side)
            raise _Failed(f"{cube_id} slipped out while lifting (finger gap {gap * 100:.1f} cm)")
        if world.cube_position(cube_id)[2] < start_z + LIFT_HEIGHT * 0.7:
            raise _Failed(f"{cube_id} did not come up with the gripper")
        _move(sim, side, NEUTRAL_Q, FAST)
        if holding(sim, side) != cube_id:
            raise _Failed(f"{cube_id} fell out of the {side} gripper on the way back")

    return _run("pickup", side, cube_id, sim, body)


def drop(sim: Simulation, side: str, bin_id: str) -> PrimitiveResult:
    """Carry the held cube over the bin, release it, check it lies in the bin, come back."""
    def body() -> None:
        world = sim.world
        if bin_id not in world.bin_ids:
            raise _Failed(f"there is no bin {bin_id!r} (bins: {', '.join(world.bin_ids)})")
        cube_id = holding(sim, side)
        if cube_id is None:
            raise _Failed(f"the {side} gripper holds no cube")
        if world.lid_closed(bin_id):
            raise _Failed(f"the lid of {bin_id} is closed")
        bx, by = world.bin_position(bin_id)
        over = np.array([bx, by, TABLE_TOP_Z + BIN_WALL_HEIGHT + DROP_CLEARANCE])
        solution, _ = _solve(sim, side, over, _yaw_candidates(0.0), what=f"the drop over {bin_id}")
        _move(sim, side, solution.q, FAST)
        if world.lid_closed(bin_id):
            raise _Failed(f"the lid of {bin_id} closed before the release")
        _open(sim, side)
        _wait_at_rest(sim, cube_id)
        if world.held_cube(side) == cube_id:
            raise _Failed(f"{cube_id} stuck to the {side} gripper")
        landed = world.cube_in_bin(cube_id)
        if landed != bin_id:
            raise _Failed(f"{cube_id} landed at {np.round(world.cube_position(cube_id), 3)} "
                          f"instead of in {bin_id}")
        _move(sim, side, NEUTRAL_Q, FAST)

    return _run("drop", side, bin_id, sim, body)


def stack(sim: Simulation, side: str, target_id: str) -> PrimitiveResult:
    """Put the held cube on ``target_id``, aligned with it, release, check it stands still."""
    def body() -> None:
        world = sim.world
        if not world.has_cube(target_id) or target_id in world.parked:
            raise _Failed(f"there is no cube {target_id!r} on the table")
        cube_id = holding(sim, side)
        if cube_id is None:
            raise _Failed(f"the {side} gripper holds no cube")
        if cube_id == target_id:
            raise _Failed(f"cannot stack {cube_id} on itself")
        above = world.cube_under(target_id)
        if above is not None:
            raise _Failed(f"{above} already rests on {target_id}")
        if world.cube_in_bin(target_id) is not None:
            raise _Failed(f"{target_id} lies in a bin")
        top = world.cube_position(target_id)
        place = top + np.array([0, 0, CUBE_SIZE + STACK_GAP])
        pre = place + np.array([0, 0, APPROACH_HEIGHT])
        solution, yaw = _solve(sim, side, pre, _yaw_candidates(world.cube_yaw(target_id)),
                               what=f"the approach over {target_id}")
        q_place = _solve_at(sim, side, place, yaw, solution.q, f"the place on {target_id}")
        _move(sim, side, solution.q, FAST)
        _move(sim, side, q_place, SLOW * 0.7)
        sim.advance(0.2)
        _open(sim, side, rate=0.05)
        q_up = _solve_at(sim, side, pre, yaw, q_place, "the retreat")
        _move(sim, side, q_up, SLOW)
        _wait_at_rest(sim, cube_id)
        if world.cube_resting_on(cube_id) != target_id:
            raise _Failed(f"{cube_id} came to rest at "
                          f"{np.round(world.cube_position(cube_id), 3).tolist()}, "
                          f"not on {target_id}")
        offset = np.linalg.norm(world.cube_position(cube_id)[:2] - world.cube_position(target_id)[:2])
        if offset > 0.012:
            raise _Failed(f"{cube_id} sits {offset * 100:.1f} cm off the centre of {target_id}")
        before = world.cube_position(cube_id)
        sim.advance(0.5)
        if np.linalg.norm(world.cube_position(cube_id) - before) > 0.002:
            raise _Failed(f"{cube_id} on {target_id} is not stable")
        _move(sim, side, NEUTRAL_Q, FAST)

    return _run("stack", side, target_id, sim, body)


def retreat(sim: Simulation, side: str) -> PrimitiveResult:
    """Bring the arm back to the neutral pose, out of the camera's view of the table."""
    return _run("retreat", side, "neutral", sim, lambda: _move(sim, side, NEUTRAL_Q, FAST))


PRIMITIVES = {"pickup": pickup, "drop": drop, "stack": stack}


def check_reachable(sim: Simulation, side: str, primitive: str, object_id: str) -> str | None:
    """Why ``primitive`` on ``object_id`` with ``side``'s arm cannot be done from here, or None."""
    world = sim.world
    try:
        _side_ok(side)
        if primitive == "drop":
            if object_id not in world.bin_ids:
                return f"{object_id!r} is not a bin of this scene"
            bx, by = world.bin_position(object_id)
            _solve(sim, side, np.array([bx, by, TABLE_TOP_Z + BIN_WALL_HEIGHT + DROP_CLEARANCE]),
                   _yaw_candidates(0.0), what=f"the drop over {object_id}")
        elif primitive in ("pickup", "stack"):
            if not world.has_cube(object_id):
                return f"{object_id!r} is not a cube of this scene"
            if object_id in world.parked:
                return None  # arrives later (an event adds it): judged when it is there
            centre = world.cube_position(object_id)
            if primitive == "stack":
                centre = centre + np.array([0, 0, CUBE_SIZE + STACK_GAP])
            solution, yaw = _solve(sim, side, centre + np.array([0, 0, APPROACH_HEIGHT]),
                                   _yaw_candidates(world.cube_yaw(object_id)),
                                   seed=NEUTRAL_Q, what=f"the approach to {object_id}")
            _solve_at(sim, side, centre, yaw, solution.q, object_id)
        else:
            return f"unknown primitive {primitive!r}"
    except _Failed as exc:
        return str(exc)
    return None
