"""Tiny specs whose verdicts, cores and strategies were worked out by hand."""

from __future__ import annotations

import pytest

from common.slugs_files import parse_structuredslugs
from services.synth.core import synthesize
from services.synth.tests.checks import check_controller, check_counterstrategy
from services.synth.tests.explicit_gr1 import ExplicitGame


def spec_of(text: str):
    return parse_structuredslugs(text, name="hand")


ECHO = """
[INPUT]
a
[OUTPUT]
b
[SYS_TRANS]
b' <-> a'
[SYS_LIVENESS]
b
"""

CASES = {
    # b copies a; the system sees a' before it moves (slugs' semantics), so safety is kept, but
    # the goal needs the environment to raise a again and again.
    "echo, no assumption": (ECHO, "unrealizable"),
    "echo, []<>a assumed": (ECHO + "[ENV_LIVENESS]\na\n", "realizable"),
    # b must stay false yet be true infinitely often: no environment helps.
    "never and always b": ("[INPUT]\n[OUTPUT]\nb\n[SYS_TRANS]\n!b'\n[SYS_LIVENESS]\nb\n",
                           "unsatisfiable"),
    # for the env initial state !a there is no system initial state at all
    "sys init demands an input": ("[INPUT]\na\n[OUTPUT]\nb\n[SYS_INIT]\na & b\n",
                                  "unrealizable"),
    # every env initial state has its own system initial state
    "sys init follows the input": ("[INPUT]\na\n[OUTPUT]\nb\n[SYS_INIT]\nb <-> a\n"
                                   "[SYS_TRANS]\nb' <-> a'\n", "realizable"),
    # an env that cannot keep its safety loses: realizable although the goal is false
    "env safety false": ("[INPUT]\na\n[OUTPUT]\nb\n[ENV_TRANS]\nFALSE\n[SYS_LIVENESS]\nFALSE\n",
                         "realizable"),
    # x counts 0,1,2 and must restart at 0: x' = x + 1 alone runs out of range at 2
    "counter runs out of range": ("[INPUT]\n[OUTPUT]\nx: 0...2\n[SYS_INIT]\nx = 0\n"
                                  "[SYS_TRANS]\nx' = x + 1\n", "unsatisfiable"),
    "counter restarts": ("[INPUT]\n[OUTPUT]\nx: 0...2\n[SYS_INIT]\nx = 0\n[SYS_TRANS]\n"
                         "x' = x + 1 | x' = 0\n[SYS_LIVENESS]\nx = 2\n", "realizable"),
    # a transition goal: b must rise (b false now, true next) infinitely often
    "primed goal": ("[INPUT]\n[OUTPUT]\nb\n[SYS_LIVENESS]\n!b & b'\n", "realizable"),
    "primed goal blocked": ("[INPUT]\n[OUTPUT]\nb\n[SYS_TRANS]\nb -> b'\n[SYS_LIVENESS]\n"
                            "!b & b'\n", "unsatisfiable"),
    # the env may hold a forever, and b may only rise when a falls; with []<>!a it is fine
    "guarded rise": ("[INPUT]\na\n[OUTPUT]\nb\n[SYS_TRANS]\na' -> !b'\n[SYS_LIVENESS]\nb\n",
                     "unrealizable"),
    "guarded rise assumed": ("[INPUT]\na\n[OUTPUT]\nb\n[SYS_TRANS]\na' -> !b'\n[ENV_LIVENESS]\n"
                             "!a\n[SYS_LIVENESS]\nb\n", "realizable"),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_verdict(name):
    text, expected = CASES[name]
    spec = spec_of(text)
    assert synthesize(spec).verdict == expected
    assert ExplicitGame(spec).verdict() == expected


@pytest.mark.parametrize("name", sorted(n for n, (_, v) in CASES.items() if v == "realizable"))
def test_controller_keeps_the_spec(name):
    spec = spec_of(CASES[name][0])
    outcome = synthesize(spec, want_strategy=True)
    check_controller(spec, outcome.controller)


@pytest.mark.parametrize("name", sorted(n for n, (_, v) in CASES.items() if v == "unrealizable"))
def test_counterstrategy_wins_for_the_environment(name):
    spec = spec_of(CASES[name][0])
    outcome = synthesize(spec, want_counterstrategy=True)
    check_counterstrategy(spec, outcome.counterstrategy)


def test_unsatisfiable_core_names_the_conflicting_phrases():
    spec = spec_of("""
[INPUT]
a
[OUTPUT]
b
c
[SYS_TRANS]
# source: never b
!b'
# source: c follows a
c' <-> a'
[SYS_LIVENESS]
# source: b again and again
b
# source: c again and again
c
""")
    outcome = synthesize(spec)
    assert outcome.verdict == "unsatisfiable"
    assert sorted(c.source for c in outcome.core) == ["b again and again", "never b"]
    assert outcome.core_minimal


def test_unrealizable_core_is_minimal():
    spec = spec_of(ECHO.replace("[SYS_TRANS]", "[SYS_TRANS]\n# source: unrelated\nTRUE"))
    outcome = synthesize(spec)
    assert outcome.verdict == "unrealizable"
    assert sorted(c.formula for c in outcome.core) == ["b", "b' <-> a'"]


def test_controller_counts_goals():
    spec = spec_of("[INPUT]\n[OUTPUT]\nb\n[SYS_LIVENESS]\nb\n!b\n")
    controller = synthesize(spec, want_strategy=True).controller
    check_controller(spec, controller)
    assert controller.goals == 2
    assert {s.goal for s in controller.states} == {0, 1}


def test_inputs_only_the_initial_state_names_are_not_read():
    # four sensors of cubes no clause is about: the controller neither reads them nor holds a
    # copy of its states for each of their 16 values (the tower case took minutes to extract).
    # More sensors only slow the explicit check, which expands the controller over every value.
    others = [f"s{k}" for k in range(4)]
    spec = spec_of("[INPUT]\na\n" + "\n".join(others) + "\n[OUTPUT]\nb\n"
                   "[ENV_INIT]\n" + " & ".join(others) + "\n"
                   "[SYS_TRANS]\nb' <-> a'\n[ENV_LIVENESS]\na\n[SYS_LIVENESS]\nb\n")
    controller = synthesize(spec, want_strategy=True).controller
    assert controller.inputs == ["a"]
    assert len(controller.states) <= 8   # (a, b) and the goal met on entering
    check_controller(spec, controller)


def test_a_goal_is_not_solved_again_in_the_same_winning_region(monkeypatch):
    # The first goal (b false next) narrows Z to !b, since b, once true, stays; the second
    # (TRUE) does not narrow it. The second outer iteration then solves the first goal in
    # Z = !b, but not the second again: it was solved in that Z already.
    from services.synth import bdd_game, gr1
    from services.synth.deadline import Deadline
    text = "[INPUT]\n[OUTPUT]\nb\n[SYS_TRANS]\nb -> b'\n[SYS_LIVENESS]\n!b'\nTRUE\n"
    solved_in = []
    reach_goal = gr1.reach_goal

    def counting(game, j, Z, deadline, recycled):
        solved_in.append((j, Z))
        return reach_goal(game, j, Z, deadline, recycled)

    monkeypatch.setattr(gr1, "reach_goal", counting)
    game = bdd_game.encode(spec_of(text))
    solution = gr1.solve(game, Deadline(60))
    not_b = ~game.bdd.var("b")
    assert solution.complete and solution.realizable and solution.Z == not_b
    assert [(j, Z == game.bdd.true) for j, Z in solved_in] == [(0, True), (1, False), (0, False)]
    assert len(solution.layers) == 2 and all(solution.layers)
