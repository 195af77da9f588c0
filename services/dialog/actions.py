"""What the dialog's loop (``loop.py``) asks its adapter to do, and the limits it keeps:
``Call`` a service, ``Speak``, ``Watch`` a run, ``Record`` in the session store."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

from common.messages import Clarification, SessionResult
from common.spec import Assumption

ServiceName = Literal["robot", "perception", "grounder", "synth"]
SayKind = Literal["prompt", "info", "error", "done"]


# --- actions ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class Call:
    """Send ``request`` on ``key`` (after ``delay_s``); answer with ``on_reply``/``on_error``,
    or ``on_no_reply`` when nothing came within ``timeout_s``."""

    id: int
    service: ServiceName
    key: str
    request: Any
    timeout_s: float
    delay_s: float = 0.0


@dataclass(frozen=True)
class Speak:
    """Say ``text`` (the adapter adds the WAV and the sequence number). A ``prompt`` asks
    which object a phrase means when ``clarification`` is set, a yes/no question about
    ``assumption`` otherwise."""

    kind: SayKind
    text: str
    assumption: Assumption | None = None
    result: SessionResult | None = None
    clarification: Clarification | None = None


@dataclass(frozen=True)
class Watch:
    """Route RobotStatus of ``run_id`` to ``on_status``; ``on_watch_timeout`` past the limit."""

    run_id: str
    timeout_s: float


@dataclass(frozen=True)
class Record:
    """Something to write to the session store now.

    Kinds: ``started`` {instruction, scene}; ``line`` {speaker, text}; ``spec`` {text, reason};
    ``verdict`` {verdict, stage, seconds}; ``assumption`` {formula, literals, question,
    answer}; ``clarification`` {index, question, phrase, reason, candidates, answer, chosen}
    (written again, same index, when it is answered or its choice is known);
    ``controller`` {controller}; ``state`` {state}; ``result`` {result}.
    """

    kind: Literal["started", "line", "spec", "verdict", "assumption", "clarification",
                  "controller", "state", "result"]
    data: dict = field(default_factory=dict)


Action = Call | Speak | Watch | Record


@dataclass(frozen=True)
class Limits:
    """Time limits of every call (seconds) and the retry policy."""

    scene_s: float = 30.0
    world_s: float = 5.0
    ground_s: float = 30.0
    synth_s: float = 60.0            # SynthRequest.time_limit_s; the call waits 10 s longer
    execute_s: float = 30.0          # for the ExecuteReply
    run_s: float = 300.0             # ExecuteRequest.time_limit_s, in simulated time
    # A run is lost when the robot sends no status for this long (it sends one every controller
    # step; its time limit is simulated time, which a loaded machine makes slower than wall's).
    status_gap_s: float = 60.0
    retry_first_s: float = 0.25
    retry_max_s: float = 4.0
    outage_s: float = 300.0          # give up on a service that stays unreachable this long
    # A service that answers "not ready yet" (perception before its first frame of a scene) is
    # retried this long before the user hears of it; one that does not answer at all, at once.
    not_ready_s: float = 2.0
    world_polls: int = 20            # times to re-read a world that is not the loaded scene yet
    world_poll_s: float = 0.1
    max_replans: int = 2             # new plans when the world changed before a run started
    max_questions: int = 10
    max_clarifications: int = 16     # which-questions in one session (the result keeps 64)
    # Answers to one phrase's which-question that fit none of its candidates and are asked
    # about again; one more and the robot says it cannot tell which object is meant.
    max_misfits: int = 2


@dataclass
class Outage:
    service: ServiceName
    since: float
    attempts: int = 0
    announced: bool = False

