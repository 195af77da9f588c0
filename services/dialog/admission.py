"""What one client can cost everyone else: which new sessions the dialog takes on now, how often
a session may speak, and when an abandoned one is let go. Pure: the adapter (``service.py``)
asks and carries out the answers.

Every command line shares the ``cli`` credential, and a sample's sender is what the sender
wrote (``common.runner.sender_of``: the project's clients write their Zenoh session's id), so
the sender serves to share the work out fairly, never to decide who may do what:

- at most ``starting`` sessions, in all, at work on their first instruction (not yet asking,
  done or running), and at most ``starting_per_sender`` of one sender's; a new session beyond
  either is turned away as busy (the client tries again a moment later), never queued behind a
  flood;
- at most ``open_sessions`` sessions not finished; an open one that hears nothing for
  ``idle_s`` is let go (stored as ``abandoned``);
- a session's utterances and one sender's new sessions each at most a burst, then a steady rate
  (token buckets); what is over is dropped (counted and logged, once a second at most);
- a session turned away is told "busy" (and tries again) up to a burst per sender, then at a
  steady rate: a flood's hundreds are not answered, since every answer costs the router and
  every listener as much as the question did.

A flood of instructions with fresh session ids from one client so costs the others at most the
work of that client's few starting sessions. One that writes a fresh sender into every sample
escapes the per-sender shares, not the totals (README, trust on one machine).
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass


@dataclass(frozen=True)
class AdmissionLimits:
    starting: int = 16
    starting_per_sender: int = 2
    open_sessions: int = 256
    idle_s: float = 900.0
    new_sessions_burst: int = 20          # per sender
    new_sessions_per_s: float = 2.0
    utterances_burst: int = 10            # per session
    utterances_per_s: float = 2.0
    retry_after_s: float = 0.5            # what a busy answer tells the client to wait
    busy_answers_burst: int = 8           # per sender: past these, a flood is not answered
    busy_answers_per_s: float = 2.0


class TokenBucket:
    """``burst`` at once, then ``rate`` a second."""

    def __init__(self, burst: int, rate: float, now: float):
        self.burst, self.rate = burst, rate
        self.tokens, self.at = float(burst), now

    def take(self, now: float) -> bool:
        self.tokens = min(self.burst, self.tokens + (now - self.at) * self.rate)
        self.at = now
        if self.tokens >= 1.0:
            self.tokens -= 1.0
            return True
        return False


class Admission:
    """The dialog's bookkeeping of who may start and speak now."""

    MAX_SENDERS = 4_096  # senders remembered (their buckets), the least recent dropped first

    def __init__(self, limits: AdmissionLimits = AdmissionLimits()):
        self.limits = limits
        self.starting: dict[str, str] = {}       # session id -> its sender, until it first waits
        self.last_heard: dict[str, float] = {}   # open session id -> when it last had news
        self._senders: OrderedDict[str, TokenBucket] = OrderedDict()
        self._utterances: dict[str, TokenBucket] = {}
        self._busy_answers: OrderedDict[str, TokenBucket] = OrderedDict()
        self.turned_away = 0
        self.dropped = 0

    def new_session(self, sender: str | None, open_sessions: int, now: float) -> str | None:
        """Why a new session from ``sender`` is turned away now (None: take it on)."""
        who = sender or "?"
        limits = self.limits
        if len(self.starting) >= limits.starting:
            return f"{len(self.starting)} sessions are starting"
        if sum(1 for s in self.starting.values() if s == who) >= limits.starting_per_sender:
            return f"{limits.starting_per_sender} of this sender's sessions are starting"
        if open_sessions >= limits.open_sessions:
            return f"{open_sessions} sessions are open"
        bucket = self._senders.pop(who, None) or TokenBucket(
            limits.new_sessions_burst, limits.new_sessions_per_s, now)
        self._senders[who] = bucket  # (the most recent last)
        while len(self._senders) > self.MAX_SENDERS:
            self._senders.popitem(last=False)
        if not bucket.take(now):
            return "this sender starts sessions faster than its rate"
        return None

    def may_answer_busy(self, sender: str | None, now: float) -> bool:
        """Whether a session turned away is told so: a sender's first few (so that a client
        that started one too many tries again), not a flood's hundreds (each answer costs the
        router and every listener as much as the question did)."""
        who = sender or "?"
        bucket = self._busy_answers.pop(who, None) or TokenBucket(
            self.limits.busy_answers_burst, self.limits.busy_answers_per_s, now)
        self._busy_answers[who] = bucket
        while len(self._busy_answers) > self.MAX_SENDERS:
            self._busy_answers.popitem(last=False)
        return bucket.take(now)

    def started(self, session_id: str, sender: str | None, now: float) -> None:
        self.starting[session_id] = sender or "?"
        self.last_heard[session_id] = now

    def waiting(self, session_id: str) -> None:
        """The session asks, waits for the user, runs, or is done: it has started."""
        self.starting.pop(session_id, None)

    def heard(self, session_id: str, now: float) -> None:
        if session_id in self.last_heard:
            self.last_heard[session_id] = now

    def may_speak(self, session_id: str, now: float) -> bool:
        """Whether an utterance for an open session is within its rate."""
        bucket = self._utterances.get(session_id)
        if bucket is None:
            bucket = self._utterances[session_id] = TokenBucket(
                self.limits.utterances_burst, self.limits.utterances_per_s, now)
        if bucket.take(now):
            return True
        self.dropped += 1
        return False

    def idle(self, now: float) -> list[str]:
        """The open sessions that have heard nothing for ``idle_s``."""
        return [sid for sid, at in self.last_heard.items() if now - at > self.limits.idle_s]

    def forget(self, session_id: str) -> None:
        """The session is finished or let go."""
        self.starting.pop(session_id, None)
        self.last_heard.pop(session_id, None)
        self._utterances.pop(session_id, None)
