"""``specrepair session`` with repeated ``--answer``: the answers in order, one per question (a
which-question or a yes/no question), the last one used again; over a real router with the real
dialog service and the dialog tests' fake grounder, synth, perception and robot."""

from __future__ import annotations

import io
import json
from collections.abc import Iterator

import pytest
import zenoh

from common.config import router_config
from common.conversation import Finished, Question, event_of
from common.grounding import Span
from common.messages import Candidate, Clarification, Say, SessionResult
from common.spec import Assumption
from services.cli import main
from services.cli.errors import CommandError
from services.cli.session_cmd import Answers
from services.dialog.service import build
from services.dialog.store import SessionStore
from services.dialog.tests.fakes import FakeStack, FakeSynth
from services.dialog.tests.test_clarify import PICK, WHICH_BLUE, blue_cubes, case, picked
from services.dialog.tests.test_service import fake_services
from common.stack import free_endpoint
from tests.conftest import RunningService

BLUE = Assumption(formula="observed_cube_blue", literals={"observed_cube_blue": True})
RED = Assumption(formula="observed_cube_red", literals={"observed_cube_red": True})


@pytest.fixture(scope="module")
def stack(tmp_path_factory) -> Iterator[tuple[str, FakeStack, SessionStore]]:
    """A router, the dialog and fake services: "the blue cube" of sorting-03 fits two cubes,
    and the task needs two assumptions, each asked about in turn."""
    endpoint = free_endpoint()
    _, fake, _ = case([blue_cubes(2, 5)], picked((2, 5)))
    fake.synth = FakeSynth(ranked=[BLUE, RED], repairs=[{BLUE.formula, RED.formula}])
    store = SessionStore(tmp_path_factory.mktemp("session-cmd") / "sessions.sqlite")
    dialog = build(speech=False, store=store)
    services = fake_services(fake)
    with zenoh.open(router_config([endpoint])), RunningService(dialog, endpoint), \
            RunningService(services["grounder"], endpoint), \
            RunningService(services["synth"], endpoint), \
            RunningService(services["perception"], endpoint), \
            RunningService(services["robot"], endpoint):
        yield endpoint, fake, store


def session(stack, capsys, *answers: str) -> tuple[int, dict, str]:
    endpoint, _, _ = stack
    argv = ["session", "--scene", "sorting-03", "--instruction", PICK, "--json", "--no-execute",
            "--connect", endpoint]
    for answer in answers:
        argv += ["--answer", answer]
    status = main(argv)
    captured = capsys.readouterr()
    return status, json.loads(captured.out), captured.err


def test_answers_are_used_in_order_and_the_last_one_for_every_question_after_it(stack, capsys):
    status, result, err = session(stack, capsys, "the green one", "the one on your left", "yes")
    assert status == 0, err
    robot = [line["text"] for line in result["transcript"] if line["speaker"] == "robot"]
    user = [line["text"] for line in result["transcript"] if line["speaker"] == "user"]
    assert robot[:2] == [WHICH_BLUE, f"Sorry, 'the green one' is none of them. {WHICH_BLUE}"]
    assert user == [PICK, "the green one", "the one on your left", "yes", "yes"]
    assert [(c["answer"], c["chosen"]) for c in result["clarifications"]] == [
        ("the green one", None), ("the one on your left", "cube_blue_1")]
    assert [(p["assumption"]["formula"], p["answer"]) for p in result["prompts"]] == [
        ("observed_cube_blue", "yes"), ("observed_cube_red", "yes")]
    assert result["verdict"] == "realizable" and not result["executed"]
    stored = stack[2].session(result["session_id"])
    assert [c["answer"] for c in stored["clarifications"]] == ["the green one",
                                                              "the one on your left"]
    assert main(["sessions", result["session_id"], "--store", str(stack[2].path)]) == 0
    shown = capsys.readouterr().out.splitlines()
    assert shown[-2:] == [
        "  which 'the blue cube' (cube_blue_1, cube_blue_2): answered 'the green one'",
        "  which 'the blue cube' (cube_blue_1, cube_blue_2): answered 'the one on your left', "
        "chose cube_blue_1"]


def test_answer_yes_alone_answers_yes_and_a_which_question_it_fits_none_of_ends_with_2(
        stack, capsys):
    status, result, err = session(stack, capsys, "yes")
    assert status == 2
    assert [c["answer"] for c in result["clarifications"]] == ["yes", "yes", "yes"]
    assert result["problems"] == ["I couldn't tell which blue cube you mean by 'the blue cube'"]
    assert err.strip().splitlines()[-1] == (
        "specrepair session: the instruction was not understood: I couldn't tell which blue "
        "cube you mean by 'the blue cube'")


def test_never_mind_calls_it_off_nothing_done_status_2(stack, capsys):
    asked = len(stack[1].synth.requests)
    status, result, err = session(stack, capsys, "never mind")
    assert status == 2 and not result["executed"] and result["verdict"] is None
    assert [line["text"] for line in result["transcript"]][-1] == (
        "All right, I won't do anything, then.")
    assert len(stack[1].synth.requests) == asked  # nothing was planned
    assert err.strip().splitlines()[-1] == (
        "specrepair session: called off when asked which one 'the blue cube' meant "
        "('never mind'); nothing was done")


def prompt(text: str, *, which: bool) -> Question:
    clarification = Clarification(
        reason="ambiguous", span=Span(start=2, end=5, words="the blue cube"), kind="blue cube",
        candidates=[Candidate(object="cube_blue_1", distinct="on your left",
                              description="the blue cube on your left")]) if which else None
    return event_of(Say(session_id="s", kind="prompt", text=text, clarification=clarification,
                        awaiting_reply=True))


def test_ask_asks_at_the_terminal_a_which_question_without_a_yes_no_hint(monkeypatch, capsys):
    monkeypatch.setattr("sys.stdin", io.StringIO("\nthe left one\nyes\n"))
    answers = Answers(["no", "ask"])
    assert answers.next(prompt("Will it?", which=False)) == "no"
    assert answers.next(prompt("Which blue cube do you mean?", which=True)) == "the left one"
    assert answers.next(prompt("Will the blue cube remain within reach?", which=False)) == "yes"
    asked = capsys.readouterr().err
    # The empty line was no answer to the which-question: it was asked again.
    assert asked.count("Which blue cube do you mean? ") == 2 and "mean? [yes/no]" not in asked
    assert "Will the blue cube remain within reach? [yes/no] " in asked


def test_empty_answers_are_refused():
    with pytest.raises(CommandError, match="--answer is empty"):
        Answers(["yes", "  "])


class ScriptedSession:
    """What the robot says, in order, and what was sent back."""

    def __init__(self, events: list):
        self.events, self.sent = list(events), []

    def next_event(self, timeout: float):
        return self.events.pop(0)

    def answer(self, text=None, *, audio_wav=None) -> None:
        self.sent.append(text)


def test_chat_shows_a_which_question_like_any_prompt_and_sends_the_typed_answer(monkeypatch,
                                                                                capsys):
    from argparse import Namespace

    from services.cli.chat_cmd import Chat

    monkeypatch.setattr("sys.stdin", io.StringIO("the one on your left\n"))
    done = SessionResult(session_id="s")
    session = ScriptedSession([prompt(WHICH_BLUE, which=True), Finished("Done.", done)])
    chat = Chat(None, None, Namespace(mic=False, local=False))
    assert chat.converse(session, None, instructed=True) == done
    assert session.sent == ["the one on your left"]
    assert f"robot: {WHICH_BLUE}" in capsys.readouterr().out


def test_a_stranger_cannot_answer_a_sessions_which_question(stack):
    """Only the token of the session's first utterance answers which cube it means: the same
    session id with another token is dropped, and the owner's answer decides."""
    from common.client import BusClient
    from common.config import client_config
    from common.conversation import DialogClient

    endpoint = stack[0]
    with BusClient(client_config([endpoint])) as client, DialogClient(client) as owner, \
            DialogClient(client, session_id=owner.session_id) as stranger:
        owner.wait_for_dialog()
        owner.utter(PICK, scene="sorting-03", execute=False, ask_again=False)
        assert owner.next_say(timeout=60).text == WHICH_BLUE
        stranger.utter("the one on your right")
        owner.utter("the one on your left")
        while (say := owner.next_say(timeout=60)).kind != "done":
            if say.kind == "prompt":
                owner.utter("yes")
    assert [(c.answer, c.chosen) for c in say.result.clarifications] == [
        ("the one on your left", "cube_blue_1")]
    assert "the one on your right" not in [t.text for t in say.result.transcript]


def chat(stack, monkeypatch, capsys, lines: str) -> tuple[int, str, str]:
    monkeypatch.setattr("sys.stdin", io.StringIO(lines))
    status = main(["chat", "--scene", "sorting-03", "--quiet", "--connect", stack[0]])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def test_chat_reads_on_after_a_reply_to_no_question_and_ends_with_the_sessions_status(
        stack, monkeypatch, capsys):
    status, out, err = chat(stack, monkeypatch, capsys,
                            f"yes\n{PICK}\nthe one on your left\nyes\nyes\n")
    assert "robot: There is no question to answer yet: tell me what to do first." in out
    assert f"robot: {WHICH_BLUE}" in out
    assert out.count("you> ") == 6  # "yes", the instruction, 3 answers, the next instruction
    assert status == 0, err


def test_chat_ending_its_input_with_a_question_open_exits_2(stack, monkeypatch, capsys):
    status, out, err = chat(stack, monkeypatch, capsys, f"{PICK}\n")
    assert f"robot: {WHICH_BLUE}" in out
    assert status == 2
    assert "input ended before the session did" in err


def test_an_instruction_too_long_to_take_is_answered_with_a_sentence(stack, monkeypatch, capsys):
    long = "put the red cube in the left bin " * 400  # 13,200 characters
    status, out, err = chat(stack, monkeypatch, capsys, f"{long}\n")
    assert "robot: That's too long for me: please say it in fewer than 10,000 characters." in out
    # Asked again; the end of input then leaves it not accepted.
    assert out.count("you> ") == 2 and status == 2
    assert main(["session", "--scene", "sorting-03", "--instruction", long,
                 "--connect", stack[0]]) == 2
    assert capsys.readouterr().err.strip() == (
        "specrepair session: --instruction has 13,200 characters, more than the 10,000 the "
        "robot takes")
