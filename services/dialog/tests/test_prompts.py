"""Questions per sensor type in the user's words, explanations from cores, the session's
sentences."""

from pathlib import Path

import msgspec

from common.scenes import load_scene
from common.spec import Assumption, Conjunct
from services.dialog import prompts

TESTS = Path(__file__).resolve().parents[3] / "tests"
SORTING = load_scene("sorting-02")
STACKING = load_scene("stacking-03")


def ask(literals, world, references=None):
    formula = " & ".join(n if v else f"!{n}" for n, v in literals.items())
    return prompts.question(Assumption(formula=formula, literals=literals), world,
                            references or {})


def test_the_papers_two_questions_with_the_users_words():
    assert ask({"observed_cube_blue": True}, SORTING, {"cube_blue_1": "the blue block"}) == \
        "Will the blue block remain within reach?"
    # One question for the conjunction, reach first as in the paper, whatever the order given.
    assert ask({"understack_cube_red": False, "observed_cube_red": True}, STACKING,
               {"cube_red_1": "red cube"}) == (
        "Will the red cube remain within reach and will you remove the block on top of the "
        "red cube?")


def test_references_are_made_definite_and_said_from_the_robots_side():
    assert ask({"observed_cube_red": True}, SORTING, {"cube_red_1": "a red cube"}) == \
        "Will the red cube remain within reach?"
    assert ask({"right_bin_clear": True}, SORTING, {"bin_right": "the box on your right"}) == \
        "Will the lid of the box on my right be open?"
    # A pronoun is no name: the robot describes the object itself.
    assert ask({"observed_cube_blue": True}, SORTING, {"cube_blue_1": "it"}) == \
        "Will the blue cube remain within reach?"


def test_a_template_for_every_sensor_type_and_polarity():
    assert ask({"left_bin_clear": True}, SORTING) == "Will the lid of the left bin be open?"
    assert ask({"left_bin_clear": False}, SORTING) == "Will the lid of the left bin be closed?"
    assert ask({"observed_cube_red": False}, SORTING) == \
        "Will the red cube be taken out of reach?"
    assert ask({"understack_cube_green": True}, STACKING) == \
        "Will you put a block on top of the green cube?"
    assert ask({"observed_cube_blue_2": True}, None) == "Will the blue cube remain within reach?"


def test_unsatisfiable_explanation_names_the_conflicting_phrases():
    text = "Pick up the blue cube and hold it in your left hand. Then drop it in the right bin."
    core = [Conjunct(section="sys_liveness", formula="drop_right",
                     source='"drop it in the right bin" (goal)'),
            Conjunct(section="sys_trans", formula="left_gripper -> !drop_right'",
                     source="hold it in your left hand"),
            Conjunct(section="sys_trans", formula="x", source="one arm action at a time")]
    assert prompts.explain_unsatisfiable(core, text) == \
        "I can't drop it in the right bin: you asked me to hold it in my left hand."


def test_unsatisfiable_explanation_without_user_phrases_still_says_why():
    core = [Conjunct(section="sys_trans", formula="x", source="never pick up")]
    assert prompts.explain_unsatisfiable(core, "do it") == \
        "I can't do that: it conflicts with never pick up."
    assert prompts.explain_unsatisfiable([], "do it") == \
        "I can't do that: what you asked for contradicts itself."


def test_refusal_names_the_goal_and_what_it_would_need():
    blue = Assumption(formula="observed_cube_blue", literals={"observed_cube_blue": True},
                      blocked_goal='"pick up the blue cube" (formula 2)')
    goal = prompts.goal_words([blue], [], "Please pick up the blue cube")
    assert prompts.refusal([blue], [prompts.statement(blue, SORTING, {})], goal) == (
        "I can't guarantee that I can pick up the blue cube unless the blue cube remains "
        "within reach, and you said that won't happen, so I won't start.")
    assert prompts.refusal([], [], None) == ("I can't guarantee the task, and I found nothing "
                                             "to ask you that would make it possible, so I "
                                             "won't start.")


def test_after_a_run_the_robot_says_where_things_ended():
    world = load_scene("stacking-01")
    ended = msgspec.structs.replace(world, objects=[
        msgspec.structs.replace(o, on="cube_green_1", position=None) if o.id == "cube_red_1"
        else o for o in world.objects])
    assert prompts.finished(ended) == ("Done: the task is complete. The red cube is on the "
                                       "green cube.")
    assert prompts.finished(world) == "Done: the task is complete."
    assert prompts.finished(None) == "Done: the task is complete."


def test_session_sentences():
    assert prompts.starting("put the blue cube in the right bin") == \
        "Okay, I'll put the blue cube in the right bin."
    assert prompts.starting("pick up the red cube, then put the green cube on the red cube") == \
        "Okay, I'll pick up the red cube, then put the green cube on the red cube."
    assert prompts.starting("") == "Okay, I'm starting."
    assert prompts.cant_reach("synth") == "I can't reach the planner, trying again."
    assert prompts.cant_reach("perception") == "I can't reach the camera, trying again."
    # reached, and saying it is not ready (every frame rejected): not "can't reach"
    assert prompts.cant_reach("perception", answered=True) == \
        "The camera isn't ready yet, trying again."
    assert prompts.gave_up("perception", answered=True) == \
        "The camera still isn't ready, so I'm stopping this session."
    assert prompts.failed("failed", "the grasp slipped") == \
        "I couldn't finish the task: the grasp slipped."
    assert prompts.failed("timeout", "") == "I ran out of time before the task was done."


def test_a_drop_without_a_pickup_is_explained_as_the_paper_describes():
    core = [Conjunct(section="sys_liveness", formula="drop_right",
                     source='"drop it in the right bin"'),
            Conjunct(section="sys_trans", formula="right_gripper' <-> right_gripper & !drop_right'",
                     source='memory right_gripper: set on nothing, reset on drop_right; '
                            '"drop it in the right bin"')]
    assert prompts.explain_unsatisfiable(core, "Drop it in the right bin.") == (
        "I can't drop it in the right bin: you didn't ask me to pick anything up first.")
    # the hand is said only when the user named one
    assert prompts.explain_unsatisfiable(core, "Drop it in the right bin with your right hand.") \
        == ("I can't drop it in the right bin: you didn't ask me to pick anything up with my "
            "right hand first.")


def test_a_cube_with_nothing_on_it_is_asked_to_stay_clear_in_one_clause():
    # stacking-03: the blue cube is on the red one, the green one is clear.
    assert ask({"observed_cube_green": True, "understack_cube_green": False}, STACKING) == \
        "Will the green cube remain within reach and stay clear?"
    assert ask({"understack_cube_green": False}, STACKING) == "Will the green cube stay clear?"
    literals = {"observed_cube_green": True, "understack_cube_green": False}
    assert prompts.statement(Assumption(formula="g", literals=literals), STACKING, {}) == \
        "the green cube remains within reach and stays clear"
    # without a world there is no telling whether something is on it: the paper's words
    assert ask({"understack_cube_green": False}, None) == \
        "Will you remove the block on top of the green cube?"


def test_a_tower_on_the_cube_is_asked_about_as_blocks():
    tower = load_scene(str(TESTS / "scenes" / "tower-of-three.json"))  # green, blue, red
    assert ask({"understack_cube_green_1": False}, tower, {"cube_green_1": "the bottom cube"}) \
        == "Will you remove the blocks on top of the bottom cube?"
    assert ask({"understack_cube_blue": False}, tower) == \
        "Will you remove the block on top of the blue cube?"


def test_two_objects_the_user_named_alike_are_told_apart():
    sorting_8 = load_scene("sorting-08")
    alike = {"cube_red_1": "the red cubes", "cube_red_2": "the red cubes"}
    assert ask({"observed_cube_red_1": True, "observed_cube_red_2": True}, sorting_8, alike) == (
        "Will the rightmost red cube and the leftmost red cube remain within reach?")


def test_several_objects_with_one_verb_phrase_share_it():
    sorting_4 = load_scene("sorting-04")
    literals = {"observed_cube_red_1": True, "observed_cube_red_2": True, "left_bin_clear": True}
    # Two red cubes, so each is said with where it is, as the grounder would read it back.
    assert ask(literals, sorting_4) == ("Will the red cube on the left and the red cube in the "
                                        "middle remain within reach and will the lid of the left "
                                        "bin be open?")
    assert prompts.statement(Assumption(formula="r", literals=literals), sorting_4, {}) == (
        "the red cube on the left and the red cube in the middle remain within reach and the lid "
        "of the left bin is open")
    # a shared verb phrase is not followed by another about one of its objects alone
    both = {"observed_cube_red": True, "observed_cube_green": True,
            "understack_cube_green": False}
    assert ask(both, STACKING) == ("Will the red cube and the green cube remain within reach "
                                   "and will the green cube stay clear?")


def which(reason, candidates, *, kind="blue cube", words="the blue cube", answer=""):
    from common.grounding import Span
    from common.messages import Candidate, Clarification
    return Clarification(reason=reason, span=Span(start=2, end=5, words=words), kind=kind,
                         answer=answer, candidates=[
                             Candidate(object=f"cube_{k}", distinct=d, description=w)
                             for k, (d, w) in enumerate(candidates)])


LEFT_RIGHT = [("on your left", "the blue cube on your left"),
              ("on your right", "the blue cube on your right")]


def test_which_questions_offer_what_tells_the_candidates_apart_from_the_robots_side():
    assert prompts.which_question(which("ambiguous", LEFT_RIGHT)) == (
        "Which blue cube do you mean: the one on my left or the one on my right?")
    three = [("on your left", ""), ("in the middle", ""), ("closest to you", "")]
    assert prompts.which_question(which("still_ambiguous", three, kind="cube")) == (
        "Which cube do you mean: the one on my left, the one in the middle or the one closest "
        "to me?")
    # The user's own words are said back from the robot's side too.
    assert prompts.which_question(which("ambiguous", LEFT_RIGHT, kind="cube in your hand")) \
        .startswith("Which cube in my hand do you mean:")


def test_a_phrase_with_no_referent_is_quoted_and_its_candidates_described_whole():
    candidates = [("on your left", "the red cube on your left"),
                  ("on your right", "a blue cube on your right")]
    assert prompts.which_question(which("no_referent", candidates, kind="cube",
                                        words="the other one")) == (
        "Which cube do you mean by 'the other one': the red cube on my left or the blue cube "
        "on my right?")


def test_an_answer_that_fits_none_is_quoted_before_the_question_is_asked_again():
    assert prompts.which_question(which("fits_none", LEFT_RIGHT, answer="the green one")) == (
        "Sorry, 'the green one' is none of them. Which blue cube do you mean: the one on my "
        "left or the one on my right?")
    assert prompts.which_question(which("fits_none", LEFT_RIGHT, answer="the one on my left"),
                                  by_phrase=True).startswith(
        "Sorry, 'the one on your left' is none of them. Which blue cube do you mean by "
        "'the blue cube': the blue cube on my left or")
