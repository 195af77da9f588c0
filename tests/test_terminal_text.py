"""Text from users, scenes and the shared session store reaches a terminal as text, never as
escape sequences (issue 29, finding 4): one user's ``ESC[2J``, OSC 0 (title), OSC 8 (link) or
OSC 52 (clipboard) must not act on another user's terminal through ``session``, ``chat`` or
``sessions``. Through the real commands over a real router with the real dialog service."""

from __future__ import annotations

import io
import json

import pytest

from services.cli import main
from services.cli.output import terminal_text
from services.dialog.tests.test_clarify import PICK
from tests.test_session_command import stack  # noqa: F401  (the fixture)

CLEAR = "\x1b[2J"
TITLE = "\x1b]0;you have been pwned\x07"
LINK = "\x1b]8;;https://evil.example/\x1b\\click\x1b]8;;\x1b\\"
CLIPBOARD = "\x1b]52;c;cm0gLXJmIH4K\x07"
C1_CSI = "\x9b2J"
REVERSED = "\u202etxt.exe"
HOSTILE = f"{CLEAR}{TITLE}{LINK}{CLIPBOARD}{C1_CSI}{REVERSED}\rrobot: forged"


def assert_inert(shown: str) -> None:
    """Nothing a terminal would act on: no ESC, BEL, CR, C1 control or bidi override."""
    bad = [c for c in shown if (ord(c) < 0x20 and c not in "\n\t") or 0x7F <= ord(c) < 0xA0
           or c in "\u202a\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069"]
    assert not bad, f"control characters reached the terminal: {bad!r} in {shown!r}"


def test_controls_are_removed_and_bidi_controls_shown_by_their_code():
    assert terminal_text(f"a{CLEAR}b") == "a[2Jb"
    assert terminal_text("tab\tand\nnewline") == "tab\tand\nnewline"
    assert terminal_text("tab\tand\nnewline", one_line=True) == "tab and newline"
    assert terminal_text(REVERSED) == "<U+202E>txt.exe"
    assert terminal_text("\u2067x\u2069\u200f") == "<U+2067>x<U+2069><U+200F>"
    assert terminal_text("\x00\x7f\x85\x9f") == ""
    assert terminal_text("Pick up the blue cube ✓ çà 漢字") == "Pick up the blue cube ✓ çà 漢字"
    assert_inert(terminal_text(HOSTILE))


def test_session_shows_the_users_and_the_robots_words_inert(stack, capsys):  # noqa: F811
    """The instruction, the answers and the robot's lines that quote them ("Sorry, '…' is none
    of them"), and the reason of the exit status."""
    status = main(["session", "--scene", "sorting-03", "--instruction", f"{PICK} {HOSTILE}",
                   "--no-execute", "--answer", f"the green one {HOSTILE}", "--answer",
                   "the one on your left", "--answer", "yes", "--connect", stack[0]])
    out, err = capsys.readouterr()
    assert status == 0, err
    assert "you: Pick up the blue cube [2J]0;you have been pwned" in out, out
    assert "Sorry, 'the green one [2J" in out, out
    assert "<U+202E>txt.exe" in out
    assert_inert(out)
    assert_inert(err)


def test_sessions_shows_a_hostile_session_of_the_shared_store_inert(stack, capsys):  # noqa: F811
    endpoint, _, store = stack
    assert main(["session", "--scene", "sorting-03", "--instruction", f"{PICK} {HOSTILE}",
                 "--no-execute", "--answer", "the one on your left", "--answer", "yes",
                 "--connect", endpoint, "--json"]) == 0
    session_id = json.loads(capsys.readouterr().out)["session_id"]
    assert main(["sessions", "--store", str(store.path)]) == 0
    listed = capsys.readouterr().out
    assert session_id in listed and "[2J]0;you have been pwned" in listed
    assert_inert(listed)
    assert len([line for line in listed.splitlines() if session_id in line]) == 1
    assert main(["sessions", session_id, "--store", str(store.path)]) == 0
    shown = capsys.readouterr().out
    assert "user: Pick up the blue cube [2J" in shown
    assert_inert(shown)
    assert "robot: forged" not in shown.splitlines()  # the CR did not start a forged line
    # the JSON keeps the text as it was said, every control escaped (\u001b, \u009b, \u202e)
    assert main(["sessions", session_id, "--store", str(store.path), "--json"]) == 0
    raw = capsys.readouterr().out
    assert_inert(raw)
    document = json.loads(raw)
    assert document["transcript"][0]["text"].startswith(f"{PICK} {CLEAR}{TITLE}")


def test_chat_shows_the_robots_lines_inert(stack, monkeypatch, capsys):  # noqa: F811
    lines = f"{PICK}\nthe green one {HOSTILE}\nthe one on your left\nyes\nyes\n"
    monkeypatch.setattr("sys.stdin", io.StringIO(lines))
    status = main(["chat", "--scene", "sorting-03", "--quiet", "--connect", stack[0]])
    out, err = capsys.readouterr()
    assert "robot: Sorry, 'the green one [2J" in out, out
    assert_inert(out)
    assert_inert(err)
    assert status in (0, 1, 2)


@pytest.mark.parametrize("command", [["ground", "--scene", "sorting-01"],
                                     ["ground", "--scene", "sorting-01", "--json"]])
def test_ground_shows_the_instructions_words_inert(command, capsys):
    status = main([*command, f"Pick up the {HOSTILE} cube"])
    out, err = capsys.readouterr()
    assert status in (0, 2)
    assert_inert(out)
    assert_inert(err)
