""""Except the one on the far right": the cube an "except ..." names by where it is, read with
its place ("on the far right", "in the middle", "nearest the right bin"), and among the cubes
(not the bin farther right); one that names a single cube but fits several is asked about,
never read as all of them (before: "put all cubes in the left bin except the one on the far
right" put nothing anywhere, dropping with an empty hand)."""

from __future__ import annotations

import pytest

from services.grounder.tests.steps import steps_of


def _moved(steps):
    return sorted(o for a, _, o in steps if a == "pickup")


@pytest.mark.parametrize("text, left_alone", [
    ("Put all cubes in the left bin except the one on the far right.", "cube_blue_2"),
    ("Put every cube in the left bin except the one on the left.", "cube_red_1"),
    ("Put all the cubes in the right bin except the cube in the middle.", "cube_red_2"),
    ("Put everything in the left bin except the one nearest the right bin.", "cube_blue_2"),
    ("Put all the cubes except the rightmost one in the left bin.", "cube_blue_2"),
])
def test_an_exception_by_place_leaves_that_cube(text, left_alone, scenes, model):
    world = scenes("sorting-04")
    steps, result = steps_of(text, world, model)
    cubes = sorted(o.id for o in world.objects if o.id.startswith("cube"))
    assert _moved(steps) == [c for c in cubes if c != left_alone], (steps, result.problems)
    assert all(a != "drop" or o.startswith("bin") for a, _, o in steps)


@pytest.mark.parametrize("text, says", [
    ("Put all cubes in the left bin except the one.", "'the one'"),
    ("Put all cubes in the right bin except the blue one.", "'the blue one'"),
    ("Put all the cubes in the left bin except the one closest to you.", "closest to you"),
])
def test_an_exception_that_fits_several_cubes_is_asked_about(text, says, scenes, model):
    steps, result = steps_of(text, scenes("sorting-04"), model)
    assert steps == []
    assert any("which cube you mean" in p and says in p for p in result.problems), \
        result.problems


def test_plural_exceptions_still_take_every_cube_they_fit(scenes, model):
    steps, result = steps_of("Put all cubes in the right bin except the blue ones.",
                             scenes("sorting-04"), model)
    assert _moved(steps) == ["cube_red_1", "cube_red_2"], (steps, result.problems)
