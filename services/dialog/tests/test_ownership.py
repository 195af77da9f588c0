"""Sessions are their own: the dialog takes an utterance for a session only with the token of
the utterance that started it, also after a restart (the store keeps the token's hash only)."""

from __future__ import annotations

import sqlite3

from common.messages import Say, Utterance
from common.conversation import new_session_token
from services.dialog.ownership import may_speak, token_digest
from services.dialog.service import Dialog
from services.dialog.store import SessionStore
from tests.waiting import wait_for

NOT_STARTED = "There is no question to answer yet: tell me what to do first."


def test_a_token_is_kept_as_its_hash_and_compared_whole():
    token = new_session_token()
    digest = token_digest(token)
    assert len(digest) == 64 and token not in digest
    assert may_speak(digest, token)
    assert not may_speak(digest, None)
    assert not may_speak(digest, token[:-1])
    assert not may_speak(digest, new_session_token())
    assert may_speak(None, None) and may_speak(None, token)  # started without one: open


class Harness:
    """A Dialog without a bus: utterances in, what it says out."""

    def __init__(self, store: SessionStore | None):
        self.said: list[Say] = []
        self.dialog = Dialog(None, self.said.append, store=store)

    def hear(self, session_id: str, text: str, token: str | None) -> None:
        self.dialog.utterance(Utterance(session_id=session_id, text=text, token=token))
        self.dialog.step(timeout=0.5)

    def texts(self, session_id: str) -> list[str]:
        return [s.text for s in self.said if s.session_id == session_id]


def test_only_the_client_that_started_a_session_speaks_in_it(tmp_path):
    store = SessionStore(tmp_path / "s.sqlite")
    owner, intruder = new_session_token(), new_session_token()
    first = Harness(store)
    first.hear("s-1", "yes", owner)
    wait_for(lambda: first.texts("s-1") == [NOT_STARTED], what="the answer to the owner")
    first.hear("s-1", "no", intruder)
    first.hear("s-1", "no", None)
    first.hear("s-1", "yes", owner)  # handled after both: once it is answered, they were not
    wait_for(lambda: len(first.texts("s-1")) == 2, what="the second answer to the owner")
    assert first.dialog.refused == 2
    assert [line["text"] for line in store.session("s-1")["transcript"]
            if line["speaker"] == "user"] == ["yes", "yes"]
    with sqlite3.connect(tmp_path / "s.sqlite") as db:
        (stored,) = db.execute("SELECT token_hash FROM sessions WHERE id = 's-1'").fetchone()
    assert stored == token_digest(owner)

    # After a restart the session is over, and only its owner is told so.
    second = Harness(store)
    second.hear("s-1", "yes", intruder)
    second.hear("s-1", "yes", owner)
    wait_for(lambda: second.texts("s-1"), what="the answer to the owner after a restart")
    assert len(second.texts("s-1")) == 1 and "over or was lost" in second.texts("s-1")[0]
    assert second.dialog.refused == 1


def test_a_session_started_without_a_token_stays_open_as_before():
    harness = Harness(None)
    harness.hear("old-client", "yes", None)
    harness.hear("old-client", "yes", new_session_token())
    wait_for(lambda: len(harness.texts("old-client")) == 2, what="both answers")
    assert harness.dialog.refused == 0


def test_an_utterance_too_long_to_take_is_answered_to_its_sessions_owner_only():
    import msgspec

    harness = Harness(None)
    owner, intruder = new_session_token(), new_session_token()
    too_long = "put the red cube in the left bin " * 400

    def raw(session_id: str, token: str | None) -> bytes:  # what the runner could not decode
        return msgspec.msgpack.encode({"session_id": session_id, "text": too_long,
                                       "token": token})
    harness.hear("s-2", "yes", owner)
    wait_for(lambda: harness.texts("s-2") == [NOT_STARTED], what="the first answer")
    harness.dialog.bad_utterance(raw("s-2", intruder))
    harness.dialog.bad_utterance(raw("s-2", owner))
    harness.dialog.bad_utterance(raw("s-new", None))  # nobody's yet: answered, not claimed
    harness.dialog.bad_utterance(b"\xff\x00 junk")
    for _ in range(3):
        harness.dialog.step(timeout=0.2)
    sentence = "That's too long for me: please say it in fewer than 10,000 characters."
    wait_for(lambda: len(harness.texts("s-2")) == 2 and harness.texts("s-new"),
             what="the two answers")
    assert harness.texts("s-2") == [NOT_STARTED, sentence]
    assert harness.texts("s-new") == [sentence]
    assert all(s.awaiting_reply for s in harness.said if s.text == sentence)
    harness.hear("s-new", "yes", owner)  # the session is still free to start
    wait_for(lambda: len(harness.texts("s-new")) == 2, what="the new session's answer")
    assert harness.dialog.refused == 0
