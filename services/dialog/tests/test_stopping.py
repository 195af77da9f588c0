"""A stop from the page or ``Conversation.stop()`` with no run going: only the session's own
token is heard, "Nothing is running." changes nothing, a flood of stops is held to the session's
rate, and a stop for a session the dialog does not have says nothing. (A stop during a run, on a
real robot: tests/test_end_to_end.py.)"""

from __future__ import annotations

from common.conversation import new_session_token
from common.messages import Utterance
from services.dialog.tests.test_ownership import NOT_STARTED, Harness
from tests.waiting import wait_for


def stop(harness: Harness, session_id: str, token: str | None) -> None:
    harness.dialog.utterance(Utterance(session_id=session_id, token=token, stop=True))
    harness.dialog.step(timeout=0.5)


def test_a_stop_with_nothing_running_is_answered_to_its_owner_only_and_changes_nothing():
    harness = Harness(None)
    owner = new_session_token()
    harness.hear("s-1", "yes", owner)
    wait_for(lambda: harness.texts("s-1") == [NOT_STARTED], what="the first answer")
    stop(harness, "s-1", new_session_token())   # another's token: dropped, counted
    stop(harness, "s-unknown", owner)           # a session the dialog does not have
    stop(harness, "s-1", owner)
    wait_for(lambda: len(harness.texts("s-1")) == 2, what="the answer to the stop")
    said = [s for s in harness.said if s.session_id == "s-1"][-1]
    assert said.text == "Nothing is running." and said.kind == "info"
    assert said.awaiting_reply   # it still waits for an instruction, as before the stop
    assert harness.texts("s-unknown") == [] and harness.dialog.refused == 1
    assert harness.dialog.sessions["s-1"].state == "new"


def test_a_flood_of_stops_is_held_to_the_sessions_rate():
    harness = Harness(None)
    owner = new_session_token()
    harness.hear("s-2", "yes", owner)
    wait_for(lambda: harness.texts("s-2") == [NOT_STARTED], what="the first answer")
    burst = harness.dialog.admission.limits.utterances_burst
    for _ in range(burst + 20):
        stop(harness, "s-2", owner)
    wait_for(lambda: harness.dialog.refused >= 20, what="the stops over the rate refused")
    answered = harness.texts("s-2").count("Nothing is running.")
    assert answered < burst + 5, answered   # (the bucket refills a little meanwhile)


def test_a_stop_sent_while_the_run_starts_is_asked_again_until_the_robot_has_the_run():
    from common.messages import StopReply

    harness = Harness(None)
    asked = []

    def robot(key, request, timeout):  # the run reaches the robot with the third stop
        asked.append((key, request.run_id))
        return StopReply(accepted=len(asked) >= 3, run_id=request.run_id,
                         reason="run 's-3-1' is not running (no run is going)")
    harness.dialog.request = robot
    harness.dialog._lease_name = lambda cell: None
    harness.dialog._ask_stop("s-3", "s-3-1", "c1", starting=True)
    assert asked == [("specrepair/robot/c1/v2/stop", "s-3-1")] * 3
    assert harness.dialog._events.empty()   # accepted: nothing to tell
    asked.clear()
    harness.dialog._ask_stop("s-3", "s-3-1", "c1")   # a run going: one refusal is its answer
    assert len(asked) == 1
    refused = harness.dialog._events.get_nowait()
    assert "no run is going" in refused.why
