"""A scene in words: what the robot says it sees, and the one line ``specrepair scenes`` lists."""

from __future__ import annotations

import msgspec

from common.scene_words import seen, summary
from common.scenes import builtin_scene_names, load_scene


def moved(scene_name: str, **where: dict) -> object:
    scene = load_scene(scene_name)
    objects = [msgspec.structs.replace(o, position=None, **where[o.id]) if o.id in where else o
               for o in scene.objects]
    return msgspec.structs.replace(scene, objects=objects, events=[])


def test_the_robot_says_what_it_sees_as_the_issue_says_it():
    assert seen(load_scene("sorting-03")) == (
        "I see a red cube on my left, two blue cubes, and two open bins.")


def test_cubes_in_bins_in_hands_and_on_cubes_are_said_where_they_are():
    world = moved("sorting-02", cube_red_1={"held_by": "left"}, cube_blue_1={"in_": "bin_right"})
    assert seen(world) == ("I see a red cube in my left hand, a blue cube in the right bin, and "
                           "two open bins.")
    assert seen(load_scene("stacking-03")) == (
        "I see a red cube on my left, a green cube on my right, and a blue cube on the red cube.")
    both = moved("sorting-04", cube_blue_1={"in_": "bin_left"}, cube_blue_2={"in_": "bin_left"})
    assert "two blue cubes in the left bin" in seen(both)


def test_bins_that_differ_are_told_apart_and_events_are_listed():
    line = summary(load_scene("sorting-05"))
    assert line == ("sorting: a red cube on the left, a blue cube on the right, an open bin on "
                    "the left, and a closed bin on the right; the right lid opens at 6 s")
    assert summary(load_scene("stacking-07")).endswith("the blue cube is put on the red cube at 5 s")


def test_every_built_in_scene_has_a_line_that_names_its_task():
    for name in builtin_scene_names():
        scene = load_scene(name)
        assert summary(scene).startswith(f"{scene.task}: ") and seen(scene).startswith("I see ")
