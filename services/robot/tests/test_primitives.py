"""Each primitive from the positions of every built-in scene, and the refusals of each."""

from __future__ import annotations

import pytest

from common.scenes import Scene, SceneObject, builtin_scene_names, load_scene
from services.robot import primitives
from services.robot.simulation import Simulation
from services.robot.world_model import World


def _sim(scene: Scene) -> Simulation:
    return Simulation(World(scene))


def _clear_table_cubes(scene: Scene) -> list[str]:
    return [c.id for c in scene.cubes
            if scene.table_position(c.id) is not None and scene.resting_on(c.id) is None]


def _arm_for(y: float) -> str:
    return "left" if y > 0 else "right"


@pytest.mark.parametrize("name", builtin_scene_names())
def test_pickup_then_place_from_every_clear_cube(name):
    """Every cube that can be picked is picked, lifted, and dropped in a bin or stacked."""
    scene = load_scene(name)
    for cube_id in _clear_table_cubes(scene):
        sim = _sim(scene)
        world = sim.world
        side = _arm_for(world.cube_position(cube_id)[1])
        result = primitives.pickup(sim, side, cube_id)
        assert result.ok, result
        assert primitives.holding(sim, side) == cube_id
        if scene.task == "sorting":
            bin_id = world.bin_on_side(side)
            if world.lid_closed(bin_id):
                refused = primitives.drop(sim, side, bin_id)
                assert not refused.ok and "lid" in refused.reason
                world.command_lid(bin_id, closed=False)
                sim.advance(1.5)
            result = primitives.drop(sim, side, bin_id)
            assert result.ok, result
            assert world.final_world().get(cube_id).in_ == bin_id
        else:
            # Any cube clear now will do (in stacking-05, the one the picked cube stood on).
            targets = [c for c in world.cube_ids if c != cube_id and c not in world.parked
                       and world.cube_under(c) is None]
            target = targets[0]
            result = primitives.stack(sim, side, target)
            assert result.ok, result
            assert world.final_world().get(cube_id).on == target
        assert primitives.retreat(sim, side).ok


@pytest.mark.parametrize("name", [n for n in builtin_scene_names() if n.startswith("stacking")])
def test_pickup_of_a_cube_under_a_stack_is_refused(name):
    scene = load_scene(name)
    under = [c.id for c in scene.cubes if scene.resting_on(c.id) is not None]
    for cube_id in under:
        sim = _sim(scene)
        result = primitives.pickup(sim, "left", cube_id)
        assert not result.ok and "rests on" in result.reason
        assert sim.time == 0.0  # refused before moving


def test_stack_on_a_covered_cube_is_refused():
    sim = _sim(load_scene("stacking-04"))   # blue on green, red clear
    assert primitives.pickup(sim, "left", "cube_red_1").ok
    result = primitives.stack(sim, "left", "cube_green_1")
    assert not result.ok and "cube_blue_1 already rests on cube_green_1" in result.reason


def test_drop_without_a_cube_is_refused():
    result = primitives.drop(_sim(load_scene("sorting-01")), "right", "bin_right")
    assert not result.ok and "holds no cube" in result.reason


def test_unknown_objects_are_refused():
    sim = _sim(load_scene("sorting-01"))
    assert "no cube 'cube_green_7'" in primitives.pickup(sim, "left", "cube_green_7").reason
    assert "no bin 'bin_middle'" in primitives.drop(sim, "left", "bin_middle").reason
    assert "no 'middle' arm" in primitives.pickup(sim, "middle", "cube_blue_1").reason


def test_an_unreachable_target_is_reported():
    scene = Scene(name="far", task="stacking", objects=[
        SceneObject(id="cube_red_1", type="cube", color="red", position=(0.98, -0.78))])
    sim = _sim(scene)
    reason = primitives.check_reachable(sim, "left", "pickup", "cube_red_1")
    assert reason is not None and "out of reach of the left arm" in reason
    result = primitives.pickup(sim, "left", "cube_red_1")
    assert not result.ok and "out of reach" in result.reason
