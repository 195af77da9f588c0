"""Asking which object a phrase means, with a fake grounder that keeps the grounder's contract:
asked before anything else, answers grounded again as choices, asked again while they do not
decide, "never mind", two phrases in turn, what is recorded, and a re-plan with the same
choices."""

from __future__ import annotations

import msgspec

from common import keys
from common.grounding import Span
from common.messages import Candidate, Choice, GroundReply
from common.scenes import load_scene
from common.spec import Assumption
from services.dialog.actions import Call, Record, Speak
from services.dialog.loop import Session
from services.dialog.store import SessionStore
from services.dialog.tests.fakes import (FakeGrounder, FakeStack, FakeSynth, Unclear, grounding,
                                         mention, paper_spec, records, says, scope)

PICK = "Pick up the blue cube"
PUT = "Put the blue cube in the bin"
BLUE = Assumption(formula="observed_cube_blue", literals={"observed_cube_blue": True})

WHICH_BLUE = ("Which blue cube do you mean: the one on my left or the one on my right?")


def blue_cubes(start: int, end: int, *, third: bool = False) -> Unclear:
    """"the blue cube" of sorting-03: on the user's "your left" and "your right" (a third one
    for three candidates)."""
    candidates = [
        (Candidate(object="cube_blue_1", distinct="on your left",
                   description="the blue cube on your left"), {"left", "first"}),
        (Candidate(object="cube_blue_2", distinct="on your right",
                   description="the blue cube on your right"), {"right", "second"})]
    if third:
        candidates = [
            (Candidate(object="cube_blue_1", distinct="on your left nearest you",
                       description="the blue cube on your left nearest you"), {"left", "near"}),
            (Candidate(object="cube_blue_2", distinct="on your left furthest from you",
                       description="the blue cube on your left furthest from you"),
             {"left", "far"}),
            (Candidate(object="cube_blue_3", distinct="on your right",
                       description="the blue cube on your right"), {"right"})]
    return Unclear(span=Span(start=start, end=end, words="the blue cube"), kind="blue cube",
                   candidates=candidates)


def bins(start: int, end: int) -> Unclear:
    return Unclear(span=Span(start=start, end=end, words="the bin"), kind="bin", candidates=[
        (Candidate(object="bin_left", distinct="on your left",
                   description="the bin on your left"), {"left"}),
        (Candidate(object="bin_right", distinct="on your right",
                   description="the bin on your right"), {"right"})])


def picked(span: tuple[int, int], drop: tuple[int, int] | None = None):
    """The grounding once every phrase is decided: pick up the chosen cube (and drop it in the
    chosen bin), its object symbols at the phrases' spans."""
    def ground(decided: dict[tuple[int, int], str]) -> GroundReply:
        cube = decided[span]
        scopes = [scope("pickup", "right", cube, "pickup_right")]
        objects = [mention(cube, *span, "the blue cube")]
        references = {cube: "the blue cube"}
        if drop is not None:
            bin_ = decided[drop]
            scopes.append(scope("drop", "right", bin_, "drop_right"))
            objects.append(mention(bin_, *drop, "the bin"))
            references[bin_] = "the bin"
        reply = grounding("sorting", paper_spec("sort_pickup_blue"), references, scopes)
        return msgspec.structs.replace(reply, grounding=msgspec.structs.replace(
            reply.grounding, objects=objects))
    return ground


def case(phrases: list[Unclear], ground, **synth) -> tuple[Session, FakeStack, FakeGrounder]:
    grounder = FakeGrounder(phrases, ground)
    synth = synth or {"ranked": [BLUE], "repairs": [{BLUE.formula}]}
    stack = FakeStack(load_scene("sorting-03"), grounder, FakeSynth(**synth))
    return Session("c1"), stack, grounder


def prompts_of(out) -> list[Speak]:
    return [a for a in out if isinstance(a, Speak) and a.kind == "prompt"]


def test_an_ambiguous_phrase_is_asked_about_first_and_the_answer_grounds_it_again():
    session, stack, grounder = case([blue_cubes(2, 5)], picked((2, 5)))
    out = stack.run(session, session.on_utterance(PICK, scene="sorting-03"))
    (asked,) = prompts_of(out)
    assert asked.text == WHICH_BLUE
    assert asked.clarification.span.words == "the blue cube" and asked.assumption is None
    assert session.state == "clarifying" and stack.synth.requests == []  # nothing planned yet
    assert grounder.requests[0].choices == []

    out = stack.run(session, session.on_utterance("the one on your right"))
    assert grounder.requests[-1].choices == [Choice(
        start=2, end=5, answer="the one on your right", candidates=["cube_blue_1", "cube_blue_2"])]
    assert grounder.requests[-1].text == PICK
    # Grounded now: planned, and the yes/no question comes after the which-question.
    (question,) = prompts_of(out)
    assert question.assumption == BLUE and question.clarification is None
    stack.run(session, session.on_utterance("yes"))
    assert session.result.task_complete
    assert [b.object for b in stack.executed[0].bindings] == ["cube_blue_2"]
    (record,) = session.result.clarifications
    assert (record.text, record.phrase, record.candidates, record.answer, record.chosen) == (
        WHICH_BLUE, "the blue cube", ["cube_blue_1", "cube_blue_2"], "the one on your right",
        "cube_blue_2")


def test_an_answer_that_narrows_but_does_not_decide_is_asked_about_again():
    session, stack, grounder = case([blue_cubes(2, 5, third=True)], picked((2, 5)),
                                    ranked=[], repairs=[], realizable_with_init=True)
    out = stack.run(session, session.on_utterance(PICK))
    assert says(out, "prompt") == [
        "Which blue cube do you mean: the one on my left nearest me, the one on my left "
        "furthest from me or the one on my right?"]
    out = stack.run(session, session.on_utterance("the left one"))
    (again,) = prompts_of(out)
    assert again.clarification.reason == "still_ambiguous"
    assert again.text == ("Which blue cube do you mean: the one on my left nearest me or the one "
                          "on my left furthest from me?")
    stack.run(session, session.on_utterance("the far one"))
    assert [c.answer for c in grounder.requests[-1].choices] == ["the left one", "the far one"]
    assert [c.candidates for c in grounder.requests[-1].choices] == [
        ["cube_blue_1", "cube_blue_2", "cube_blue_3"], ["cube_blue_1", "cube_blue_2"]]
    assert session.result.task_complete
    # The first answer did not decide; the second chose the cube that was run.
    assert [(r.answer, r.chosen) for r in session.result.clarifications] == [
        ("the left one", None), ("the far one", "cube_blue_2")]


def test_an_answer_that_fits_none_is_told_so_and_asked_again():
    session, stack, grounder = case([blue_cubes(2, 5)], picked((2, 5)),
                                    ranked=[], repairs=[], realizable_with_init=True)
    stack.run(session, session.on_utterance(PICK))
    out = stack.run(session, session.on_utterance("the green one"))
    assert says(out, "prompt") == [f"Sorry, 'the green one' is none of them. {WHICH_BLUE}"]
    # A yes/no answer to a which-question is just an answer, that fits none either.
    out = stack.run(session, session.on_utterance("yes"))
    assert says(out, "prompt") == [f"Sorry, 'yes' is none of them. {WHICH_BLUE}"]
    assert session.state == "clarifying"
    stack.run(session, session.on_utterance("the first one"))
    assert [c.answer for c in grounder.requests[-1].choices] == [
        "the green one", "yes", "the first one"]
    assert session.result.task_complete
    assert [(r.answer, r.chosen) for r in session.result.clarifications] == [
        ("the green one", None), ("yes", None), ("the first one", "cube_blue_1")]


def test_answers_that_keep_fitting_none_end_a_one_instruction_session_saying_why():
    session, stack, _ = case([blue_cubes(2, 5)], picked((2, 5)))
    stack.run(session, session.on_utterance(PICK, ask_again=False))
    for _ in range(2):
        out = stack.run(session, session.on_utterance("yes"))
        assert session.state == "clarifying"
    out = stack.run(session, session.on_utterance("yes"))
    assert says(out, "error") == [
        "Sorry. I couldn't tell which blue cube you mean by 'the blue cube'."]
    assert session.done and session.result.problems == [
        "I couldn't tell which blue cube you mean by 'the blue cube'"]
    assert stack.synth.requests == [] and stack.executed == []


def test_never_mind_ends_the_session_politely_with_nothing_done():
    session, stack, grounder = case([blue_cubes(2, 5)], picked((2, 5)))
    stack.run(session, session.on_utterance(PICK))
    out = stack.run(session, session.on_utterance("Oh, never mind."))
    assert session.done and says(out) == ["All right, I won't do anything, then."]
    assert out[-1].kind == "done" and out[-1].result == session.result
    assert len(grounder.requests) == 1 and stack.synth.requests == [] and stack.executed == []
    result = session.result
    assert not result.executed and result.verdict is None and result.problems == []
    assert [(r.answer, r.chosen) for r in result.clarifications] == [("Oh, never mind.", None)]


def test_two_unclear_phrases_are_asked_about_one_after_the_other():
    session, stack, grounder = case([blue_cubes(1, 4), bins(5, 7)], picked((1, 4), (5, 7)),
                                    ranked=[], repairs=[], realizable_with_init=True)
    out = stack.run(session, session.on_utterance(PUT))
    assert says(out, "prompt") == [WHICH_BLUE]
    out = stack.run(session, session.on_utterance("the left one"))
    (which_bin,) = prompts_of(out)
    assert which_bin.text == "Which bin do you mean: the one on my left or the one on my right?"
    assert which_bin.clarification.span == Span(start=5, end=7, words="the bin")
    stack.run(session, session.on_utterance("the one on your right"))
    assert [(c.start, c.end, c.answer) for c in grounder.requests[-1].choices] == [
        (1, 4, "the left one"), (5, 7, "the one on your right")]
    assert [(b.primitive, b.object) for b in stack.executed[0].bindings] == [
        ("pickup", "cube_blue_1"), ("drop", "bin_right")]
    assert [(r.phrase, r.chosen) for r in session.result.clarifications] == [
        ("the blue cube", "cube_blue_1"), ("the bin", "bin_right")]


def test_a_phrase_with_no_referent_is_asked_about_by_its_words_every_time():
    other = Unclear(span=Span(start=2, end=5, words="the other one"), kind="cube",
                    reason="no_referent", candidates=[
                        (Candidate(object="cube_red_1", distinct="on your left",
                                   description="the red cube on your left"), {"red"}),
                        (Candidate(object="cube_blue_1", distinct="in the middle",
                                   description="the blue cube in the middle"), {"blue"})])
    session, stack, _ = case([other], picked((2, 5)))
    out = stack.run(session, session.on_utterance("Pick up the other one"))
    expected = ("Which cube do you mean by 'the other one': the red cube on my left or the blue "
                "cube in the middle?")
    assert says(out, "prompt") == [expected]
    out = stack.run(session, session.on_utterance("the green one"))
    assert says(out, "prompt") == [f"Sorry, 'the green one' is none of them. {expected}"]


def test_questions_and_answers_are_in_the_transcript_the_records_and_the_store(tmp_path):
    session, stack, _ = case([blue_cubes(1, 4), bins(5, 7)], picked((1, 4), (5, 7)),
                             ranked=[], repairs=[], realizable_with_init=True)
    out = stack.run(session, session.on_utterance(PUT, scene="sorting-03"))
    out += stack.run(session, session.on_utterance("the green one"))
    out += stack.run(session, session.on_utterance("the right one"))
    out += stack.run(session, session.on_utterance("left"))
    lines = [(t.speaker, t.text) for t in session.result.transcript]
    assert lines[:7] == [
        ("user", PUT), ("robot", WHICH_BLUE), ("user", "the green one"),
        ("robot", f"Sorry, 'the green one' is none of them. {WHICH_BLUE}"),
        ("user", "the right one"),
        ("robot", "Which bin do you mean: the one on my left or the one on my right?"),
        ("user", "left")]
    written = records(out, "clarification")
    # Asked, answered, and once grounded the object chosen, each under the question's index.
    assert [(r["index"], r["answer"], r["chosen"]) for r in written] == [
        (0, "", None), (0, "the green one", None), (1, "", None), (1, "the right one", None),
        (2, "", None), (2, "left", None), (1, "the right one", "cube_blue_2"),
        (2, "left", "bin_left")]
    assert [r["reason"] for r in written] == ["ambiguous"] * 2 + ["fits_none"] * 2 + [
        "ambiguous"] * 2 + ["fits_none", "ambiguous"]
    store = SessionStore(tmp_path / "sessions.sqlite")
    for action in out:
        if isinstance(action, Record):
            store.write(session.id, action.kind, action.data)
    stored = store.session("c1")
    assert [(c["reason"], c["phrase"], c["answer"], c["chosen"])
            for c in stored["clarifications"]] == [
        ("ambiguous", "the blue cube", "the green one", None),
        ("fits_none", "the blue cube", "the right one", "cube_blue_2"),
        ("ambiguous", "the bin", "left", "bin_left")]
    assert stored["clarifications"][0]["candidates"] == ["cube_blue_1", "cube_blue_2"]
    assert stored["result"]["clarifications"] == msgspec.to_builtins(
        session.result.clarifications)
    assert [(t["speaker"], t["text"]) for t in stored["transcript"]] == lines


def test_a_new_plan_after_the_world_changed_grounds_again_with_the_same_choices():
    session, stack, grounder = case([blue_cubes(2, 5)], picked((2, 5)))
    stack.run_end = ["stale_plan", "done"]
    stack.run(session, session.on_utterance(PICK))
    stack.run(session, session.on_utterance("the one on your left"))
    out = stack.run(session, session.on_utterance("yes"))
    assert "The table changed before I could start, so I'm planning again from what I see " \
        "now." in says(out, "info")
    first, again = grounder.requests[1:]
    assert again.choices == first.choices and len(again.choices) == 1
    assert says(out, "prompt") == []  # nothing asked again: the answer still decides
    # The accepted assumption holds in the new plan too.
    assert BLUE.formula in {c.formula for c in stack.synth.requests[-1].spec.section(
        "env_liveness")}
    assert [r.promises for r in stack.executed] == [[BLUE], [BLUE]]
    assert session.result.task_complete and len(session.result.clarifications) == 1


def test_a_grounder_that_is_down_after_the_answer_gets_the_choice_when_it_is_back():
    session, stack, grounder = case([blue_cubes(2, 5)], picked((2, 5)))
    stack.run(session, session.on_utterance(PICK))
    stack.down = {"grounder"}
    actions = session.on_utterance("the one on your left")
    (call,) = [a for a in actions if isinstance(a, Call)]
    out = stack.answer(session, call)
    assert says(out, "error") == ["I can't reach the grounder, trying again."]
    stack.down = set()
    out = stack.run(session, out)
    (retry,) = [a for a in out if isinstance(a, Call) and a.key == keys.GROUND]
    assert retry.request.choices == call.request.choices and len(call.request.choices) == 1
    assert "The grounder is back; continuing." in says(out, "info")
    assert says(out, "prompt") == ["Will the blue cube remain within reach?"]


def test_the_object_chosen_is_the_candidate_grounded_at_the_phrase_when_that_tells():
    from common.grounding import GroundingSet
    from services.dialog.readings import chosen_object

    def reply(*objects, references=()):
        return GroundReply(task="stacking", grounding=GroundingSet(objects=list(objects)),
                           references={o: "it" for o in references})
    both = ["cube_blue_1", "cube_blue_2"]
    # "Put the blue cube on the other blue cube": tokens 1-4 and 5-9.
    on_other = reply(mention("cube_blue_2", 1, 4, "the blue cube"),
                     mention("cube_blue_1", 5, 9, "the other blue cube"))
    assert chosen_object(on_other, (1, 4), both) == "cube_blue_2"
    assert chosen_object(on_other, (5, 9), both) == "cube_blue_1"
    # A phrase inside tells ("blue cube" of "the blue cube"); one around it does not, when the
    # other candidate is grounded too.
    assert chosen_object(reply(mention("cube_blue_1", 2, 4, "blue cube")), (1, 4), both) \
        == "cube_blue_1"
    assert chosen_object(reply(mention("cube_blue_1", 1, 9, "the blue cube on it"),
                               references=both), (1, 4), both) is None
    # Without spans, the only candidate grounded at all; two of them tell nothing.
    assert chosen_object(reply(references=["cube_blue_2"]), (1, 4), both) == "cube_blue_2"
    assert chosen_object(reply(references=both), (1, 4), both) is None


def test_in_a_chat_the_robot_that_cannot_tell_asks_for_the_instruction_again_afresh():
    session, stack, grounder = case([blue_cubes(2, 5)], picked((2, 5)))
    stack.run(session, session.on_utterance(PICK))
    for _ in range(2):
        stack.run(session, session.on_utterance("the green one"))
    out = stack.run(session, session.on_utterance("the green one"))
    assert says(out, "info") == ["Sorry. I couldn't tell which blue cube you mean by 'the blue "
                                 "cube'. Please tell me again what to do."]
    assert session.state == "new"
    out = stack.run(session, session.on_utterance(PICK))
    assert grounder.requests[-1].choices == [] and says(out, "prompt") == [WHICH_BLUE]
