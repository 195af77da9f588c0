"""The perceived world from tracks: stale kept cubes go, touching cubes that are seen stay."""

from __future__ import annotations

from services.perception.tracking import Track
from services.perception.world import KnownBin, build_world

BINS = [KnownBin("bin_left", "left", 0.45, 0.55), KnownBin("bin_right", "right", 0.45, -0.55)]


def test_a_kept_cube_where_an_observed_one_stands_now_is_left_out():
    tracks = [Track(id="cube_red_1", color="red", x=0.60, y=0.10, observed=False),
              Track(id="cube_red_2", color="red", x=0.61, y=0.11, observed=True),
              Track(id="cube_blue_1", color="blue", x=0.70, y=-0.20, observed=False)]
    world = build_world("w", "sorting", tracks, BINS, {})
    assert [c.id for c in world.cubes] == ["cube_red_2", "cube_blue_1"]


def test_observed_cubes_touching_are_both_reported():
    tracks = [Track(id="cube_red_1", color="red", x=0.60, y=0.10, observed=True),
              Track(id="cube_blue_1", color="blue", x=0.60, y=0.145, observed=True)]
    world = build_world("w", "sorting", tracks, BINS, {})
    assert {c.id: c.position for c in world.cubes} == {"cube_red_1": (0.6, 0.1),
                                                       "cube_blue_1": (0.6, 0.145)}
