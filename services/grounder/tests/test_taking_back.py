"""What people take back or rule out on the way, found trying it as a stranger: "actually no,
don't" takes the instruction back (before: "I don't know the word 'not'"); what is left before a
part taken back is asked about, not done; a hand ruled out as "without using your left hand",
"not with your left hand", "using your right hand, not the left one" (before: refused, or read
as the left bin); "the cubes ..., but not the blue one" takes the blue cube out of the pool
(before: "to do the rest I would have to pick up the blue cube")."""

from __future__ import annotations

import pytest

from services.grounder.core import analyze
from services.grounder.tests.steps import steps_of


@pytest.mark.parametrize("text", [
    "Put the red cube in the left bin. Actually no, don't.",
    "Put the red cube in the left bin, no wait, don't.",
    "Put the red cube in the left bin, no, don't do that.",
    "put the blue cube in the right bin... actually, forget it",
])
def test_an_instruction_taken_back_is_not_done(text, scenes, model):
    result = analyze(text, scenes("sorting-02"), model)
    assert result.steps == [] and result.nothing and not result.problems, result.problems


def test_what_is_left_before_a_part_taken_back_is_asked_about(scenes, model):
    result = analyze("Put the red cube in the left bin. Put the blue cube in the right bin. "
                     "Actually, don't.", scenes("sorting-02"), model)
    assert result.steps == [] and result.proposal == "put the red cube in the left bin"
    assert result.problems == ["You took part of that back. Should I put the red cube in the "
                               "left bin?"]


def test_a_new_instruction_after_never_mind_is_done(scenes, model):
    steps, result = steps_of("Put the red cube in the left bin, actually never mind, put the "
                             "blue cube in the right bin.", scenes("sorting-02"), model)
    assert steps == [["pickup", "right", "cube_blue_1"], ["drop", "right", "bin_right"]], \
        result.problems


@pytest.mark.parametrize("text", [
    "Put the red cube in the left bin without using your left hand.",
    "Put the red cube in the left bin, not with your left hand.",
    "Put the red cube in the left bin but not with your left hand.",
    "Put the red cube in the left bin using your right hand, not the left one.",
])
def test_a_hand_ruled_out_is_not_used(text, scenes, model):
    steps, result = steps_of(text, scenes("sorting-02"), model)
    assert steps == [["pickup", "right", "cube_red_1"], ["drop", "right", "bin_left"]], \
        result.problems


@pytest.mark.parametrize("scene, text, moved", [
    ("sorting-02", "Put the cubes in the left bin but not the blue one.", ["cube_red_1"]),
    ("sorting-04", "Put the cubes in the left bin, but not the blue ones.",
     ["cube_red_1", "cube_red_2"]),
    ("sorting-04", "Put the cubes in the left bin, but not the red one on the left.",
     ["cube_blue_1", "cube_blue_2", "cube_red_2"]),
    ("sorting-02", "Put the red cube in the left bin and not the blue one.", ["cube_red_1"]),
])
def test_not_after_a_pool_takes_it_out(scene, text, moved, scenes, model):
    steps, result = steps_of(text, scenes(scene), model)
    assert sorted(o for a, _, o in steps if a == "pickup") == moved, (steps, result.problems)
    assert all(o == "bin_left" for a, _, o in steps if a == "drop")


def test_not_the_left_one_after_a_bin_still_means_the_bin(scenes, model):
    steps, result = steps_of("Put the red cube in the right bin, not the left one.",
                             scenes("sorting-02"), model)
    assert [o for _, _, o in steps] == ["cube_red_1", "bin_right"], result.problems
