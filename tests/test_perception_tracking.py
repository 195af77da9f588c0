"""Ids across frames, occlusion (an arm over a cube), removed and moved cubes."""

from __future__ import annotations

import math

import msgspec
import numpy as np
import pytest

from common.messages import RgbdFrame
from common.scenes import CUBE_SIZE, Scene, SceneObject, load_scene
from services.perception.core import Perceiver
from services.perception.frames import frame_arrays_checked
from services.perception.geometry import CameraModel
from tests.test_perception_accuracy import rendered  # noqa: F401  (fixture: robot-rendered frames)

ARM_HEIGHT = 0.30     # m above the table: an arm passing over


def _camera(frame: RgbdFrame) -> CameraModel:
    _, _, extrinsics = frame_arrays_checked(frame)
    return CameraModel(frame.width, frame.height, frame.fx, frame.fy, frame.cx, frame.cy,
                       extrinsics)


def occlude(frame: RgbdFrame, x: float, y: float, half: float, *, seq: int,
            table_z: float = -0.18) -> RgbdFrame:
    """``frame`` with a dark grey slab ARM_HEIGHT above the table hiding the square of
    half-side ``half`` around (x, y) at a cube's top height, as an arm passing over it would."""
    rgb, depth, _ = frame_arrays_checked(frame)
    rgb, depth = rgb.copy(), depth.copy()
    camera = _camera(frame)
    corners = camera.project(np.array([[x + dx, y + dy, table_z + CUBE_SIZE]
                                       for dx in (-half, half) for dy in (-half, half)]))
    u0, v0 = np.floor(corners[:, :2].min(axis=0)).astype(int)
    u1, v1 = np.ceil(corners[:, :2].max(axis=0)).astype(int)
    rgb[v0:v1, u0:u1] = (40, 40, 42)
    depth[v0:v1, u0:u1] = camera.project(np.array([x, y, table_z + ARM_HEIGHT]))[2]
    return msgspec.structs.replace(frame, seq=seq, rgb=rgb.tobytes(), depth=depth.tobytes())


def moved(scene: Scene, name: str, **positions: tuple[float, float]) -> Scene:
    """``scene`` with some cubes at new positions (and cubes mapped to None removed)."""
    objects = []
    for o in scene.objects:
        if o.id in positions:
            if positions[o.id] is None:
                continue
            o = msgspec.structs.replace(o, position=positions[o.id])
        objects.append(o)
    return Scene(name=name, task=scene.task, objects=objects)


@pytest.fixture(scope="module")
def sorting():
    return load_scene("sorting-04")


def test_an_occluded_cube_is_kept_unobserved_and_comes_back(sorting, rendered):
    frame = rendered(sorting)
    perceiver = Perceiver(sorting)
    first = perceiver.perceive(frame)
    before = first.world.get("cube_red_2").position
    hidden = perceiver.perceive(occlude(frame, *before, half=0.06, seq=1))
    assert hidden.unobserved == ["cube_red_2"]
    assert hidden.world.get("cube_red_2").position == before
    assert hidden.sensors["observed_cube_red_2"] is False
    assert hidden.sensors["observed_cube_red_1"] is True
    back = perceiver.perceive(msgspec.structs.replace(frame, seq=2))
    assert back.unobserved == [] and back.sensors["observed_cube_red_2"] is True
    assert back.world.get("cube_red_2").position == before


def test_a_half_hidden_cube_is_kept(sorting, rendered):
    frame = rendered(sorting)
    perceiver = Perceiver(None, task="sorting")
    first = perceiver.perceive(frame)
    blue = next(c for c in first.world.cubes if c.position == first.world.get("cube_blue_2").position)
    x, y = blue.position
    # An arm edge over half the cube: what shows is a fragment, not a cube.
    half = perceiver.perceive(occlude(frame, x + CUBE_SIZE * 0.55, y, half=CUBE_SIZE * 0.6,
                                      seq=1))
    assert blue.id in half.unobserved
    assert len(half.world.cubes) == len(first.world.cubes)


def test_a_stack_under_an_arm_keeps_its_levels(rendered):
    scene = load_scene("stacking-05")
    frame = rendered(scene)
    perceiver = Perceiver(scene)
    perceiver.perceive(frame)
    hidden = perceiver.perceive(occlude(frame, 0.64, 0.0, half=0.06, seq=1))
    assert hidden.unobserved == ["cube_blue_1", "cube_green_1", "cube_red_1"]
    assert hidden.world.get("cube_red_1").on == "cube_blue_1"
    assert hidden.sensors["understack_cube_green"] is True


def test_ids_are_stable_when_cubes_move_a_little(sorting, rendered):
    perceiver = Perceiver(None, task="sorting")
    first = perceiver.perceive(rendered(sorting))
    names = {c.id: c.position for c in first.world.cubes}
    nudged = moved(sorting, "nudged", **{c.id: (c.position[0] + 0.03, c.position[1] - 0.02)
                                         for c in sorting.cubes})
    second = perceiver.perceive(msgspec.structs.replace(rendered(nudged), seq=1))
    for cube in second.world.cubes:
        x, y = names[cube.id]
        assert math.dist(cube.position, (x + 0.03, y - 0.02)) < 0.01, cube.id


def test_a_cube_moved_far_keeps_its_id_and_a_removed_one_ends(rendered):
    scene = load_scene("sorting-02")                      # one red, one blue
    perceiver = Perceiver(scene)
    perceiver.perceive(rendered(scene))
    far = moved(scene, "far", cube_red_1=(0.85, 0.30))
    state = perceiver.perceive(msgspec.structs.replace(rendered(far), seq=1))
    assert math.dist(state.world.get("cube_red_1").position, (0.85, 0.30)) < 0.01
    gone = moved(scene, "gone", cube_blue_1=None)
    state = perceiver.perceive(msgspec.structs.replace(rendered(gone), seq=2))
    assert [c.id for c in state.world.cubes] == ["cube_red_1"]
    assert state.sensors["observed_cube_blue"] is False   # gone: not observed, not unknown


def test_a_new_cube_gets_the_next_free_id(rendered):
    scene = load_scene("sorting-02")
    perceiver = Perceiver(scene)
    perceiver.perceive(rendered(scene))
    extra = Scene(name="extra", task="sorting", objects=[
        *scene.objects, SceneObject(id="cube_red_9", type="cube", color="red",
                                    position=(0.80, -0.30))])
    state = perceiver.perceive(msgspec.structs.replace(rendered(extra), seq=1))
    assert sorted(c.id for c in state.world.cubes) == ["cube_blue_1", "cube_red_1", "cube_red_2"]
    assert math.dist(state.world.get("cube_red_2").position, (0.80, -0.30)) < 0.01
    assert state.sensors["observed_cube_red_1"] and state.sensors["observed_cube_red_2"]


def test_a_cube_dropped_in_an_open_bin_is_in_it(rendered):
    scene = load_scene("sorting-02")
    perceiver = Perceiver(scene)
    perceiver.perceive(rendered(scene))
    dropped = Scene(name="dropped", task="sorting", objects=[
        SceneObject(id="cube_blue_1", type="cube", color="blue", in_="bin_right")
        if o.id == "cube_blue_1" else o for o in scene.objects])
    state = perceiver.perceive(msgspec.structs.replace(rendered(dropped), seq=1))
    assert state.world.get("cube_blue_1").in_ == "bin_right"
    assert state.sensors["observed_cube_blue"] is False


def test_a_cube_the_person_carries_onto_another_keeps_its_id():
    """stacking-07's event puts the blue cube on the red one at 5 s: carried through the air it
    reads for a moment as a stack of blue cubes; the cube that lands is still cube_blue_1."""
    from services.robot.camera import CameraRenderer
    from services.robot.events import Environment
    from services.robot.simulation import Simulation
    from services.robot.world_model import World

    scene = load_scene("stacking-07")
    sim = Simulation(World(scene))
    sim.add_hook("environment", 0.01, Environment(scene, sim.world))
    perceiver, renderer = Perceiver(prior=scene), CameraRenderer(sim.world.model)
    try:
        sim.advance(4.8)
        for seq in range(1, 23):
            sim.advance(0.1)
            state = perceiver.perceive(renderer.frame(sim.world.data, seq))
    finally:
        renderer.close()
    assert sorted(c.id for c in state.world.cubes) == ["cube_blue_1", "cube_green_1",
                                                       "cube_red_1"]
    assert state.world.get("cube_blue_1").on == "cube_red_1" and state.unobserved == []
