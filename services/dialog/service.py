"""The dialog service on the bus: the adapter that carries out the loop's actions.

Interface (docs/keys.md):

- subscribes ``specrepair/dialog/v1/utterance`` (Utterance) and ``specrepair/robot/<cell>/v2/status``
  (RobotStatus, routed to the session whose run it is);
- publishes each session's ``specrepair/dialog/v2/session/<id>/say`` (Say: text, the WAV of it, and at the end the
  SessionResult; a ``prompt`` carries its ``clarification`` when it asks which object a phrase
  means, its ``assumption`` when it is a yes/no question);
- requests ``specrepair/robot/<cell>/v2/scene``, ``specrepair/perception/<cell>/v2/world``,
  ``specrepair/grounder/v1/ground``, ``specrepair/synth/v1/synthesize`` and
  ``specrepair/robot/<cell>/v2/execute`` (and ``.../stop`` when the person stops a run:
  ``stopping.py``), each with a time limit, on the service's own Zenoh session, and tells a
  cell's robot on ``specrepair/robot/<cell>/v2/lease`` which conversation holds it;
- watches the services' liveliness tokens ``specrepair/alive/*``: a session waiting for a
  service that goes away (a call to it, or the robot and the camera during a run) is told at
  once ("I lost the robot: it stopped responding.") and ends; a call to a service that is away
  is not sent but retried with backoff, and sent as soon as its token is back.

Settings (environment): ``SPECREPAIR_DIALOG_SPEECH`` (default 1; 0 sends text without WAV),
``SPECREPAIR_DIALOG_STORE`` (the SQLite file; default ``<state dir>/sessions.sqlite``),
``SPECREPAIR_DIALOG_VOICE`` (``auto``: Piper when installed, else espeak-ng's ``en-us``; or
``piper`` or an espeak-ng voice name), ``VOSK_MODEL`` (speech in with Vosk instead of
pocketsphinx), ``SPECREPAIR_RECOGNIZER`` (``pocketsphinx``, the default, or ``whisper``). A
recording is heard as an answer (chosen among the answer phrases) while the session
waits for a yes/no answer, as the answer to a which-question (that grammar first) while it asks
which object was meant, and as an instruction otherwise; speech the recognizer rejects reaches the
session as nothing heard ("Sorry, I didn't catch that").

Sessions are their own (``services.dialog.ownership``): a session belongs to the token of the
utterance that started it, kept as a hash in memory and in the store; an utterance for it with
another token, or none, is dropped (logged at most once a second, counted in ``refused``).

Threads: the runner's subscriber threads only queue events (typed: ``events.py``); one worker
thread owns every ``Session`` and runs their events in order (``Dialog._handle``, one case per
event type); requests run in a small pool and come back as
events; a speaker thread turns each Say's text into speech and publishes it, in order.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import heapq
import itertools
import logging
import os
import queue
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from typing import Any

import msgspec
import zenoh

from common import keys
from common.client import NoReply, RemoteError, request_on
from common.messages import MAX_TEXT_CHARS, CellsReply, CellsRequest, ErrorReply, \
    ExecuteRequest, RobotStatus, Say, SceneReply, SessionId, Utterance
from common.runner import BadInputCounter, Service, service_main
from services.dialog import events as ev, prompts
from services.dialog.actions import Action, Call, Limits, Record, Speak, Watch
from services.dialog.hypotheses import Spoken
from services.dialog.admission import Admission, AdmissionLimits
from services.dialog.lease import LeaseLimits
from services.dialog.robot_line import RobotLine, lease_limits, utter
from services.dialog.stopping import Stopping
from services.dialog.loop import Session
from services.dialog.ownership import may_speak, token_digest
from services.dialog.store import SessionStore, StoreError
from services.dialog.workers import NOBODY, Workers

log = logging.getLogger(__name__)

SPEECH_ENV = "SPECREPAIR_DIALOG_SPEECH"
STORE_ENV = "SPECREPAIR_DIALOG_STORE"
MAX_SESSIONS = 1_000
REQUEST_WORKERS = 8
SWEEP_S = 30.0  # how often open sessions are looked at for ones abandoned (admission.idle_s)
CALLED = ("grounder", "synth", "perception", "robot")  # the services a session calls

Request = Callable[[str, Any, float], Any]


class Dialog(RobotLine, Stopping):
    """Every session of the service and the machinery that drives them; no Zenoh inside
    (``request`` and ``publish`` are given), so tests and the bench can run it directly."""

    def __init__(self, request: Request | None, publish: Callable[[Say], None], *,
                 store: SessionStore | None = None,
                 speak: Callable[[str], bytes] | None = None,
                 transcribe: Callable[[bytes, str], Any] | None = None,
                 limits: Limits = Limits(), clock: Callable[[], float] = time.monotonic,
                 admission: AdmissionLimits = AdmissionLimits(),
                 lease: LeaseLimits = LeaseLimits()):
        self.request, self.publish, self.store = request, publish, store
        self.speak, self.transcribe = speak, transcribe
        self.limits, self.clock = limits, clock
        self.sessions: OrderedDict[str, Session] = OrderedDict()
        self._events: queue.Queue = queue.Queue()
        self._timers: list[tuple[float, int, ev.Event]] = []
        self._timer_ids = itertools.count()
        self._runs: dict[str, str] = {}      # run id -> session id
        self._owners: dict[str, str | None] = {}  # session id -> hash of its token
        self._refusals = BadInputCounter(f"{keys.UTTERANCE} (not the session's token)")
        self._seq: dict[str, itertools.count] = {}
        self._heard: dict[str, str] = {}   # a recording heard, for the next Say to tell
        self._pool = concurrent.futures.ThreadPoolExecutor(REQUEST_WORKERS,
                                                           thread_name_prefix="dialog-call")
        # Speech in has a thread of its own: calls waiting on a slow service never delay it,
        # and the recognizer's one decoder is used by one thread.
        self._listener = concurrent.futures.ThreadPoolExecutor(1,
                                                               thread_name_prefix="dialog-listen")
        self._says: queue.Queue = queue.Queue()
        self._speaker: threading.Thread | None = None
        # Services whose liveliness token went away and has not come back: a call to one of
        # them is not sent (it could only time out) but retried as for no reply.
        self.lost: set[str] = set()
        self._scheduled: dict[str, Call] = {}  # session id -> its call waiting for a retry
        self._not_saved: dict[str, str] = {}   # session id -> why a record could not be stored
        self.admission = Admission(admission)
        self.workers = Workers()  # the grounder's and synth's live workers, queries in flight
        self._last_busy: dict[str, float] = {}  # sender -> when it was last told "busy"
        self._later(self._sweep_every(), ev.Sweep())
        self._init_line(lease)  # the robots' leases and their line (``robot_line.py``)

    # --- events in (any thread) -------------------------------------------------------

    def utterance(self, message: Utterance, sender: str | None = None) -> None:
        self._events.put(ev.UtteranceIn(message, sender))

    def status(self, message: RobotStatus) -> None:
        self._events.put(ev.StatusIn(message))

    def bad_utterance(self, payload: bytes) -> None:
        """An utterance that did not decode: when it still names a session and carries text
        too long to take, the robot says so in that session (to its owner only)."""
        try:
            addressed = _ADDRESSED.decode(payload)
        except (msgspec.DecodeError, msgspec.ValidationError):
            return
        if isinstance(addressed.text, str) and len(addressed.text) > MAX_TEXT_CHARS:
            self._events.put(ev.TooLong(addressed))

    def presence(self, service: str, alive: bool) -> None:
        """A service's liveliness token appeared (``alive``) or went away."""
        self._events.put(ev.Presence(service, alive))

    def worker_presence(self, service: str, worker: str | None, alive: bool) -> None:
        """One worker's token (of a service that runs as several) appeared or went away."""
        if service in keys.WORKERS:
            self.workers.seen(service, worker, alive)
        elif service in keys.CELL_SERVICES and worker is not None:  # a cell's robot or camera
            self._events.put(ev.Presence(f"{service}/{worker}", alive))

    # --- the worker ---------------------------------------------------------------------

    def run(self, stop: threading.Event) -> None:
        """Handle events until ``stop`` is set."""
        while not stop.is_set():
            self.step(timeout=0.1)
        self._pool.shutdown(wait=False, cancel_futures=True)
        self._listener.shutdown(wait=False, cancel_futures=True)
        if self._speaker is not None:
            self._says.put(None)

    def step(self, timeout: float = 0.1) -> None:
        """Handle the events and timers that are due (waiting at most ``timeout``)."""
        now = self.clock()
        while self._timers and self._timers[0][0] <= now:
            _, _, event = heapq.heappop(self._timers)
            self._handle(event)
        wait = timeout
        if self._timers:
            wait = max(0.0, min(timeout, self._timers[0][0] - now))
        try:
            event = self._events.get(timeout=wait)
        except queue.Empty:
            return
        self._handle(event)
        while True:  # drain what else is there without waiting
            try:
                event = self._events.get_nowait()
            except queue.Empty:
                return
            self._handle(event)

    def _handle(self, event: ev.Event) -> None:
        try:
            match event:
                case ev.UtteranceIn(message, sender):
                    self._on_utterance(message, sender)
                case ev.Sweep():
                    self._sweep()
                    self._later(self._sweep_every(), ev.Sweep())
                case ev.Heard(message, text, spoken):
                    self._on_heard(message, text, spoken)
                case ev.StatusIn(status):
                    self._to_session(self._runs.get(status.run_id, ""),
                                     lambda session: session.on_status(status))
                case ev.TooLong(addressed):
                    if self._may_reply(addressed.session_id, addressed.token):
                        self._reply(addressed.session_id, "error",
                                    prompts.too_long(MAX_TEXT_CHARS))
                case ev.Presence(service, alive):
                    self._on_presence(service, alive)
                case ev.RetryDue(session_id, call):
                    self._send_scheduled(session_id, call.id)
                case ev.Replied(session_id, call_id, reply):
                    self._to_session(session_id, lambda session: session.on_reply(call_id, reply))
                case ev.Failed(session_id, call_id, error):
                    self._to_session(session_id, lambda session: session.on_error(call_id, error))
                case ev.NoReply(session_id, call_id):
                    self._to_session(session_id, lambda session: session.on_no_reply(call_id))
                case ev.WatchExpired(session_id, run_id):
                    self._to_session(session_id,
                                     lambda session: session.on_watch_timeout(run_id))
                case ev.StopRefused(session_id, run_id, why):
                    self._stop_refused(session_id, run_id, why)
                case ev.LeaseDue():
                    self._notify(self.lease.tick(self.clock()))
                    self._later(self._lease_tick_s(), ev.LeaseDue())
        except Exception:  # one session's bug must not stop the others
            log.exception("dialog event %s failed", type(event).__name__)

    def _to_session(self, session_id: str, event: Callable[[Session], list[Action]]) -> None:
        """The actions of ``event`` for the session, carried out; none when it is gone."""
        session = self.sessions.get(session_id)
        if session is not None:
            self.admission.heard(session_id, self.clock())
            self._apply(session, event(session))

    def _on_presence(self, service: str, alive: bool) -> None:
        """Tell every open session that ``service`` went away or came back (a cell's robot or
        perception: the lease, and the session holding that cell)."""
        kind, _, instance = service.partition("/")
        if instance and kind in keys.CELL_SERVICES:
            self._on_cell(kind, instance, alive)
            return
        if service not in CALLED or service in keys.CELL_SERVICES:  # (cells: one by one)
            return
        if alive:  # what waits to be retried on it goes now
            self.lost.discard(service)
            for session_id, call in list(self._scheduled.items()):
                if call.service == service:
                    self._send_scheduled(session_id, call.id)
            return
        self.lost.add(service)
        log.warning("the %s went away", service)
        for session in list(self.sessions.values()):
            if not session.done:
                self._apply(session, session.on_lost(service))

    @property
    def refused(self) -> int:
        """Utterances dropped because they did not carry their session's token."""
        return self._refusals.total

    def _admit(self, message: Utterance) -> bool:
        """Whether the utterance may speak in its session; the first one of a new session
        makes the session its sender's."""
        session_id = message.session_id
        found, owner = self._owner(session_id)
        if not found:
            if len(self._owners) > 2 * MAX_SESSIONS:  # keep only the sessions still held
                self._owners = {k: v for k, v in self._owners.items() if k in self.sessions}
            self._owners[session_id] = token_digest(message.token)  # stored with it
            return True
        if may_speak(owner, message.token):
            return True
        self._refusals.add(f"an utterance for session {session_id} without its token")
        return False

    def _may_reply(self, session_id: str, token: str | None) -> bool:
        """Whether an answer outside the loop may go to ``session_id``: its owner's token, or
        a session nobody owns yet (which this does not claim)."""
        found, owner = self._owner(session_id)
        return not found or may_speak(owner, token)

    def _owner(self, session_id: str) -> tuple[bool, str | None]:
        """Whether the session has an owner yet, and the hash of its token (None: open)."""
        if session_id in self._owners:
            return True, self._owners[session_id]
        return self._stored_owner(session_id)

    def _stored_owner(self, session_id: str) -> tuple[bool, str | None]:
        if self.store is None:
            return False, None
        try:
            return self.store.owner(session_id)
        except Exception:
            log.exception("could not read the owner of session %s", session_id)
            return True, ""  # unknown: admit nobody rather than anybody

    def _on_utterance(self, message: Utterance, sender: str | None = None) -> None:
        if message.ends or message.stop:  # (a stop: ``stopping.py``)
            (self._stop_run if message.stop else self._end_conversation)(message)
            return
        now = self.clock()
        session = self.sessions.get(message.session_id)
        if session is None or session.done:
            if not self._take_on(message, sender, now):
                return
            self.admission.started(message.session_id, sender, now)
            if sender is not None:
                if len(self._sender_of_session) > MAX_SESSIONS:
                    self._sender_of_session.clear()
                self._sender_of_session[message.session_id] = sender
        elif not self.admission.may_speak(message.session_id, now):
            self._refusals.add(f"an utterance for session {message.session_id} over its rate")
            return
        if not self._admit(message):
            return
        if message.text is None and message.audio_wav is not None:
            if self.transcribe is None:
                self._reply(message.session_id, "error",
                            "I can't listen here: speech recognition is not available.")
                return
            # An answer to a yes/no question is chosen among the answer phrases, the answer
            # to a which-question heard with the grammar of such answers first, anything else
            # as an instruction.
            session = self.sessions.get(message.session_id)
            state = session.state if session is not None else ""
            expect = {"asking": "answer", "confirming": "answer",
                      "clarifying": "which"}.get(state, "instruction")
            self._listener.submit(self._transcribe, message, expect)
            return
        self._on_heard(message, message.text or "")

    def _transcribe(self, message: Utterance, expect: str) -> None:
        """``transcribe(wav, expect)`` on the listener thread; what was heard goes back as an
        event."""
        try:
            heard = self.transcribe(message.audio_wav, expect)
        except Exception as exc:
            log.warning("could not transcribe the audio of %s: %s", message.session_id, exc)
            heard = ""
        # A recognizer gives its text, or a hearing with the other hypotheses too (only an
        # instruction is decided among them; an answer is heard with its grammar first).
        text = heard if isinstance(heard, str) else heard.text
        spoken = Spoken() if isinstance(heard, str) or expect != "instruction" or not text \
            else Spoken(tuple(heard.nbest), bool(getattr(heard, "needs_agreement", False)),
                        bool(getattr(heard, "read_back", False)))
        self._events.put(ev.Heard(message, text, spoken))

    def _on_heard(self, message: Utterance, text: str, spoken: Spoken = Spoken()) -> None:
        if message.audio_wav:   # the next Say tells the person what was heard
            self._heard[message.session_id] = text
        session = self.sessions.get(message.session_id)
        if session is None:
            if self.store is not None and self._stored(message.session_id):
                self._reply(message.session_id, "error", prompts.sentence(
                    f"Session {message.session_id} is over or was lost when the dialog "
                    f"restarted; start a new session"))
                self.admission.forget(message.session_id)
                return
        if session is None or (not session.done and not self._holds_robot(session.id)):
            if self._needs_robot(session, message, text, spoken):
                self._start_when_free(message, text, spoken)
                return
            # words that start nothing ("yes" before any instruction): answered at once
            session = session or self._new_session(message.session_id)
            self._holder_of.setdefault(session.id, self._holder(message))
        self._apply(session, utter(session, message, text, spoken))

    def _take_on(self, message: Utterance, sender: str | None, now: float) -> bool:
        """Whether a new session is taken on now (``admission``); if not, its sender is told
        the dialog is busy (once a second at most), and nothing is started or stored."""
        open_sessions = sum(1 for s in self.sessions.values() if not s.done)
        why = self.admission.new_session(sender, open_sessions, now)
        if why is None:
            return True
        self.admission.turned_away += 1
        who = sender or "?"
        if now - self._last_busy.get(who, -1e9) >= 1.0:
            if len(self._last_busy) > 4_096:
                self._last_busy.clear()
            self._last_busy[who] = now
            log.warning("turned a new session away as busy (%d so far): %s",
                        self.admission.turned_away, why)
        if self.publish is not None and self.admission.may_answer_busy(sender, now):
            # (not spoken: a flood would keep the voice busy)
            self.publish(Say(session_id=message.session_id, kind="error", text=prompts.busy(),
                             retry_after_s=self.admission.limits.retry_after_s))
        return False

    def _sweep_every(self) -> float:
        return min(SWEEP_S, self.admission.limits.idle_s / 2)

    def _sweep(self) -> None:
        """Let go of the open sessions that have heard nothing for ``idle_s``."""
        for session_id in self.admission.idle(self.clock()):
            session = self.sessions.pop(session_id, None)
            self.admission.forget(session_id)
            if session is None or session.done:
                continue
            log.info("let go of session %s: nothing heard for %g s", session_id,
                     self.admission.limits.idle_s)
            self._record(session_id, Record("state", {"state": "abandoned"}))
            self._owners.pop(session_id, None)
            self._scheduled.pop(session_id, None)
            self._not_saved.pop(session_id, None)

    def _stored(self, session_id: str) -> bool:
        try:
            return self.store.session(session_id) is not None
        except Exception:
            return False

    def _new_session(self, session_id: str) -> Session:
        session = Session(session_id, limits=self.limits, clock=self.clock)
        self.sessions[session_id] = session
        if self.store is not None:
            try:
                self.store.set_owner(session_id, self._owners.get(session_id))
            except Exception:
                log.exception("could not store the owner of session %s", session_id)
        while len(self.sessions) > MAX_SESSIONS:
            oldest = next((k for k, s in self.sessions.items() if s.done), None)
            if oldest is None:
                break
            del self.sessions[oldest]
            self._holder_of.pop(oldest, None)
            self._owners.pop(oldest, None)  # the store still knows it
            self._not_saved.pop(oldest, None)
        return session

    # --- actions out --------------------------------------------------------------------

    def _apply(self, session: Session, actions: list[Action]) -> None:
        # The last thing said before the session waits for the user says so.
        last_speak = max((i for i, a in enumerate(actions) if isinstance(a, Speak)), default=-1)
        holder = self._holder_of.get(session.id, session.id)
        self.lease.touch(holder, self.clock())
        for action in actions:  # stored first, so that "done" can tell whether it all was
            if isinstance(action, Record):
                self._record(session.id, action)
        for index, action in enumerate(actions):
            if isinstance(action, Record):
                continue
            elif isinstance(action, Speak):
                if action.kind == "done":
                    self.admission.forget(session.id)
                elif index == last_speak and session.awaiting_reply:
                    self.admission.waiting(session.id)
                self._say(session.id, action, awaiting_reply=index == last_speak
                          and action.kind != "done" and session.awaiting_reply)
            elif isinstance(action, Call):
                if action.service == "robot" and not self._holds_robot(session.id):
                    log.error("session %s asked the robot without holding it: not sent",
                              session.id)  # (never: a session starts only once it holds it)
                    continue
                if isinstance(action.request, ExecuteRequest):
                    self._runs[action.request.run_id] = session.id
                    self.admission.waiting(session.id)  # (it runs: started)
                    # the recording is the session's: the robot serves it only with its token
                    owner = self._owner(session.id)[1]
                    action = dataclasses.replace(action, request=msgspec.structs.replace(
                        action.request, token_hash=owner or None))
                if action.delay_s > 0:
                    self._scheduled[session.id] = action
                    self._later(action.delay_s, ev.RetryDue(session.id, action))
                else:
                    self._send(session.id, action)
            elif isinstance(action, Watch):
                self._runs[action.run_id] = session.id
                self._later(action.timeout_s, ev.WatchExpired(session.id, action.run_id))
        if holder == session.id and (session.done or not session.options.configured):
            # a session alone that ended, or has not begun ("yes" before any instruction):
            # the robot is free now
            self._notify(self.lease.release(holder, self.clock()))
        self._release_when_ended(session, holder)

    def _later(self, delay: float, event: ev.Event) -> None:
        heapq.heappush(self._timers, (self.clock() + delay, next(self._timer_ids), event))

    def _send_scheduled(self, session_id: str, call_id: int) -> None:
        """Send the call scheduled for later, once: at its time or when its service is back;
        not when the session has moved on."""
        call = self._scheduled.get(session_id)
        if call is None or call.id != call_id:
            return
        del self._scheduled[session_id]
        session = self.sessions.get(session_id)
        if session is not None and session.waits_for(call):
            self._send(session_id, call)

    def _send(self, session_id: str, call: Call) -> None:
        """The call goes out on the pool; a cell's robot or perception is asked on the keys
        of the cell the session's conversation holds."""
        key, name = call.key, call.service
        if call.service in keys.CELL_SERVICES:
            cell = self.cell_of_session(session_id)
            if cell is None:
                log.error("session %s holds no cell: its %s call is not sent", session_id,
                          call.service)
                return
            key, name = keys.at(call.key, cell), f"{call.service}/{cell}"
            call = self._with_lease(call, cell) if call.service == "robot" else call
        self._pool.submit(self._do_call, session_id, call, key, name)

    def _do_call(self, session_id: str, call: Call, key: str, name: str) -> None:
        try:
            if self.request is None:
                raise NoReply("the dialog is not connected to the bus yet")
            if name in self.lost:
                raise NoReply(f"the {call.service} is not on the bus")
            if call.service in keys.WORKERS and self.workers.known(call.service):
                reply = self._spread(session_id, call)
            else:
                if call.service == "robot":  # (its lease first, unless it knows it already)
                    self._tell_lease(keys.instance_of(key))
                reply = self.request(key, call.request, call.timeout_s)
            if isinstance(reply, SceneReply) and keys.instance_of(key):
                self.cell_scene[keys.instance_of(key)] = reply.scene.name
        except NoReply:
            self._events.put(ev.NoReply(session_id, call.id))
        except RemoteError as exc:
            self._events.put(ev.Failed(session_id, call.id, exc.error))
        except Exception as exc:  # a reply that does not decode, a closed session
            log.warning("request on %s failed: %s", call.key, exc)
            self._events.put(ev.Failed(session_id, call.id, ErrorReply(
                code="internal", message=f"{type(exc).__name__}: {exc}"[:2000],
                service=call.service)))
        else:
            self._events.put(ev.Replied(session_id, call.id, reply))

    def _spread(self, session_id: str, call: Call) -> Any:
        """The call on one live worker of its service, least in flight first; once more on
        another when that one is lost mid-query (no reply, back before the time limit: its
        process or machine went away), saying so in the log."""
        tried: list[str | None] = []
        while True:
            worker = self.workers.pick(call.service, avoid=tried)
            if worker is NOBODY:
                raise NoReply(f"no {call.service} worker is on the bus")
            started = time.monotonic()
            self.workers.begin(call.service, worker)
            try:
                return self.request(keys.worker_key(call.service, worker), call.request,
                                    call.timeout_s)
            except NoReply:
                early = time.monotonic() - started < 0.9 * call.timeout_s
                if tried or not (early or not self.workers.alive(call.service, worker)):
                    raise
                tried.append(worker)
                others = [w for w in self.workers.live(call.service) if w not in tried]
                log.warning("the %s worker %s was lost mid-query of session %s; %s",
                            call.service, worker or "(without an id)", session_id,
                            f"asking {others[0] or 'the one without an id'} instead" if others
                            else "no other worker to ask")
            finally:
                self.workers.end(call.service, worker)

    def _record(self, session_id: str, record: Record) -> None:
        if self.store is None:
            return
        try:
            self.store.write(session_id, record.kind, record.data)
        except Exception as exc:
            log.exception("could not store a %s record of session %s", record.kind, session_id)
            self._not_saved.setdefault(session_id, " ".join(
                f"the session store {self.store.path} failed: {exc}".split())[:500])

    def _say(self, session_id: str, speak: Speak, *, awaiting_reply: bool = False,
             place: int | None = None) -> None:
        seq = next(self._seq.setdefault(session_id, itertools.count()))
        if self._speaker is None or not self._speaker.is_alive():
            self._speaker = threading.Thread(target=self._speak_loop, name="dialog-speaker",
                                             daemon=True)
            self._speaker.start()
        result = speak.result
        if result is not None and session_id in self._not_saved:
            result = msgspec.structs.replace(result, not_saved=self._not_saved.pop(session_id))
        if result is not None and result.cell is None:
            result = msgspec.structs.replace(result, cell=self.cell_of_session(session_id))
        self._says.put(Say(session_id=session_id, kind=speak.kind, text=speak.text, seq=seq,
                           assumption=speak.assumption, result=result,
                           clarification=speak.clarification, awaiting_reply=awaiting_reply,
                           place=place, cell=self.cell_of_session(session_id),
                           heard=self._heard.pop(session_id, None)))

    def _reply(self, session_id: str, kind: str, text: str) -> None:
        """Answer outside the session's loop (bad input): the user may speak again."""
        self._say(session_id, Speak(kind, text), awaiting_reply=True)

    def _speak_loop(self) -> None:
        while True:
            say = self._says.get()
            if say is None:
                return
            wav = None
            if self.speak is not None:
                try:
                    wav = self.speak(say.text)
                except Exception as exc:
                    log.warning("no speech for %r: %s", say.text[:60], exc)
            try:
                self.publish(say if wav is None else _with_wav(say, wav))
            except Exception:
                log.exception("could not publish a say of %s", say.session_id)


def _with_wav(say: Say, wav: bytes) -> Say:
    return msgspec.structs.replace(say, wav=wav)


class _Addressed(msgspec.Struct):
    """What an utterance too long to take still tells: whose it is and its text."""

    session_id: SessionId
    text: str | None = None
    token: str | None = None


_ADDRESSED = msgspec.msgpack.Decoder(_Addressed)


# --- the service -------------------------------------------------------------------------------

def _speech_enabled() -> bool:
    return os.environ.get(SPEECH_ENV, "1").strip().lower() not in ("0", "false", "no", "off")


def _open_store() -> SessionStore | None:
    try:
        return SessionStore(os.environ.get(STORE_ENV) or None)
    except StoreError as exc:
        log.error("%s; sessions will not be stored", exc)
        return None


def _speak(text: str) -> bytes:
    from services.dialog.speech_out import synthesize
    return synthesize(text)


def _transcribe(wav: bytes, expect: str = "instruction"):
    """The recognizer's Hearing: its text and its N best hypotheses."""
    from services.dialog.speech_in import recognizer
    hearing = recognizer().recognize(wav, expect)
    if hearing.rejected:
        log.info("rejected %r as %s", hearing.heard, hearing.reason)
    return hearing


def build(*, speech: bool | None = None, store: SessionStore | None = None,
          limits: Limits = Limits(), admission: AdmissionLimits = AdmissionLimits(),
          lease: LeaseLimits | None = None) -> Service:
    """The dialog Service, its Dialog the ``core``; ``store`` None opens the default store at
    start."""
    service = Service("dialog", description="specrepair dialog: the interaction loop, prompts, "
                                            "speech in and out")
    publish_say = service.publisher(keys.SESSION_SAY,
                                    route=lambda say: keys.session_say(say.session_id))
    speaking = _speech_enabled() if speech is None else speech
    dialog = Dialog(None, publish_say, store=store, speak=_speak if speaking else None,
                    transcribe=_transcribe, limits=limits, admission=admission,
                    lease=lease if lease is not None else lease_limits())

    @service.subscriber(keys.UTTERANCE, on_bad=lambda payload, _: dialog.bad_utterance(payload),
                        with_sender=True)
    def on_utterance(message: Utterance, sender: str | None) -> None:
        dialog.utterance(message, sender)

    @service.subscriber(keys.STATUS)  # every cell's
    def on_status(message: RobotStatus) -> None:
        dialog.status(message)

    @service.queryable(keys.CELLS)
    def on_cells(request: CellsRequest) -> CellsReply:
        return dialog.cells()

    @service.presence
    def on_presence(name: str, alive: bool) -> None:
        dialog.presence(name, alive)

    @service.instance_presence
    def on_worker(name: str, worker: str | None, alive: bool) -> None:
        dialog.worker_presence(name, worker, alive)

    @service.on_start
    def started(session: zenoh.Session) -> None:
        if dialog.store is None:
            dialog.store = _open_store()
        dialog.request = lambda key, message, timeout: request_on(session, key, message,
                                                                  timeout=timeout)

    @service.background
    def worker(stop: threading.Event) -> None:
        dialog.run(stop)

    service.core = dialog
    return service


main = service_main(build)
