"""The running simulation: a World, the clock, and what happens while time passes.

Time advances only through ``Simulation.advance``: in control ticks of ``CONTROL_PERIOD``, each
of which runs the active controls (arm trajectories, gripper ramps), steps the physics and then
calls the periodic hooks (camera frames, scripted events, the simulated person, recording) whose
time has come. Hooks see the world; they never advance time themselves.

``stop``, when set, is checked at every tick: once it is set, advancing raises
``SimulationStopped``, so that a primitive or a trajectory many seconds long ends at once when
the service is stopped. ``interrupted`` (set by a run: ``Executor``) is checked at every tick
too: once it says so, advancing raises ``RunInterrupted``, and only that run ends (the person
stopped it); ``halt`` then holds the arms and fingers where they are.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
import threading
from dataclasses import dataclass, field

import numpy as np

from services.robot import baxter
from services.robot.ik import ArmIk
from services.robot.trajectory import JointTrajectory
from services.robot.world_model import World

log = logging.getLogger(__name__)

CONTROL_PERIOD = 0.01   # s: servo set-points are updated at 100 Hz


class SimulationStopped(RuntimeError):
    """Time was asked to advance after the simulation's ``stop`` event was set."""


class RunInterrupted(RuntimeError):
    """Time was asked to advance after the run in progress was asked to stop."""


@dataclass
class Hook:
    """A function of the world called every ``period`` seconds of simulated time."""

    name: str
    period: float
    fn: Callable[[World], None]
    next_due: float = 0.0


@dataclass
class _ArmMotion:
    trajectory: JointTrajectory
    started: float


@dataclass
class _GripperRamp:
    target: float
    rate: float  # m/s per finger


@dataclass
class Simulation:
    """A World with its clock, its hooks and the servo set-points the primitives command."""

    world: World
    hooks: list[Hook] = field(default_factory=list)
    stop: threading.Event | None = None

    def __post_init__(self) -> None:
        self.ik = ArmIk.for_world(self.world)
        self._steps_per_tick = max(1, round(CONTROL_PERIOD / self.world.model.opt.timestep))
        self._arm_motion: dict[str, _ArmMotion] = {}
        self._gripper: dict[str, _GripperRamp] = {}
        self._held: dict[str, np.ndarray] = {}
        # Whether the run in progress is to stop now (its Executor's; None: no run).
        self.interrupted: Callable[[], bool] | None = None
        model = self.world.model
        # Velocity feed-forward for the position servos: ctrl = q + (kv / kp) qdot_desired, so
        # that a servo force kp (ctrl - q) - kv qdot tracks a moving set-point without lag.
        self._lead = {}
        for side in baxter.SIDES:
            ids = [model.actuator(baxter.arm_actuator_name(side, j)).id for j in baxter.JOINTS]
            kp = model.actuator_gainprm[ids, 0]
            kv = -model.actuator_biasprm[ids, 2]
            self._lead[side] = kv / kp

    @property
    def time(self) -> float:
        return self.world.time

    def add_hook(self, name: str, period: float, fn: Callable[[World], None]) -> Hook:
        hook = Hook(name=name, period=period, fn=fn, next_due=self.world.time)
        self.hooks.append(hook)
        return hook

    def remove_hook(self, hook: Hook) -> None:
        if hook in self.hooks:
            self.hooks.remove(hook)

    # --- commands -------------------------------------------------------------------------

    def move_arm(self, side: str, trajectory: JointTrajectory) -> None:
        """Start following ``trajectory`` with ``side``'s arm now."""
        self._arm_motion[side] = _ArmMotion(trajectory=trajectory, started=self.world.time)

    def stop_arm(self, side: str) -> None:
        """Abandon ``side``'s trajectory and hold the arm where it is now."""
        self._arm_motion.pop(side, None)
        self._held[side] = self.world.arm_qpos(side)
        self.world.command_arm(side, self._held[side])

    def halt(self) -> None:
        """Abandon every trajectory and finger ramp: both arms and their fingers held where
        they are now (a cube in a closed hand stays in it)."""
        for side in baxter.SIDES:
            self.stop_arm(side)
        self._gripper.clear()

    def arm_busy(self, side: str) -> bool:
        return side in self._arm_motion

    def command_gripper(self, side: str, per_finger: float,
                        rate: float = baxter.FINGER_VELOCITY) -> None:
        """Ramp ``side``'s finger set-point to ``per_finger`` (m from the centre line)."""
        self._gripper[side] = _GripperRamp(target=float(np.clip(per_finger, 0.0,
                                                                baxter.FINGER_OPEN)),
                                           rate=rate)

    def arm_setpoint(self, side: str) -> np.ndarray:
        """Where ``side``'s arm is being held or is heading now (its trajectory's position)."""
        motion = self._arm_motion.get(side)
        if motion is None:
            return self._held[side] if side in self._held else self.world.arm_qpos(side)
        q, _ = motion.trajectory.sample(self.world.time - motion.started)
        return q

    # --- time -----------------------------------------------------------------------------

    def advance(self, seconds: float) -> None:
        """Run controls, physics and hooks for ``seconds`` of simulated time."""
        end = self.world.time + seconds - 1e-9
        while self.world.time < end:
            self._check_stop()
            self._tick()

    def advance_until(self, done: Callable[[], bool], timeout: float) -> bool:
        """Advance until ``done()`` or ``timeout`` seconds passed; whether ``done()`` came."""
        end = self.world.time + timeout
        while self.world.time < end:
            if done():
                return True
            self._check_stop()
            self._tick()
        return done()

    def _check_stop(self) -> None:
        if self.stop is not None and self.stop.is_set():
            raise SimulationStopped(f"the simulation was stopped at {self.world.time:.2f} s")
        if self.interrupted is not None and self.interrupted():
            raise RunInterrupted(f"the run was stopped at {self.world.time:.2f} s")

    def _tick(self) -> None:
        now = self.world.time
        for side, motion in list(self._arm_motion.items()):
            t = now - motion.started
            q, qd = motion.trajectory.sample(t)
            self.world.command_arm(side, q + self._lead[side] * qd)
            if t >= motion.trajectory.duration:
                self._held[side] = motion.trajectory.end
                self.world.command_arm(side, motion.trajectory.end)
                del self._arm_motion[side]
        for side, ramp in list(self._gripper.items()):
            current = self.world.finger_command(side)
            step = ramp.rate * CONTROL_PERIOD
            nxt = current + np.clip(ramp.target - current, -step, step)
            self.world.command_fingers(side, nxt)
            if nxt == ramp.target:
                del self._gripper[side]
        self.world.step(self._steps_per_tick)
        now = self.world.time
        for hook in list(self.hooks):
            if now + 1e-9 >= hook.next_due:
                hook.next_due = max(hook.next_due + hook.period, now)
                hook.fn(self.world)
