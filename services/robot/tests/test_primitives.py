"""Each primitive from the positions of every built-in scene, and the refusals of each.

The primitives aim at ``Target``s; here those are the simulator's poses (``true_target``), the
executor's come from perception. Outcomes are checked here on the simulator's ground truth.
"""

from __future__ import annotations

import pytest

from common.scenes import Scene, SceneObject, builtin_scene_names, load_scene
from services.robot import primitives
from services.robot.executor import TargetUnavailable, perceived_target
from services.robot.primitives import true_target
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
        result = primitives.pickup(sim, side, true_target(sim, cube_id))
        assert result.ok, result
        assert primitives.holding(sim, side) == cube_id
        assert world.final_world().get(cube_id).held_by == side  # in the report, in its hand
        if scene.task == "sorting":
            bin_id = world.bin_on_side(side)
            if world.lid_closed(bin_id):
                world.command_lid(bin_id, closed=False)
                sim.advance(1.5)
            result = primitives.drop(sim, side, true_target(sim, bin_id))
            assert result.ok, result
            assert world.final_world().get(cube_id).in_ == bin_id
        else:
            # Any cube clear now will do (in stacking-05, the one the picked cube stood on).
            targets = [c for c in world.cube_ids if c != cube_id and c not in world.parked
                       and world.cube_under(c) is None]
            target = targets[0]
            result = primitives.stack(sim, side, true_target(sim, target))
            assert result.ok, result
            assert world.final_world().get(cube_id).on == target
        assert primitives.retreat(sim, side).ok


@pytest.mark.parametrize("name", [n for n in builtin_scene_names() if n.startswith("stacking")])
def test_a_target_under_a_stack_is_refused(name):
    """In the perceived world (here the scene itself), a covered cube is no target."""
    scene = load_scene(name)
    for cube in scene.cubes:
        above = scene.resting_on(cube.id)
        if above is None:
            continue
        for primitive in ("pickup", "stack"):
            with pytest.raises(TargetUnavailable, match=f"{above.id} resting on {cube.id}"):
                perceived_target(scene, [], primitive, cube.id)


def test_targets_come_from_the_perceived_world():
    scene = load_scene("stacking-04")    # blue on green, red clear
    top = perceived_target(scene, [], "pickup", "cube_blue_1")
    base = scene.table_position("cube_green_1")
    assert top.position[:2] == base
    assert top.position[2] == pytest.approx(primitives.cube_centre(*base, 1)[2])
    with pytest.raises(TargetUnavailable, match="not observed"):
        perceived_target(scene, ["cube_red_1"], "pickup", "cube_red_1")
    with pytest.raises(TargetUnavailable, match="does not see cube_green_7"):
        perceived_target(scene, [], "pickup", "cube_green_7")
    sorting = load_scene("sorting-05")   # the right lid is closed
    with pytest.raises(TargetUnavailable, match="lid of bin_right closed"):
        perceived_target(sorting, [], "drop", "bin_right")
    with pytest.raises(TargetUnavailable, match="no bin 'bin_middle'"):
        perceived_target(sorting, [], "drop", "bin_middle")


def test_a_target_that_is_not_there_closes_on_nothing():
    """The arm goes where it is told; the gripper finds nothing between its pads."""
    scene = load_scene("sorting-01")
    sim = _sim(scene)
    x, y, z = true_target(sim, "cube_blue_1").position
    result = primitives.pickup(sim, "right", primitives.Target("cube_blue_1", (x, y + 0.12, z)))
    assert not result.ok and "the pads touch nothing" in result.reason


def test_a_pickup_a_few_cm_off_still_grasps():
    """Closing the fingers centres a cube that perception placed a little off."""
    scene = load_scene("sorting-01")
    sim = _sim(scene)
    x, y, z = true_target(sim, "cube_blue_1").position
    result = primitives.pickup(sim, "right", primitives.Target("cube_blue_1", (x + 0.008, y + 0.015, z)))
    assert result.ok, result
    assert primitives.holding(sim, "right") == "cube_blue_1"


def test_drop_without_a_cube_is_refused():
    sim = _sim(load_scene("sorting-01"))
    result = primitives.drop(sim, "right", true_target(sim, "bin_right"))
    assert not result.ok and "holds no cube" in result.reason


def test_an_unknown_arm_is_refused():
    sim = _sim(load_scene("sorting-01"))
    assert "no 'middle' arm" in primitives.pickup(sim, "middle", true_target(sim, "cube_blue_1")).reason


def test_an_unreachable_target_is_reported():
    scene = Scene(name="far", task="stacking", objects=[
        SceneObject(id="cube_red_1", type="cube", color="red", position=(0.98, -0.78))])
    sim = _sim(scene)
    target = true_target(sim, "cube_red_1")
    reason = primitives.check_reachable(sim, "left", "pickup", target)
    assert reason is not None and "out of reach of the left arm" in reason
    result = primitives.pickup(sim, "left", target)
    assert not result.ok and "out of reach" in result.reason


def _pose(**joints: float):
    from services.robot import baxter

    q = primitives.NEUTRAL_Q.copy()
    for name, value in joints.items():
        q[list(baxter.JOINTS).index(name)] = value
    return q


@pytest.mark.parametrize("name, struck", [("stacking-01", "table_top"),
                                          ("sorting-01", "bin_right_lid_panel")])
def test_an_arm_link_that_strikes_a_fixture_stops_the_move(name, struck):
    """Shoulder down and wrist folded up: the wrist link, not the gripper, meets the table
    (or the open lid standing beside the right bin)."""
    sim = _sim(load_scene(name))
    assert sim.world.link_contacts() == []
    with pytest.raises(primitives._Failed, match=f"right arm's right_w[12]_visual struck {struck}"):
        primitives.move_arm(sim, "right", _pose(s1=1.04, e1=0.0, w1=-1.5), primitives.FAST)
    assert not sim.arm_busy("right")


def test_the_arms_striking_each_other_is_reported():
    sim = _sim(load_scene("stacking-01"))
    primitives.move_arm(sim, "left", _pose(s0=-1.2), primitives.FAST)    # across to the right
    with pytest.raises(primitives._Failed, match="right arm's left_.* struck right_"):
        primitives.move_arm(sim, "right", _pose(s0=1.2), primitives.FAST)


def test_arm_links_pass_through_cubes_and_only_grippers_touch_them():
    from services.robot import baxter

    model = _sim(load_scene("stacking-01")).world.model
    cube = model.geom("cube_red_1_geom").id

    def touch(a: int, b: int) -> bool:
        return bool(model.geom_contype[a] & model.geom_conaffinity[b]
                    or model.geom_contype[b] & model.geom_conaffinity[a])

    links = [g for g in range(model.ngeom) if model.geom(g).name.startswith("right_w")
             and model.geom(g).name.endswith("_visual")]
    assert links and not any(touch(g, cube) for g in links)
    assert touch(model.geom(baxter.pad_geom_name("right", "a")).id, cube)
    assert all(touch(g, model.geom("table_top").id) for g in links)
