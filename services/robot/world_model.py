"""The simulated world of a scene: Baxter, the table, cubes and lidded bins, as one MjSpec.

``build_spec(scene)`` makes the model; ``World`` wraps the compiled model and its data with named
accessors (``cube_position("cube_red_1")``, ``lid_closed("bin_left")``) so that primitives,
events and tests never index ``qpos`` by hand. ``World.final_world()`` reads the world back out
in the scene format; it is simulator ground truth, for the final report and for tests — the
controller's sensors come from perception, never from here.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from common.messages import RgbdFrame
from common.scenes import BIN_SIZE, CUBE_SIZE, TABLE_X, TABLE_Y, Scene, SceneError, SceneObject
from services.robot import baxter
from services.robot.camera import add_overhead_camera, render_frame
from services.robot.viewer import add_viewer

log = logging.getLogger(__name__)

# The table top in the base frame: a 75 cm table beside Baxter on its 93 cm pedestal.
TABLE_TOP_Z = 0.75 - baxter.PEDESTAL_HEIGHT
TABLE_THICKNESS = 0.04
TABLE_MARGIN = 0.05            # table top beyond the area scenes may use
CUBE_MASS = 0.06               # kg, a 4.5 cm hardwood cube
CUBE_FRICTION = (1.0, 0.005, 0.0001)
BIN_WALL_HEIGHT = 0.09
BIN_WALL = 0.01                # wall and floor thickness
LID_THICKNESS = 0.008
LID_OPEN_ANGLE = 1.75          # rad about the hinge at the bin's far edge: leaning back past upright
LID_CLOSED_BELOW = 0.3         # rad: a lid opened less than this covers its bin
LID_KP = 25.0                  # N·m/rad, tuned: opens or closes in ~1 s, holds against gravity
LID_MASS = 0.3
LID_HINGE_OUT = 0.006         # hinge beyond the far wall's outer face
PARK_X = -0.9                  # where removed and not-yet-added cubes wait: behind the robot
SETTLE_SECONDS = 0.3

CUBE_RGBA = {"red": (0.85, 0.08, 0.08, 1.0), "green": (0.10, 0.65, 0.15, 1.0),
             "blue": (0.08, 0.20, 0.85, 1.0)}
TABLE_RGBA = (0.62, 0.60, 0.56, 1.0)   # light grey-beige
BIN_RGBA = (0.45, 0.30, 0.16, 1.0)    # brown
LID_RGBA = (0.42, 0.42, 0.45, 1.0)    # grey

TIMESTEP = 0.002


@dataclass(frozen=True)
class Placement:
    """Where a cube starts: a pose, and whether it is parked off the table."""

    position: tuple[float, float, float]
    parked: bool = False


def _cube_names(cube_id: str) -> tuple[str, str, str]:
    return cube_id, f"{cube_id}_free", f"{cube_id}_geom"


def lid_joint_name(bin_id: str) -> str:
    return f"{bin_id}_lid_hinge"


def lid_actuator_name(bin_id: str) -> str:
    return f"{bin_id}_lid_servo"


def park_position(index: int) -> tuple[float, float, float]:
    """The resting place, on the floor behind the robot, of the ``index``-th parked cube."""
    floor = -baxter.PEDESTAL_HEIGHT
    return (PARK_X - 0.08 * (index // 8), -0.35 + 0.1 * (index % 8), floor + CUBE_SIZE / 2)


def initial_placements(scene: Scene) -> dict[str, Placement]:
    """The starting pose of every cube of ``scene``, and of cubes its events add later (parked)."""
    placements: dict[str, Placement] = {}
    in_bin: dict[str, int] = {}
    for cube in scene.cubes:
        base = scene.base_of(cube.id)
        height = scene.stack_height(cube.id)
        if base.in_ is not None:
            bin_ = scene.get(base.in_)
            slot = in_bin.get(bin_.id, 0)
            in_bin[bin_.id] = slot + 1
            dx = (slot % 3 - 1) * 0.06
            dy = (slot // 3 % 3 - 1) * 0.06
            z = TABLE_TOP_Z + BIN_WALL + CUBE_SIZE / 2 + height * CUBE_SIZE + 0.04 * (slot // 9)
            placements[cube.id] = Placement((bin_.position[0] + dx, bin_.position[1] + dy, z))
        else:
            x, y = base.position
            placements[cube.id] = Placement((x, y, TABLE_TOP_Z + CUBE_SIZE / 2
                                             + height * CUBE_SIZE))
    parked = 0
    for event in scene.events:
        if event.do == "add_cube" and event.target not in placements:
            placements[event.target] = Placement(park_position(parked), parked=True)
            parked += 1
    return placements


def _added_cube_colors(scene: Scene) -> dict[str, str]:
    colors = {c.id: c.color for c in scene.cubes}
    for event in scene.events:
        if event.do == "add_cube" and event.cube is not None:
            colors[event.target] = event.cube.color
    return colors


def build_spec(scene: Scene) -> mujoco.MjSpec:
    """The whole world of ``scene`` as an MjSpec: robot, table, bins with lids, cubes, the
    overhead camera and the viewer."""
    spec = mujoco.MjSpec()
    spec.modelname = f"specrepair_{scene.name}".replace("-", "_")
    spec.compiler.degree = False  # every angle here is in radians, as in the URDF
    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 5.0
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 960
    spec.visual.quality.shadowsize = 0
    spec.visual.headlight.ambient = [0.3, 0.3, 0.3]
    spec.visual.headlight.diffuse = [0.25, 0.25, 0.25]
    spec.visual.headlight.specular = [0.0, 0.0, 0.0]
    world = spec.worldbody
    world.add_light(name="ceiling", pos=[0.6, 0.0, 2.0], dir=[0, 0, -1],
                    diffuse=[0.45, 0.45, 0.45], specular=[0.05, 0.05, 0.05], castshadow=False,
                    type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE,
                   pos=[0, 0, -baxter.PEDESTAL_HEIGHT], size=[4, 4, 0.1],
                   rgba=[0.3, 0.32, 0.35, 1], contype=baxter.WORLD_CONTYPE,
                   conaffinity=baxter.FIXTURE_CONAFFINITY)
    baxter.add_baxter(spec)
    _add_table(world)
    for bin_ in scene.bins:
        _add_bin(spec, world, bin_)
    colors = _added_cube_colors(scene)
    for cube_id, placement in initial_placements(scene).items():
        _add_cube(world, cube_id, colors[cube_id], placement.position)
    add_overhead_camera(world)
    add_viewer(spec)
    return spec


def _add_table(world: mujoco.MjsBody) -> None:
    x0, x1 = TABLE_X[0] - TABLE_MARGIN, TABLE_X[1] + TABLE_MARGIN
    y0, y1 = TABLE_Y[0] - TABLE_MARGIN, TABLE_Y[1] + TABLE_MARGIN
    table = world.add_body(name="table", pos=[(x0 + x1) / 2, (y0 + y1) / 2, TABLE_TOP_Z])
    table.add_geom(name="table_top", type=mujoco.mjtGeom.mjGEOM_BOX,
                   pos=[0, 0, -TABLE_THICKNESS / 2],
                   size=[(x1 - x0) / 2, (y1 - y0) / 2, TABLE_THICKNESS / 2],
                   rgba=list(TABLE_RGBA), contype=baxter.WORLD_CONTYPE,
                   conaffinity=baxter.FIXTURE_CONAFFINITY)
    leg_height = TABLE_TOP_Z + baxter.PEDESTAL_HEIGHT - TABLE_THICKNESS
    for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        table.add_geom(name=f"table_leg_{i}", type=mujoco.mjtGeom.mjGEOM_BOX,
                       pos=[sx * ((x1 - x0) / 2 - 0.04), sy * ((y1 - y0) / 2 - 0.04),
                            -TABLE_THICKNESS - leg_height / 2],
                       size=[0.025, 0.025, leg_height / 2], rgba=[0.4, 0.4, 0.4, 1],
                       contype=0, conaffinity=0)


def _add_bin(spec: mujoco.MjSpec, world: mujoco.MjsBody, bin_: SceneObject) -> None:
    """An open box on the table, and a lid hinged on its far edge, driven by a servo."""
    half_x, half_y = BIN_SIZE[0] / 2, BIN_SIZE[1] / 2
    body = world.add_body(name=bin_.id, pos=[bin_.position[0], bin_.position[1], TABLE_TOP_Z])

    def wall(name: str, pos, size) -> None:
        body.add_geom(name=f"{bin_.id}_{name}", type=mujoco.mjtGeom.mjGEOM_BOX, pos=pos,
                      size=size, rgba=list(BIN_RGBA), contype=baxter.WORLD_CONTYPE,
                      conaffinity=baxter.FIXTURE_CONAFFINITY)

    wall("floor", [0, 0, BIN_WALL / 2], [half_x, half_y, BIN_WALL / 2])
    wall_z = BIN_WALL_HEIGHT / 2
    wall("wall_near", [-half_x + BIN_WALL / 2, 0, wall_z], [BIN_WALL / 2, half_y, wall_z])
    wall("wall_far", [half_x - BIN_WALL / 2, 0, wall_z], [BIN_WALL / 2, half_y, wall_z])
    wall("wall_left", [0, half_y - BIN_WALL / 2, wall_z], [half_x, BIN_WALL / 2, wall_z])
    wall("wall_right", [0, -half_y + BIN_WALL / 2, wall_z], [half_x, BIN_WALL / 2, wall_z])
    # The hinge sits just outside the far wall and 1 mm above the walls' top, so that the lid
    # swings clear of the walls and, closed, lies on its joint limit over the bin.
    hinge_x = half_x + LID_HINGE_OUT
    lid = body.add_body(name=f"{bin_.id}_lid", pos=[hinge_x, 0, BIN_WALL_HEIGHT + 0.001])
    lid.add_joint(name=lid_joint_name(bin_.id), type=mujoco.mjtJoint.mjJNT_HINGE,
                  axis=[0, 1, 0], range=[0.0, LID_OPEN_ANGLE + 0.1],
                  limited=mujoco.mjtLimited.mjLIMITED_TRUE, damping=0.5, armature=0.01)
    panel_half_x = half_x + LID_HINGE_OUT
    lid.add_geom(name=f"{bin_.id}_lid_panel", type=mujoco.mjtGeom.mjGEOM_BOX,
                 pos=[-panel_half_x, 0, LID_THICKNESS / 2],
                 size=[panel_half_x, half_y + 0.005, LID_THICKNESS / 2],
                 rgba=list(LID_RGBA), mass=LID_MASS, contype=baxter.WORLD_CONTYPE,
                 conaffinity=baxter.FIXTURE_CONAFFINITY)
    lid.add_geom(name=f"{bin_.id}_lid_handle", type=mujoco.mjtGeom.mjGEOM_BOX,
                 pos=[-2 * panel_half_x + 0.02, 0, LID_THICKNESS + 0.008],
                 size=[0.01, 0.04, 0.008], rgba=[0.2, 0.2, 0.22, 1], mass=0.02,
                 contype=0, conaffinity=0)
    act = spec.add_actuator(name=lid_actuator_name(bin_.id), target=lid_joint_name(bin_.id),
                            trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.set_to_position(kp=LID_KP, dampratio=1.0)
    act.ctrlrange = [0.0, LID_OPEN_ANGLE]
    act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    act.forcerange = [-6.0, 6.0]
    act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE


def _add_cube(world: mujoco.MjsBody, cube_id: str, color: str, position) -> None:
    body_name, joint_name, geom_name = _cube_names(cube_id)
    body = world.add_body(name=body_name, pos=list(position))
    body.add_freejoint(name=joint_name)
    half = CUBE_SIZE / 2
    body.add_geom(name=geom_name, type=mujoco.mjtGeom.mjGEOM_BOX, size=[half, half, half],
                  mass=CUBE_MASS, rgba=list(CUBE_RGBA[color]), friction=list(CUBE_FRICTION),
                  contype=baxter.WORLD_CONTYPE, conaffinity=baxter.WORLD_CONAFFINITY)


class World:
    """A compiled scene with named accessors. Time advances only through ``step``."""

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self.spec = build_spec(scene)
        self.model = self.spec.compile()
        self.data = mujoco.MjData(self.model)
        placements = initial_placements(scene)
        self.cube_ids: list[str] = list(placements)
        self.cube_colors = _added_cube_colors(scene)
        self.parked: set[str] = {c for c, p in placements.items() if p.parked}
        self.bin_ids: list[str] = [b.id for b in scene.bins]
        self._cube_qpos = {c: self.model.joint(_cube_names(c)[1]).qposadr[0]
                           for c in self.cube_ids}
        self._cube_qvel = {c: self.model.joint(_cube_names(c)[1]).dofadr[0]
                           for c in self.cube_ids}
        self._cube_geom = {c: self.model.geom(_cube_names(c)[2]).id for c in self.cube_ids}
        self._cube_body = {c: self.model.body(c).id for c in self.cube_ids}
        self._geom_cube = {g: c for c, g in self._cube_geom.items()}
        self._arm_qpos = {s: np.array([self.model.joint(baxter.joint_name(s, j)).qposadr[0]
                                       for j in baxter.JOINTS]) for s in baxter.SIDES}
        self._arm_dof = {s: np.array([self.model.joint(baxter.joint_name(s, j)).dofadr[0]
                                      for j in baxter.JOINTS]) for s in baxter.SIDES}
        self._arm_act = {s: np.array([self.model.actuator(baxter.arm_actuator_name(s, j)).id
                                      for j in baxter.JOINTS]) for s in baxter.SIDES}
        self._finger_qpos = {s: [self.model.joint(baxter.finger_joint_name(s, f)).qposadr[0]
                                 for f in "ab"] for s in baxter.SIDES}
        self._finger_act = {s: [self.model.actuator(baxter.finger_actuator_name(s, f)).id
                                for f in "ab"] for s in baxter.SIDES}
        self._pad_geom = {s: [self.model.geom(baxter.pad_geom_name(s, f)).id for f in "ab"]
                          for s in baxter.SIDES}
        self._grasp_site = {s: self.model.site(baxter.grasp_site_name(s)).id
                            for s in baxter.SIDES}
        self._lid_qpos = {b: self.model.joint(lid_joint_name(b)).qposadr[0] for b in self.bin_ids}
        link_bits = {s: baxter.ARM_BIT[s] | baxter.LINK_BIT for s in baxter.SIDES}
        self._link_side = {g: s for g in range(self.model.ngeom) for s in baxter.SIDES
                           if self.model.geom_contype[g] == link_bits[s]}
        self._lid_act = {b: self.model.actuator(lid_actuator_name(b)).id for b in self.bin_ids}
        self.reset()

    # --- time -----------------------------------------------------------------------------

    def reset(self) -> None:
        """Back to the scene's start: arms in the neutral pose, lids as the scene says."""
        mujoco.mj_resetData(self.model, self.data)
        for side in baxter.SIDES:
            neutral = np.array([baxter.NEUTRAL[j] for j in baxter.JOINTS])
            self.data.qpos[self._arm_qpos[side]] = neutral
            self.data.ctrl[self._arm_act[side]] = neutral
            for adr, act in zip(self._finger_qpos[side], self._finger_act[side]):
                self.data.qpos[adr] = baxter.FINGER_OPEN
                self.data.ctrl[act] = baxter.FINGER_OPEN
        for bin_ in self.scene.bins:
            angle = 0.0 if bin_.lid else LID_OPEN_ANGLE
            self.data.qpos[self._lid_qpos[bin_.id]] = angle
            self.data.ctrl[self._lid_act[bin_.id]] = angle
        self.parked = {c for c, p in initial_placements(self.scene).items() if p.parked}
        mujoco.mj_forward(self.model, self.data)

    @property
    def time(self) -> float:
        return float(self.data.time)

    def step(self, n: int = 1) -> None:
        """Advance the physics ``n`` timesteps."""
        mujoco.mj_step(self.model, self.data, nstep=n)

    # --- cubes ----------------------------------------------------------------------------

    def has_cube(self, cube_id: str) -> bool:
        return cube_id in self._cube_qpos

    def _check_cube(self, cube_id: str) -> None:
        if cube_id not in self._cube_qpos:
            raise KeyError(f"no cube {cube_id!r} in scene {self.scene.name!r} "
                           f"(cubes: {', '.join(self.cube_ids)})")

    def cube_position(self, cube_id: str) -> np.ndarray:
        """Centre of the cube in the base frame (metres)."""
        self._check_cube(cube_id)
        adr = self._cube_qpos[cube_id]
        return self.data.qpos[adr:adr + 3].copy()

    def cube_quat(self, cube_id: str) -> np.ndarray:
        self._check_cube(cube_id)
        adr = self._cube_qpos[cube_id]
        return self.data.qpos[adr + 3:adr + 7].copy()

    def cube_yaw(self, cube_id: str) -> float:
        """Rotation of the cube about the vertical, folded to [-pi/4, pi/4) (a cube's symmetry)."""
        w, x, y, z = self.cube_quat(cube_id)
        yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
        return (yaw + math.pi / 4) % (math.pi / 2) - math.pi / 4

    def set_cube_pose(self, cube_id: str, position, quat=(1.0, 0.0, 0.0, 0.0)) -> None:
        """Place a cube kinematically, at rest. Only the environment (events.py) does this."""
        self._check_cube(cube_id)
        adr, dof = self._cube_qpos[cube_id], self._cube_qvel[cube_id]
        self.data.qpos[adr:adr + 3] = position
        self.data.qpos[adr + 3:adr + 7] = quat
        self.data.qvel[dof:dof + 6] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def cube_on_table(self, cube_id: str) -> bool:
        """Resting on the table top (not on a cube, not in a bin, not lifted)."""
        x, y, z = self.cube_position(cube_id)
        return (abs(z - (TABLE_TOP_Z + CUBE_SIZE / 2)) < 0.01 and self.bin_containing(x, y) is None
                and self._over_table(x, y))

    @staticmethod
    def _over_table(x: float, y: float) -> bool:
        return (TABLE_X[0] - TABLE_MARGIN <= x <= TABLE_X[1] + TABLE_MARGIN
                and TABLE_Y[0] - TABLE_MARGIN <= y <= TABLE_Y[1] + TABLE_MARGIN)

    def cube_resting_on(self, cube_id: str) -> str | None:
        """The cube directly under ``cube_id`` that it rests on, if any."""
        p = self.cube_position(cube_id)
        for other in self.cube_ids:
            if other == cube_id or other in self.parked:
                continue
            q = self.cube_position(other)
            if (np.hypot(*(p[:2] - q[:2])) < CUBE_SIZE * 0.6
                    and abs(p[2] - q[2] - CUBE_SIZE) < 0.01):
                return other
        return None

    def cube_under(self, cube_id: str) -> str | None:
        """The cube resting directly on ``cube_id``, if any."""
        for other in self.cube_ids:
            if other != cube_id and other not in self.parked:
                if self.cube_resting_on(other) == cube_id:
                    return other
        return None

    def touching(self, geom_id: int, other_geom_id: int) -> bool:
        """Whether the two geoms are in contact now."""
        for i in range(self.data.ncon):
            c = self.data.contact[i]
            if {c.geom1, c.geom2} == {geom_id, other_geom_id}:
                return True
        return False

    def cubes_touching_geom(self, geom_id: int) -> set[str]:
        found = set()
        for i in range(self.data.ncon):
            c = self.data.contact[i]
            if c.geom1 == geom_id and c.geom2 in self._geom_cube:
                found.add(self._geom_cube[c.geom2])
            elif c.geom2 == geom_id and c.geom1 in self._geom_cube:
                found.add(self._geom_cube[c.geom1])
        return found

    # --- bins -----------------------------------------------------------------------------

    def _check_bin(self, bin_id: str) -> None:
        if bin_id not in self._lid_qpos:
            raise KeyError(f"no bin {bin_id!r} in scene {self.scene.name!r} "
                           f"(bins: {', '.join(self.bin_ids) or 'none'})")

    def bin_position(self, bin_id: str) -> tuple[float, float]:
        self._check_bin(bin_id)
        return self.scene.get(bin_id).position

    def bin_on_side(self, side: str) -> str | None:
        b = self.scene.bin_on_side(side)
        return None if b is None else b.id

    def lid_angle(self, bin_id: str) -> float:
        self._check_bin(bin_id)
        return float(self.data.qpos[self._lid_qpos[bin_id]])

    def lid_closed(self, bin_id: str) -> bool:
        return self.lid_angle(bin_id) < LID_CLOSED_BELOW

    def command_lid(self, bin_id: str, *, closed: bool) -> None:
        """Drive the lid's servo to shut or open it; it gets there over about a second."""
        self._check_bin(bin_id)
        self.data.ctrl[self._lid_act[bin_id]] = 0.0 if closed else LID_OPEN_ANGLE

    def bin_containing(self, x: float, y: float) -> str | None:
        """The bin whose inside covers the point (x, y), if any."""
        for bin_id in self.bin_ids:
            bx, by = self.bin_position(bin_id)
            if (abs(x - bx) < BIN_SIZE[0] / 2 - BIN_WALL / 2
                    and abs(y - by) < BIN_SIZE[1] / 2 - BIN_WALL / 2):
                return bin_id
        return None

    def cube_in_bin(self, cube_id: str) -> str | None:
        """The bin a cube lies in (inside its walls, below their top), if any."""
        x, y, z = self.cube_position(cube_id)
        bin_id = self.bin_containing(x, y)
        if bin_id is not None and z < TABLE_TOP_Z + BIN_WALL_HEIGHT:
            return bin_id
        return None

    # --- arms -----------------------------------------------------------------------------

    def arm_qpos(self, side: str) -> np.ndarray:
        return self.data.qpos[self._arm_qpos[side]].copy()

    def arm_qvel(self, side: str) -> np.ndarray:
        return self.data.qvel[self._arm_dof[side]].copy()

    def arm_qpos_addresses(self, side: str) -> np.ndarray:
        return self._arm_qpos[side]

    def arm_dof_addresses(self, side: str) -> np.ndarray:
        return self._arm_dof[side]

    def command_arm(self, side: str, q: np.ndarray) -> None:
        self.data.ctrl[self._arm_act[side]] = q

    def command_fingers(self, side: str, per_finger: float) -> None:
        for act in self._finger_act[side]:
            self.data.ctrl[act] = per_finger

    def finger_command(self, side: str) -> float:
        return float(self.data.ctrl[self._finger_act[side][0]])

    def finger_gap(self, side: str) -> float:
        """Distance between the two pads' inner faces (metres)."""
        return float(sum(self.data.qpos[a] for a in self._finger_qpos[side]))

    def grasp_site_id(self, side: str) -> int:
        return self._grasp_site[side]

    def grasp_position(self, side: str) -> np.ndarray:
        return self.data.site_xpos[self._grasp_site[side]].copy()

    def held_cube(self, side: str) -> str | None:
        """The cube both pads of ``side`` touch, if any (contact only; primitives add the gap)."""
        a, b = (self.cubes_touching_geom(g) for g in self._pad_geom[side])
        both = sorted(a & b)
        return both[0] if both else None

    def link_contacts(self) -> list[tuple[str, str]]:
        """(arm link geom, what it touches) for every contact of an arm link now: a fixture
        (table, bin, lid, floor) or the other arm's link. Grippers are not links."""
        found = []
        for i in range(self.data.ncon):
            c = self.data.contact[i]
            for link, other in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
                if link in self._link_side and (other not in self._link_side or link < other):
                    found.append((self.model.geom(link).name, self.model.geom(other).name))
        return found

    # --- the world read back --------------------------------------------------------------

    def final_world(self) -> Scene:
        """The world now, in the scene format: ``in`` for a cube in a bin, ``on`` for a stack.

        A cube in a gripper is ``held_by`` that hand. Cubes that are nowhere in the format's
        terms (parked, fallen off the table) are left out. Simulator ground truth: for reports
        and tests, never the controller's sensors.
        """
        objects: list[SceneObject] = []
        held = {self.held_cube(side): side for side in ("left", "right")}
        for cube_id in self.cube_ids:
            if cube_id in self.parked:
                continue
            color = self.cube_colors[cube_id]
            if cube_id in held:
                objects.append(SceneObject(id=cube_id, type="cube", color=color,
                                           held_by=held[cube_id]))
                continue
            bin_id = self.cube_in_bin(cube_id)
            below = self.cube_resting_on(cube_id)
            x, y, _ = self.cube_position(cube_id)
            if bin_id is not None:
                objects.append(SceneObject(id=cube_id, type="cube", color=color, in_=bin_id))
            elif below is not None:
                objects.append(SceneObject(id=cube_id, type="cube", color=color, on=below))
            elif (self.cube_on_table(cube_id) and TABLE_X[0] <= x <= TABLE_X[1]
                  and TABLE_Y[0] <= y <= TABLE_Y[1]):
                objects.append(SceneObject(id=cube_id, type="cube", color=color,
                                           position=(round(float(x), 4), round(float(y), 4))))
            else:
                log.info("final world: cube %s at %s is not on the table, a cube or in a bin",
                         cube_id, np.round(self.cube_position(cube_id), 3).tolist())
        for bin_ in self.scene.bins:
            objects.append(SceneObject(id=bin_.id, type="bin", side=bin_.side,
                                       position=bin_.position, lid=self.lid_closed(bin_.id)))
        try:
            return Scene(name=self.scene.name, task=self.scene.task, objects=objects)
        except SceneError as exc:
            raise SceneError(f"final world of {self.scene.name!r} does not fit the scene "
                             f"format: {exc}") from None


def settle(world: World, seconds: float = SETTLE_SECONDS) -> None:
    """Let contacts and servos come to rest before anything is measured or rendered."""
    world.step(max(1, round(seconds / world.model.opt.timestep)))


def scene_frame(scene: Scene, seq: int = 0) -> RgbdFrame:
    """Build ``scene``, let it settle and render one frame of it with the overhead camera."""
    world = World(scene)
    settle(world)
    return render_frame(world, seq)
