"""What the dialog's adapter (``service.py``) handles on its one worker thread, as types: what
came from the bus (an utterance, what the recognizer heard in one, a robot status, a service's
token coming or going, an utterance too long to take) and what its own requests and timers
brought back (a reply, an error reply, no reply, a retry due, a run's watch expired, a stop
the robot refused)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from common.messages import ErrorReply, RobotStatus, Utterance
from services.dialog.actions import Call
from services.dialog.hypotheses import Spoken


@dataclass(frozen=True)
class UtteranceIn:
    message: Utterance
    sender: str | None = None   # (common.runner.sender_of: for fair shares only)


@dataclass(frozen=True)
class Heard:
    """The text a recording was heard as, and what else the recognizer heard."""

    message: Utterance
    text: str
    spoken: Spoken = Spoken()


@dataclass(frozen=True)
class TooLong:
    """An utterance whose text is over the limit: whose it is (``service._Addressed``)."""

    addressed: Any


@dataclass(frozen=True)
class StatusIn:
    status: RobotStatus


@dataclass(frozen=True)
class Presence:
    service: str
    alive: bool


@dataclass(frozen=True)
class RetryDue:
    """A call scheduled for later is due."""

    session_id: str
    call: Call


@dataclass(frozen=True)
class Replied:
    session_id: str
    call_id: int
    reply: Any


@dataclass(frozen=True)
class Failed:
    """An error reply to a call."""

    session_id: str
    call_id: int
    error: ErrorReply


@dataclass(frozen=True)
class NoReply:
    session_id: str
    call_id: int


@dataclass(frozen=True)
class WatchExpired:
    session_id: str
    run_id: str


@dataclass(frozen=True)
class StopRefused:
    """The robot did not stop the session's run (``stopping.py``): why."""

    session_id: str
    run_id: str
    why: str


@dataclass(frozen=True)
class Sweep:
    """Time to let go of the sessions that have heard nothing for long (``admission``)."""


@dataclass(frozen=True)
class LeaseDue:
    """Time to look at the robot's lease: an idle holder warned or let go (``lease.py``)."""


Event = (UtteranceIn | Heard | TooLong | StatusIn | Presence | RetryDue | Replied | Failed
         | NoReply | WatchExpired | StopRefused | Sweep | LeaseDue)
