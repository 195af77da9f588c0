"""A tower of all the cubes in no said order: the robot proposes one and asks "Should I ...?";
the proposal grounds as exactly the stacks it names (a yes grounds it), keeps a stack that
stands, takes a named base. Before, "stack all the cubes" was refused with "I can't pick up the
red cube with my right hand while it holds the blue cube" and "put all the cubes on top of each
other" with "I can't put the red cube on itself"."""

from __future__ import annotations

import pytest

from common.scenes import builtin_scene_names
from services.grounder.core import analyze

R, G, B = "cube_red_1", "cube_green_1", "cube_blue_1"


def _stacks(text, world, model):
    steps = analyze(text, world, model).steps
    return list(zip([s.object for s in steps if s.action == "pickup"],
                    [s.object for s in steps if s.action == "stack"]))


@pytest.mark.parametrize("text", [
    "Stack all the cubes.", "stack the cubes", "Make a tower of all the blocks.",
    "Put all the cubes on top of each other.", "pile up all the cubes",
    "Stack them all on the green one.",
])
def test_it_proposes_an_order_and_asks(text, scenes, model):
    world = scenes("stacking-02")
    result = analyze(text, world, model)
    assert result.steps == [] and result.proposal
    assert result.problems == [f"I'm not sure in which order to stack them. Should I "
                               f"{result.proposal}?"]
    # the green cube stands in the middle (or was named): the tower goes up from it
    assert _stacks(result.proposal, world, model) == [(R, G), (B, R)]


@pytest.mark.parametrize("text, bottom", [
    ("Build a tower with the red cube at the bottom.", R),
    ("Make a stack with the blue one at the base.", B),
])
def test_a_named_base_goes_at_the_bottom(text, bottom, scenes, model):
    world = scenes("stacking-02")
    result = analyze(text, world, model)
    assert result.proposal and _stacks(result.proposal, world, model)[0][1] == bottom


@pytest.mark.parametrize("name", [n for n in builtin_scene_names() if n.startswith("stacking")])
def test_every_proposal_grounds_as_the_stacks_it_names(name, scenes, model):
    world = scenes(name)
    result = analyze("Stack all the cubes.", world, model)
    if not result.proposal:
        assert result.steps == [] and result.problems, name
        return
    stacks = _stacks(result.proposal, world, model)
    cubes = [o.id for o in world.objects if o.id.startswith("cube")]
    below = {above: onto for above, onto in stacks}
    for o in world.objects:
        if o.id.startswith("cube") and getattr(o, "on", None) and o.id not in below:
            below[o.id] = o.on   # (what already stands stays)
    # one tower of every cube: one bottom, each other cube on exactly one
    assert len(below) == len(cubes) - 1 and len(set(below.values())) == len(below), stacks


def test_a_tower_that_stands_already_is_said_so(scenes, model):
    result = analyze("Stack all the cubes.", scenes("stacking-05"), model)
    assert result.steps == [] and result.problems == ["The cubes are all in one stack already."]


def test_an_order_said_by_colours_is_not_asked_about(scenes, model):
    world = scenes("stacking-02")
    result = analyze("Build a tower: blue at the bottom, then red, then green on top.", world,
                     model)
    assert not result.proposal and [(s.action, s.object) for s in result.steps] == [
        ("pickup", R), ("stack", B), ("pickup", G), ("stack", R)]
