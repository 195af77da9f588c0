"""Ctrl-C in ``specrepair chat`` lands where chat waits for the robot, never in the middle of
showing what the robot said (``chat_cmd.HeldInterrupts``)."""

from __future__ import annotations

import argparse
import signal
import threading
import time

import pytest

from common.conversation import Finished, Question, Said
from services.cli.chat_cmd import Chat, HeldInterrupts


@pytest.fixture(autouse=True)
def ctrl_c_raises():
    """Ctrl-C as a fresh process has it (KeyboardInterrupt): a test before in the same worker
    may have left a handler of its own (the stack's and the monitor's stop on SIGINT)."""
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


def press_ctrl_c() -> None:
    """SIGINT to the main thread itself, handled at once: sent to the process, it may land on
    another thread (pytest-xdist's), and the main thread runs its handler only later."""
    signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)
    time.sleep(0.01)   # the handler runs when the sleep is interrupted, before anything else


class FakeSession:
    def __init__(self, events):
        self.events, self.stopped = list(events), 0

    def next_event(self, timeout):
        return self.events.pop(0)

    def stop(self):
        self.stopped += 1


class InterruptingPlayer:
    """Plays what the robot says by pressing Ctrl-C in the middle of it."""

    def play(self, wav):
        press_ctrl_c()


def test_ctrl_c_while_the_robot_s_words_are_shown_stops_the_run_and_loses_nothing(capsys):
    result = object()
    session = FakeSession([Said("I'm picking up the red cube.", wav=b"RIFF"),
                           Finished("Stopped.", result)])
    chat = Chat(talk=None, player=InterruptingPlayer(), args=argparse.Namespace(mic=False))
    assert chat.converse(session, None, instructed=True) is result
    assert session.stopped == 1
    out, err = capsys.readouterr()
    assert "robot: I'm picking up the red cube." in out and "robot: Stopped." in out
    assert "stopping the robot" in err


def test_held_interrupts_are_noted_and_the_handler_put_back():
    before = signal.getsignal(signal.SIGINT)
    held = HeldInterrupts()
    with held:
        press_ctrl_c()
        press_ctrl_c()
    assert signal.getsignal(signal.SIGINT) is before
    assert held.take() and not held.take()


class InterruptedWait(FakeSession):
    """A session whose wait for the robot is where Ctrl-C comes, once, with an event just
    arrived (the moment the old handler raised it with the event half taken)."""

    def __init__(self, events):
        super().__init__(events)
        self.pressed = False

    def next_event(self, timeout):
        event = super().next_event(timeout)
        if not self.pressed:
            self.pressed = True
            press_ctrl_c()
        return event


def test_ctrl_c_while_chat_waits_stops_the_run_and_the_event_that_came_is_shown(capsys):
    result = object()
    session = InterruptedWait([Said("I'm picking up the red cube."),
                               Finished("Stopped.", result)])
    chat = Chat(talk=None, player=None, args=argparse.Namespace(mic=False))
    assert chat.converse(session, None, instructed=True) is result
    assert session.stopped == 1
    out, _ = capsys.readouterr()
    assert "robot: I'm picking up the red cube." in out and "robot: Stopped." in out


def test_ctrl_c_at_a_prompt_ends_chat(monkeypatch):
    chat = Chat(talk=None, player=None, args=argparse.Namespace(mic=False))

    def press_then_type(prompt):
        press_ctrl_c()
        return "yes"
    monkeypatch.setattr(chat, "_input", press_then_type)
    before = signal.getsignal(signal.SIGINT)
    with pytest.raises(KeyboardInterrupt):
        chat.converse(FakeSession([Question("Will the blue cube remain within reach?")]), None,
                      instructed=True)
    assert signal.getsignal(signal.SIGINT) is before


def test_ctrl_c_while_the_robot_asks_ends_chat_at_the_prompt_and_sends_no_answer(monkeypatch):
    session = FakeSession([Question("Will the blue cube remain within reach?", wav=b"RIFF")])
    session.answer = lambda *a, **k: pytest.fail("an answer was sent")
    chat = Chat(talk=None, player=InterruptingPlayer(), args=argparse.Namespace(mic=False))
    monkeypatch.setattr(chat, "_input", lambda prompt: pytest.fail("the prompt was shown"))
    before = signal.getsignal(signal.SIGINT)
    with pytest.raises(KeyboardInterrupt):
        chat.converse(session, None, instructed=True)
    assert signal.getsignal(signal.SIGINT) is before
