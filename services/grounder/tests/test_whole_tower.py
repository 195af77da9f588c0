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
    # each cube put on the green one was refused three ways ("... on itself")
    "Put all the cubes on the green one.", "Put the other cubes on the green cube.",
    "Place every cube on the green one.",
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


@pytest.mark.parametrize("text", [
    "stack the red cubes", "Build a tower of the two red cubes.",
    "Put the two red cubes on top of each other.", "pile up the red ones",
])
def test_a_tower_of_the_cubes_of_one_colour_is_proposed_and_asked(text, scenes, model):
    # tower-stack-01: red_1 tops the stack green_1, blue_1; red_2 is on the table. Before,
    # "stack the red cubes" was two pickups done without a question (one cube in each hand),
    # and "build a tower of the two red cubes" asked "Should I pick up the red cube on the right?"
    world = scenes("tower-stack-01")
    result = analyze(text, world, model)
    assert result.steps == [] and result.problems == [
        f"I'm not sure in which order to stack them. Should I {result.proposal}?"], text
    # on the red cube that already stands on the stack
    assert _stacks(result.proposal, world, model) == [("cube_red_2", "cube_red_1")]
    # the green cubes: one is under the stack, so the order is asked for
    result = analyze(text.replace("red", "green"), world, model)
    assert result.steps == [] and not result.proposal and result.problems[0].startswith(
        "I'm not sure in which order to stack the cubes")


def test_stack_that_grounds_to_no_cube_put_on_another_is_asked_about(scenes, model):
    # a reading of "stack" as pickups only would hold the cubes, not stack them: whatever
    # reads it so, the robot asks (here the steps of "pick up ..." under the words "stack ...")
    from services.grounder import understood
    from services.grounder.feasibility import impossible_steps
    from services.grounder.reading import Reading
    from services.grounder.symbols import World
    world = scenes("stacking-02")
    result = analyze("Pick up the blue cube and the red cube.", world, model)
    assert [s.action for s in result.steps] == ["pickup", "pickup"]
    understood.apply(result, Reading(text="Stack the blue cube and the red cube."),
                     World(world), impossible_steps)
    assert result.steps == [] and result.problems == [
        "You said to stack, but I can't tell what goes on what: tell me which cube goes on "
        "which"]
