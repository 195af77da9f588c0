"""One contract over every built-in scene: it builds, compiles, settles, and reads back as itself."""

from __future__ import annotations

import numpy as np
import pytest

from common.scenes import CUBE_SIZE, builtin_scene_names, load_scene
from services.robot.world_model import TABLE_TOP_Z, World

SCENES = builtin_scene_names()


def test_there_are_sixteen_builtin_scenes():
    assert len(SCENES) == 16


@pytest.mark.parametrize("name", SCENES)
def test_scene_builds_compiles_and_settles(name):
    world = World(load_scene(name))
    start = {c: world.cube_position(c) for c in world.cube_ids}
    world.step(round(1.0 / world.model.opt.timestep))
    for cube_id, position in start.items():
        moved = np.linalg.norm(world.cube_position(cube_id) - position)
        assert moved < 1e-3, f"{name}: {cube_id} moved {moved * 1000:.2f} mm in 1 s"
    assert np.all(np.isfinite(world.data.qpos))


@pytest.mark.parametrize("name", SCENES)
def test_final_world_of_an_untouched_scene_is_the_scene(name):
    scene = load_scene(name)
    world = World(scene)
    world.step(250)
    final = world.final_world()
    for cube in scene.cubes:
        got = final.get(cube.id)
        assert got.on == cube.on and got.in_ == cube.in_
        if cube.position is not None:
            assert np.allclose(got.position, cube.position, atol=2e-3)
    for bin_ in scene.bins:
        assert final.get(bin_.id).lid == bin_.lid


def test_cubes_rest_on_the_table_top():
    world = World(load_scene("sorting-02"))
    world.step(250)
    for cube_id in world.cube_ids:
        assert world.cube_position(cube_id)[2] == pytest.approx(TABLE_TOP_Z + CUBE_SIZE / 2,
                                                                abs=1e-3)
        assert world.cube_on_table(cube_id)


def test_lids_open_and_close_on_command():
    world = World(load_scene("sorting-05"))
    assert world.lid_closed("bin_right") and not world.lid_closed("bin_left")
    world.command_lid("bin_right", closed=False)
    world.command_lid("bin_left", closed=True)
    world.step(1000)
    assert not world.lid_closed("bin_right") and world.lid_closed("bin_left")


def test_unknown_names_are_refused_with_the_name():
    world = World(load_scene("sorting-01"))
    with pytest.raises(KeyError, match="cube_green_9"):
        world.cube_position("cube_green_9")
    with pytest.raises(KeyError, match="bin_middle"):
        world.lid_closed("bin_middle")
