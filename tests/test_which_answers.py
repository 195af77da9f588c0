"""Answers to the robot's questions in the user's words, through a whole session on a running
stack (issue 26, items 6 and 7): to "which one?" each answer is what the robot then does, no
answer gives an internal error, and an answer that fits none is said and the question asked
again — with the next answer, not the old one, read then; to "Should I ...?" of a word it did
not know, a yes does what it proposed."""

from __future__ import annotations

import json

import pytest

from tests.stacks import detached_stack, specrepair


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    with detached_stack(tmp_path_factory.mktemp("which-answers"),
                        services=("grounder", "synth", "perception", "robot", "dialog")) as up:
        yield up


def session(stack, scene: str, instruction: str, *answers: str) -> dict:
    argv = ["session", "--scene", scene, "--instruction", instruction, "--json", "--no-execute",
            "--connect", stack.endpoint]
    for answer in answers:
        argv += ["--answer", answer]
    run = specrepair(*argv, env=stack.env, timeout=300)
    assert "Traceback" not in run.stderr and "nternal error" not in run.stdout + run.stderr, \
        run.stdout + run.stderr
    assert run.stdout, run.stderr
    return json.loads(run.stdout)


def robot_lines(result: dict) -> list[str]:
    return [line["text"] for line in result["transcript"] if line["speaker"] == "robot"]


# stacking-06: one blue cube on the red cube (on the robot's left), the other on its right;
# sorting-03: one blue cube in the middle, the other on the right, the red cube on the left.
ANSWERS = [
    ("stacking-06", "Put the green cube on the blue cube", "the one on the red cube",
     "cube_blue_2"),
    ("stacking-06", "Put the green cube on the blue cube", "the one closest to the red cube",
     "cube_blue_2"),
    ("stacking-06", "Put the green cube on the blue cube", "the leftmost", "cube_blue_2"),
    ("stacking-06", "Put the green cube on the blue cube", "the right one", "cube_blue_1"),
    ("sorting-03", "Pick up the blue cube", "the one on your left", "cube_blue_1"),
    ("sorting-03", "Pick up the blue cube", "the nearer one", "cube_blue_1"),
    ("sorting-03", "Pick up the blue cube", "the one on the left", "cube_blue_1"),
    ("sorting-03", "Pick up the blue cube", "the one closest to the red cube", "cube_blue_1"),
]


@pytest.mark.parametrize("scene,instruction,answer,chosen", [
    pytest.param(*case, marks=[] if k in (0, 4) else [pytest.mark.slow])
    for k, case in enumerate(ANSWERS)])
def test_the_answer_in_the_users_words_is_the_cube_the_robot_uses(stack, scene, instruction,
                                                                  answer, chosen):
    result = session(stack, scene, instruction, answer, "yes")
    assert robot_lines(result)[0].startswith("Which blue cube do you mean"), robot_lines(result)
    assert [c["chosen"] for c in result["clarifications"]] == [chosen], robot_lines(result)
    assert result["verdict"] == "realizable"


def test_an_answer_that_fits_none_is_said_and_the_next_one_is_read(stack):
    result = session(stack, "sorting-03", "Pick up the blue cube", "the yellow one",
                     "the one on your right", "yes")
    lines = robot_lines(result)
    assert lines[1].startswith("Sorry, 'the yellow one' is none of them."), lines
    assert not any("yellow" in line for line in lines[2:]), lines   # not echoed again
    assert [c["chosen"] for c in result["clarifications"]] == [None, "cube_blue_2"]
    assert result["verdict"] == "realizable"


def test_a_word_it_does_not_know_is_asked_about_and_yes_does_what_it_proposed(stack):
    # issue 26, item 6: never "I'll go by the rest"; it asks, and acts only on the yes
    result = session(stack, "sorting-02", "Zorp the red cube into the left bin", "yes")
    lines = robot_lines(result)
    assert lines[0] == ("I don't know what 'zorp' means here. Should I put the red cube in the "
                        "left bin?"), lines
    assert result["verdict"] == "realizable" and "observed_cube_red" in result["spec"]
