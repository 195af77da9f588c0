"""Stopping a run in progress (``Utterance.stop``): the dialog's part, apart for its size.

A stop comes from the session's own client (its token, as any utterance). With a run going
(the session starting or following it, on the cell its conversation holds) the dialog asks that
cell's robot ``StopRequest(run_id, lease)`` on ``specrepair/robot/<cell>/v2/stop`` (the lease the
cell is under for the conversation: ``robot_line.py``); the robot ends that
run at its next tick and its last RobotStatus, ``stopped``, ends the session in the loop
(``Session._on_run_end``: "Stopped. ...", ``SessionResult.stopped``). The conversation keeps the
robot and goes on from the world as the run left it. With no run going the person hears
"Nothing is running." and nothing changes (a stop counts against the session's rate of
utterances; one for a session the dialog does not have is dropped); a stop the robot refuses
(a run that ended meanwhile) is told with its reason. ``Stopping`` is a part of ``service.Dialog`` (its
sessions, ``_owner``, ``_say``, its request pool and its events), on the one worker thread.
"""

from __future__ import annotations

import logging
import time

from common import keys
from common.client import NoReply, RemoteError
from common.messages import StopRequest, Utterance
from services.dialog import events as ev, prompts
from services.dialog.actions import Speak
from services.dialog.loop import Session
from services.dialog.ownership import may_speak

log = logging.getLogger("services.dialog.service")

STOP_TIMEOUT_S = 10.0
# A stop while the run is being started may reach the robot before its ExecuteRequest (another
# request thread sends that): asked again this often, this long, until the run is there.
START_RETRY_S, START_WAIT_S = 0.1, 3.0
RUNNING = ("starting_execution", "executing")


def run_to_stop(session: Session | None) -> str | None:
    """The run id the session has going now (asked to start, or running); None: none."""
    if session is None or session.state not in RUNNING:
        return None
    return session.execution.run_id


class Stopping:
    """The stop part of ``service.Dialog``."""

    def _stop_run(self, message: Utterance) -> None:
        """A stop from the session's client: its run asked to stop, or "Nothing is running."."""
        session_id = message.session_id
        found, owner = self._owner(session_id)
        if found and not may_speak(owner, message.token):
            self._refusals.add(f"a stop for session {session_id} without its token")
            return
        session = self.sessions.get(session_id)
        if session is None:  # nothing of it here (never begun, or long gone): nothing to say
            log.info("a stop for session %s, which the dialog does not have", session_id)
            return
        if not self.admission.may_speak(session_id, self.clock()):
            self._refusals.add(f"a stop for session {session_id} over its rate")
            return
        run_id = run_to_stop(session)
        cell = self.cell_of_session(session_id) if run_id is not None else None
        if run_id is None or cell is None:
            self._say(session_id, Speak("info", prompts.NOTHING_RUNNING),
                      awaiting_reply=session.awaiting_reply)  # as it did before the stop
            return
        log.info("session %s: stopping run %s on cell %s", session_id, run_id, cell)
        self._pool.submit(self._ask_stop, session_id, run_id, cell,
                          starting=session.state == "starting_execution")

    def _ask_stop(self, session_id: str, run_id: str, cell: str, *,
                  starting: bool = False) -> None:
        """The StopRequest to the cell's robot (on the request pool); a refusal, or no
        answer, goes back to the worker as an event. ``starting``: the run was being started
        (its ExecuteRequest maybe not at the robot yet): a refusal is asked again for a moment."""
        given_up = time.monotonic() + START_WAIT_S
        try:
            if self.request is None:
                raise NoReply("the dialog is not connected to the bus yet")
            while True:
                reply = self.request(keys.at(keys.STOP, cell), StopRequest(
                    run_id=run_id, lease=self._lease_name(cell)), STOP_TIMEOUT_S)
                if reply.accepted or not starting or time.monotonic() > given_up:
                    break
                time.sleep(START_RETRY_S)
            why = None if reply.accepted else reply.reason
        except NoReply:
            why = "the robot did not answer"
        except RemoteError as exc:
            why = exc.error.message
        except Exception as exc:  # a reply that does not decode, a closed session
            why = f"{type(exc).__name__}: {exc}"
        if why is not None:
            self._events.put(ev.StopRefused(session_id, run_id, why))

    def _stop_refused(self, session_id: str, run_id: str, why: str) -> None:
        """The robot did not stop the run: the person hears why, while the run is still the
        session's (one that ended meanwhile has said how it ended)."""
        log.info("session %s: the robot did not stop run %s: %s", session_id, run_id, why)
        if run_to_stop(self.sessions.get(session_id)) == run_id:
            self._say(session_id, Speak("error", prompts.sentence(
                f"I could not stop the robot: {prompts.tidy(why)}")))
