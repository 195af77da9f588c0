"""Ctrl-C in ``specrepair chat`` lands where chat waits for the robot, never in the middle of
showing what the robot said (``chat_cmd.HeldInterrupts``)."""

from __future__ import annotations

import argparse
import os
import signal

from common.conversation import Finished, Said
from services.cli.chat_cmd import Chat, HeldInterrupts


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
        os.kill(os.getpid(), signal.SIGINT)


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
        os.kill(os.getpid(), signal.SIGINT)
        os.kill(os.getpid(), signal.SIGINT)
    assert signal.getsignal(signal.SIGINT) is before
    assert held.take() and not held.take()
