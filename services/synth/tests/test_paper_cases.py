"""The paper's two repair cases (Boteanu et al. 2017, formulas 1-4), mined and repaired."""

from __future__ import annotations

from pathlib import Path

from common.slugs_files import read_spec
from common.spec import Conjunct
from services.synth.core import repair, synthesize
from services.synth.tests.checks import check_controller, check_counterstrategy

SPECS = Path(__file__).parent / "specs"


def with_liveness(spec, *formulas):
    return spec.with_conjuncts([Conjunct(section="env_liveness", formula=f) for f in formulas])


def test_pick_up_the_blue_cube_needs_the_blue_cube_in_reach():
    spec = read_spec(SPECS / "sort_pickup_blue.structuredslugs")
    outcome = synthesize(spec, mine=True, want_counterstrategy=True)
    assert outcome.verdict == "unrealizable"
    check_counterstrategy(spec, outcome.counterstrategy)
    first = outcome.candidates[0]
    assert first.formula == "observed_cube_blue"
    assert first.literals == {"observed_cube_blue": True}
    assert "formula 2" in first.blocked_goal
    # the other sensors do not help: they are not offered
    assert all(set(c.literals) == {"observed_cube_blue"} for c in outcome.candidates)
    assert synthesize(with_liveness(spec, "observed_cube_red")).verdict == "unrealizable"
    repaired = repair(spec, want_strategy=True)
    assert [a.formula for a in repaired.assumptions] == ["observed_cube_blue"]
    assert repaired.repaired_verdict == "realizable"
    check_controller(with_liveness(spec, "observed_cube_blue"), repaired.controller)
    # One goal: the counter never moves, so the robot learns that the pickup happened from the
    # moves into states that meet goal 0. The goal `pickup_right` is unprimed, so it holds at
    # the state such a move leaves.
    states = repaired.controller.states
    meeting_moves = [(s, states[k]) for s in states for k in s.successors
                     if states[k].meets_goal == 0]
    assert meeting_moves and all(s.outputs["pickup_right"] for s, _ in meeting_moves)
    assert all(t.meets_goal == -1 for s, t in ((s, states[k]) for s in states
                                               for k in s.successors)
               if not s.outputs["pickup_right"])


def test_take_the_red_cube_needs_the_conjunction():
    spec = read_spec(SPECS / "stack_take_red.structuredslugs")
    outcome = synthesize(spec, mine=True, want_counterstrategy=True)
    assert outcome.verdict == "unrealizable"
    check_counterstrategy(spec, outcome.counterstrategy)
    assert outcome.candidates[0].literals == {"observed_cube_red": True,
                                              "understack_cube_red": False}
    # neither literal alone repairs it, nor both as separate assumptions
    for formulas in (["observed_cube_red"], ["!understack_cube_red"],
                     ["observed_cube_red", "!understack_cube_red"]):
        assert synthesize(with_liveness(spec, *formulas)).verdict == "unrealizable", formulas
    repaired = repair(spec)
    assert [a.formula for a in repaired.assumptions] == ["observed_cube_red & !understack_cube_red"]
    assert repaired.repaired_verdict == "realizable"


def test_the_unrealizable_core_names_the_scope():
    spec = read_spec(SPECS / "sort_pickup_blue.structuredslugs")
    core = synthesize(spec).core
    assert sorted(c.source for c in core) == [
        '"Pick up the blue cube with your right hand" (formula 1)',
        '"Pick up the blue cube with your right hand" (formula 2)']


def test_perceived_initial_state_is_added():
    # with the cube seen at the start the spec stays unrealizable (the env may hide it later)
    spec = read_spec(SPECS / "sort_pickup_blue.structuredslugs")
    seen = {"observed_cube_blue": True, "observed_cube_red": True, "left_bin_clear": True,
            "right_bin_clear": True}
    assert synthesize(spec, init_state=seen).verdict == "unrealizable"
    # a spec whose only problem is the initial state is repaired by it
    blocked_start = spec.with_conjuncts([Conjunct(
        section="sys_init", formula="observed_cube_blue -> right_gripper", source="start")])
    hidden = dict(seen, observed_cube_blue=False)
    assert synthesize(with_liveness(blocked_start, "observed_cube_blue")).verdict == "unrealizable"
    assert synthesize(with_liveness(blocked_start, "observed_cube_blue"),
                      init_state=hidden).verdict == "realizable"


def test_rejected_candidates_are_not_proposed_again():
    spec = read_spec(SPECS / "sort_pickup_blue.structuredslugs")
    outcome = synthesize(spec, mine=True, rejected=["observed_cube_blue"])
    assert "observed_cube_blue" not in [c.formula for c in outcome.candidates]
