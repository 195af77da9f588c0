"""Perception on synthetic frames of every built-in scene: ids, placements, lids, sensors."""

from __future__ import annotations

import math

import msgspec
import pytest

from common.propositions import sensor_valuation
from common.scenes import builtin_scene_names, load_scene
from services.perception.core import Perceiver, perceive

POSITION_TOLERANCE = 0.01   # m, as for the robot's rendered frames


@pytest.mark.parametrize("name", builtin_scene_names())
def test_the_scene_comes_back_from_its_frame(name, synthetic):
    scene = load_scene(name)
    state = perceive(synthetic(scene), scene)
    assert sorted(o.id for o in state.world.objects) == sorted(o.id for o in scene.objects)
    for want in scene.objects:
        got = state.world.get(want.id)
        assert (got.color, got.on, got.in_, got.lid) == (want.color, want.on, want.in_, want.lid)
        if want.position is not None:
            assert math.dist(got.position, want.position) < POSITION_TOLERANCE, want.id
    assert state.sensors == sensor_valuation(scene)
    assert state.unobserved == []


def test_the_frame_s_scene_epoch_is_copied_into_the_world(synthetic):
    scene = load_scene("stacking-03")
    frame = msgspec.structs.replace(synthetic(scene), scene_epoch=7)
    assert perceive(frame, scene).scene_epoch == 7


def test_a_cube_that_is_gone_reads_not_observed(synthetic):
    """A cube of the prior that the frames no longer show keeps its proposition, false."""
    scene = load_scene("sorting-02")          # a red and a blue cube
    gone = msgspec.structs.replace(scene, objects=[o for o in scene.objects
                                                   if o.id != "cube_blue_1"])
    perceiver = Perceiver(scene)
    assert perceiver.perceive(synthetic(scene)).sensors["observed_cube_blue"] is True
    state = perceiver.perceive(msgspec.structs.replace(synthetic(gone), seq=1))
    assert "cube_blue_1" not in [c.id for c in state.world.cubes]
    assert state.sensors["observed_cube_blue"] is False
    assert state.sensors["observed_cube_red"] is True
