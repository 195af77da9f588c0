"""Perception on synthetic frames of every built-in scene: ids, placements, lids, sensors."""

from __future__ import annotations

import math

import msgspec
import pytest

from common.propositions import sensor_valuation
from common.scenes import builtin_scene_names, load_scene
from services.perception.core import perceive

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
