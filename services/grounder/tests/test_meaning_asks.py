"""What strangers said that the grounder read as another task, and now reads as meant or asks
about: a "them" with nothing before it, a bin kept clear, "the other" with no noun, a vague
number of cubes, "... and then back", two things offered with "or", "never mind" at the end,
cubes stacked "on the blue cube", the bin that opens first. Each was found trying the robot
with phrasings of our own (none is a development set's)."""

from __future__ import annotations

from services.grounder.core import analyze, ground


def asks_about(world, model, said: str, *texts: str) -> None:
    """Each of ``texts`` is asked about, ``said`` quoted in what the robot says, nothing done."""
    for text in texts:
        reply = ground(text, world, model)
        assert not reply.scopes and any(said in p for p in reply.problems), \
            (text, reply.problems)


def does(world, model, text: str) -> None:
    """``text`` is done without a question."""
    reply = ground(text, world, model)
    assert not reply.problems and reply.scopes, (text, reply.problems)


def test_a_bin_kept_clear_is_never_dropped_into_and_the_cubes_said_are_them(model, scenes):
    # "no red cubes in the left bin ..." and "the left bin is off limits" were "I don't know
    # what 'no' means here" (safe, clumsy)
    world = scenes("sorting-04")   # two red cubes, two blue cubes
    reds = {"cube_red_1", "cube_red_2"}
    for text, cubes in (("No red cubes in the left bin please, put them in the right bin.", reds),
                        ("Keep the red cubes out of the left bin and put them in the right bin.",
                         reds),
                        ("The left bin is off limits; put the blue cubes in a bin.",
                         {"cube_blue_1", "cube_blue_2"}),
                        ("Nothing goes in the left bin. Put the blue cubes in a bin.",
                         {"cube_blue_1", "cube_blue_2"})):
        reply = ground(text, world, model)
        assert not reply.problems, (text, reply.problems)
        assert {s.object for s in reply.scopes if s.action == "pickup"} == cubes, text
        assert {s.object for s in reply.scopes if s.action == "drop"} == {"bin_right"}, text
        assert any("into_bin_left'" in f.formula for f in reply.formulas), text
    # a "no" that is no prohibition is still asked about, never guessed
    for text in ("No, put the red cubes in the left bin.", "No red cubes."):
        assert ground(text, world, model).problems, text


def test_them_after_cubes_not_to_put_somewhere_is_those_cubes(model, scenes):
    # "them" lost its cubes with the clause said not to do, and one red cube was moved
    world = scenes("sorting-04")
    for text in ("Don't put the red cubes in the left bin, put them in the right bin.",
                 "The red cubes should not go in the left bin. Put them in the right bin."):
        reply = ground(text, world, model)
        assert not reply.problems, (text, reply.problems)
        assert {s.object for s in reply.scopes if s.action == "pickup"} == \
            {"cube_red_1", "cube_red_2"}, text


def test_them_with_no_cubes_said_before_is_asked_about(model, scenes):
    # the model grounded a bare "them" to one cube: the robot did another task than meant
    world = scenes("sorting-04")
    asks_about(world, model, "which cubes you mean", "Put them in the right bin.",
               "Move those to the left bin.", "Put all of them in the left bin.",
               "Put both of them in the left bin.", "Put those two in the left bin.")
    for text in ("Pick up the red cubes and put them in the right bin.",
                 "Pick up the red cubes and put both of them in the right bin."):
        reply = ground(text, world, model)
        assert not reply.problems and {s.object for s in reply.scopes if s.action == "pickup"} \
            == {"cube_red_1", "cube_red_2"}, text
    # a demonstrative before a noun is no pronoun
    reply = ground("Put those cubes in the left bin.", world, model)
    assert not reply.problems and len([s for s in reply.scopes if s.action == "pickup"]) == 4


def test_the_other_with_no_noun_after_it_is_the_other_one(model, scenes):
    # read as it was it grounded to no cube: the robot would drop what it did not hold
    world = scenes("sorting-04")
    reply = ground("Put the red cube on the left in the left bin and the other in the right "
                   "bin.", world, model)
    assert not reply.problems
    assert [(s.action, s.object) for s in reply.scopes] == [
        ("pickup", "cube_red_1"), ("drop", "bin_left"), ("pickup", "cube_red_2"),
        ("drop", "bin_right")]
    # after both red cubes, "the other one" is one of the two blue cubes: asked, not both moved
    for text in ("Put the red cubes in the left bin and the other one in the right bin.",
                 "Put the red cubes in the left bin and the other in the right bin."):
        result = analyze(text, world, model)
        assert [(c.reason, sorted(k.object for k in c.candidates))
                for c in result.clarifications] == [
            ("no_referent", ["cube_blue_1", "cube_blue_2"])], text
    reply = ground("Put the red cubes in the left bin and the others in the right bin.", world,
                   model)
    assert {s.object for s in reply.scopes if s.action == "pickup"} == {
        "cube_red_1", "cube_red_2", "cube_blue_1", "cube_blue_2"}


def test_a_vague_number_of_cubes_is_asked_about(model, scenes):
    # "half of the cubes" moved all four, "some of the cubes" dropped what was not held
    world = scenes("sorting-04")
    for text in ("Put half of the cubes in the left bin.", "Put some of the cubes in the left "
                 "bin.", "Put a few cubes in the left bin.", "Put most of the red ones in the "
                 "right bin.", "Put every other cube in the left bin."):
        reply = ground(text, world, model)
        assert not reply.scopes and len(reply.problems) == 1 and \
            "which cubes you mean" in reply.problems[0], (text, reply.problems)   # one line


def test_back_where_it_was_is_asked_about(model, scenes):
    # "... and then back" was left out: the robot did half of what was asked
    world = scenes("stacking-02")
    asks_about(world, model, "'back'", "Move the red cube onto the green cube and then back.",
               "Put the red cube on the green cube and back again.")
    does(world, model, "Pick up the cube at the back.")   # a place at the back is no return


def test_two_things_offered_with_or_are_asked_about(model, scenes):
    # the grammar read "or" as "and": both cubes were moved where one was meant
    world = scenes("sorting-02")
    asks_about(world, model, "'or'",
               "Put the red cube in the left bin or the blue cube in the right bin.",
               "Put the red or the blue cube in the left bin.")
    # a bin either of which will do is no question
    does(world, model, "Put the red cube in the left bin, or the right bin.")


def test_never_mind_after_an_instruction_takes_it_back(model, scenes):
    # "... Never mind." was "I don't know what 'never' means here"
    world = scenes("sorting-02")
    for text in ("Put the blue cube in the right bin. Never mind.",
                 "Put the blue cube in the right bin, forget it.",
                 "Put the blue cube in the right bin. Never mind, forget it."):
        reply = ground(text, world, model)
        assert not reply.scopes and not reply.problems and \
            reply.plan == "Okay, I won't do anything.", (text, reply.plan, reply.problems)


def test_an_order_from_side_to_side_is_asked_about(model, scenes):
    # "from left to right" was left out, and the cubes put in another order
    asks_about(scenes("sorting-04"), model, "'from left to right'",
               "Put the cubes in the left bin from left to right.")
    does(scenes("sorting-04"), model, "Pick up the red cube from the left.")


def test_cubes_stacked_on_a_cube_said_last_are_asked_in_which_order(model, scenes):
    # read as a tower of its colours in the order said, the blue cube went on top of the others
    world = scenes("stacking-02")
    for text in ("Pick up the red cube and the green cube and stack them on the blue cube.",
                 "Pick up the red and green cubes and stack them on the blue cube."):
        reply = ground(text, world, model)
        assert not reply.scopes and reply.proposal == (
            "put the red cube on the blue cube, then put the green cube on the red cube"), text
    reply = ground("Take the red cube and stack it on the blue cube.", world, model)
    assert [(s.action, s.object) for s in reply.scopes] == [("pickup", "cube_red_1"),
                                                           ("stack", "cube_blue_1")]


def test_the_bin_whose_lid_opens_first_is_asked_about(model, scenes):
    # "the first bin that opens" was the leftmost bin, whenever its lid opens
    world = scenes("sorting-06")   # the left lid opens at 4 s, the right at 8 s
    asks_about(world, model, "opens", "Put the blue cube in the first bin that opens.",
               "Put the blue cube in the bin that opens first.")
    does(world, model, "Once the right bin opens, put the blue cube in it.")


def test_a_guess_is_proposed_only_with_each_cube_named_once(model, scenes):
    # "Should I ..., then pick up the red cube on the left?" for a "first" no one meant as a
    # cube, and both red cubes for "the red cube" after a word not known
    world = scenes("sorting-06")   # two red cubes
    for text in ("Put the blue cube in whichever bin opens first.",
                 "Zorp the red cube into the left bin."):
        reply = ground(text, world, model)
        assert not reply.scopes and not reply.proposal and "won't guess" in reply.problems[0], \
            (text, reply.problems)
    reply = ground("Zorp the red cube into the left bin.", scenes("sorting-02"), model)
    assert reply.proposal == "put the red cube in the left bin"


def test_cubes_put_nowhere_and_sorting_unsaid_are_asked_about(model, scenes):
    # "put away the blue cubes" held both blue cubes, "sort the red cubes into the left bin" too
    # ("sort" moved nothing), and "sort the cubes" answered with a hand already full
    world = scenes("sorting-04")
    asks_about(world, model, "where to put", "Put away the blue cubes.", "Put the blue cubes.")
    reply = ground("Sort the red cubes into the left bin.", world, model)
    assert {(s.action, s.object) for s in reply.scopes} == {
        ("pickup", "cube_red_1"), ("drop", "bin_left"), ("pickup", "cube_red_2")}
    reply = ground("Sort the cubes.", world, model)
    assert not reply.scopes and reply.proposal == (
        "put all the red cubes in the left bin, then put all the blue cubes in the right bin")
    does(world, model, "Pick up the blue cubes.")   # held, as said


def test_a_lid_to_open_or_close_is_said_to_be_no_step(model, scenes):
    # "... and close the lid" was read as a put that moved the cube again
    world = scenes("sorting-05")   # the right lid opens at 6 s
    asks_about(world, model, "lid", "Put the red cube in the left bin and close the lid.",
               "Open the right bin and put the blue cube in it.")
    does(world, model, "Wait for the right bin to open, then put the blue cube in it.")
