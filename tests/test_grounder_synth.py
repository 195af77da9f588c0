"""The grounder's specs tell the paper's story when the synth decides them: unrealizable as
grounded (the environment may hide a cube forever), realizable once the assumptions the paper
names are added, and the mined assumptions are those."""

import pytest

from common.scenes import load_scene
from common.spec import Conjunct
from services.grounder.core import ground
from services.synth.core import repair, synthesize, verdict_of


def _with(spec, *formulas):
    return spec.with_conjuncts([Conjunct(section="env_liveness", formula=f, source="test")
                                for f in formulas])


def test_sorting_pickup_needs_the_cube_to_come_back():
    reply = ground("Pick up the blue cube with your right hand", load_scene("sorting-02"))
    assert verdict_of(reply.spec) == "unrealizable"
    assert verdict_of(_with(reply.spec, "observed_cube_blue")) == "realizable"


def test_stacking_take_needs_observed_and_not_understack():
    reply = ground("Take the red cube", load_scene("stacking-03"))
    assert verdict_of(reply.spec) == "unrealizable"
    assert verdict_of(_with(reply.spec, "observed_cube_red", "!understack_cube_red")) \
        == "unrealizable"
    assert verdict_of(_with(reply.spec, "observed_cube_red & !understack_cube_red")) \
        == "realizable"


@pytest.mark.parametrize("scene,text,assumptions", [
    ("sorting-05", "Pick up the blue cube and put it in the right bin.",
     ["observed_cube_blue", "right_bin_clear"]),
    # a gapped second conjunct (its verb left out): two pickups and two drops
    ("sorting-02", "Put the red cube in the left bin and the blue cube in the right bin",
     ["observed_cube_red", "observed_cube_blue", "left_bin_clear", "right_bin_clear"]),
    ("stacking-01", "Put the red cube on the green cube.",
     ["observed_cube_red & !understack_cube_red",
      "observed_cube_green & !understack_cube_green"]),
])
def test_two_step_instructions(scene, text, assumptions):
    reply = ground(text, load_scene(scene))
    assert verdict_of(reply.spec) == "unrealizable"
    assert verdict_of(_with(reply.spec, *assumptions)) == "realizable"


def test_mining_finds_the_papers_assumption():
    reply = ground("Take the red cube", load_scene("stacking-03"))
    outcome = repair(reply.spec)
    formulas = [a.formula for a in getattr(outcome, "assumptions", [])]
    literals = [a.literals for a in getattr(outcome, "assumptions", [])]
    assert {"observed_cube_red": True, "understack_cube_red": False} in literals, formulas


@pytest.mark.parametrize("scene,text,assumption,release,clear", [
    ("sorting-02", "Pick up the blue cube and drop it in the right bin",
     "observed_cube_blue & right_bin_clear", "drop_right", ["right_bin_clear"]),
    ("stacking-03", "Take the red cube and put it on the green cube",
     "observed_cube_green & !understack_cube_green & observed_cube_red & !understack_cube_red",
     "stack_right", ["observed_cube_green", "!understack_cube_green"]),
])
def test_a_held_cube_is_released_as_soon_as_the_release_is_allowed(scene, text, assumption,
                                                                    release, clear):
    # The assumption names the held cube, which the camera cannot see while it is held: a
    # controller that waited in its goal's X for the assumption to fail "legally" would never
    # let go. Every move with the target clear while holding must release.
    reply = ground(text, load_scene(scene))
    outcome = synthesize(_with(reply.spec, assumption), want_strategy=True)
    controller = outcome.controller
    states = {s.id: s for s in controller.states}

    def allowed(state):
        return all(state.inputs[c.lstrip("!")] == (not c.startswith("!")) for c in clear)

    holding = [s for s in controller.states if s.outputs["right_gripper"]]
    assert holding
    for state in holding:
        for k in state.successors:
            successor = states[k]
            if allowed(successor):
                assert successor.outputs[release], (state, successor)
