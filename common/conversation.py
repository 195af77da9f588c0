"""The conversation with the robot as a library: what every front end uses (``specrepair chat``
and ``session``, the web page), documented in ``docs/python-api.md``.

A ``Conversation`` is a client of the dialog service on a running stack (``connect``) or on a
stack of its own (``local``). Each instruction is a ``Session``: its events — what the robot
says (``Said``), what it asks (``Question``) and its end (``Finished``, with the
``SessionResult``, which names the controller and the run) — come in order, blocking
(``events``) or in an asyncio task (``aevents``); answers go back with ``Session.answer``.
Instructions in one conversation go on in the world the last run left; the conversation's
scene is loaded once, and again only when the user asks to start over ("start over", "reset
the table": the dialog knows the words).

Below the front ends too: the exit status a session ends with and its reason (``outcome``),
and its JSON document (``result_document``). This module imports only ``common``: it meets the
dialog on the bus (``specrepair/dialog/v1/utterance`` out, and the session's own
``specrepair/dialog/v2/session/<id>/say`` in), never in code.

Threads: Zenoh calls back on its own threads; those callbacks only hand each Say to the
session's inbox, a queue read by ``events``, or, once ``aevents`` runs, handed to the event
loop with ``loop.call_soon_threadsafe``.
"""

from __future__ import annotations

import asyncio
import contextlib
import queue
import secrets
import threading
import time
from collections.abc import AsyncIterator, Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import msgspec

from common import keys
from common.client import SENDER, BusClient
from common.config import client_config
from common.credentials import CLI
from common.messages import Clarification, Say, SessionResult, Utterance
from common.scenes import Scene, builtin_scene_names, load_scene
from common.spec import Assumption

__all__ = ["Conversation", "Session", "Said", "Waiting", "Question", "Finished", "Event",
           "SessionResult",
           "DialogUnavailable", "DialogLost", "NoAnswer", "Outcome", "outcome",
           "result_document", "DialogClient", "new_session_id", "new_session_token"]

DEFAULT_WAIT_S = 900.0  # the longest a session may take, by default
MAX_BUSY_RETRIES = 600  # a new session turned away as busy is sent again up to so many times


class DialogUnavailable(RuntimeError):
    """No dialog service is listening on the bus."""


class DialogLost(DialogUnavailable):
    """The dialog service (or the router between us) went away during the session."""


class NoAnswer(TimeoutError):
    """The robot said nothing more within the time given."""


# --- events ----------------------------------------------------------------------------------

@dataclass(frozen=True)
class Said:
    """Something the robot said that asks nothing (``info``, or an ``error`` it goes on
    after). ``awaiting_reply``: the robot now waits for the user's words (an instruction
    again: "tell me what to do first", "tell me again")."""

    text: str
    kind: Literal["info", "error"] = "info"
    awaiting_reply: bool = False
    wav: bytes | None = None
    heard: str | None = None


@dataclass(frozen=True)
class Question:
    """A question the robot waits to have answered: which object a phrase means (``which``,
    with its ``clarification``), or yes/no about an ``assumption`` (or about what it heard)."""

    text: str
    assumption: Assumption | None = None
    clarification: Clarification | None = None
    wav: bytes | None = None
    awaiting_reply: bool = True
    heard: str | None = None

    @property
    def which(self) -> bool:
        return self.clarification is not None


@dataclass(frozen=True)
class Finished:
    """The session's end: its last sentence and its whole result."""

    text: str
    result: SessionResult
    wav: bytes | None = None
    awaiting_reply: bool = False
    heard: str | None = None


@dataclass(frozen=True)
class Waiting(Said):
    """The robot is another's now: this session waits in line, ``place`` 2 being second (the
    one served now is first); told again when it changes, and the session goes on by itself
    when its turn comes (a ``Said``: a front end that knows no better shows its text)."""

    place: int = 2


Event = Said | Question | Finished


def event_of(say: Say) -> Event:
    """The typed event of one Say; DialogLost for a ``done`` without a result. ``heard``, on
    each kind: the words the robot heard in the recording this event is the first answer to
    (a front end shows them where it showed "(spoken)")."""
    if say.kind == "done":
        if say.result is None:
            raise DialogLost("the dialog ended the session without a result")
        return Finished(say.text, say.result, say.wav, heard=say.heard)
    if say.kind == "prompt":
        return Question(say.text, say.assumption, say.clarification, say.wav, heard=say.heard)
    if say.place is not None:
        return Waiting(say.text, "info", False, say.wav, say.heard, place=say.place)
    return Said(say.text, say.kind, say.awaiting_reply, say.wav, say.heard)


# --- one session on the bus ------------------------------------------------------------------

def new_session_id(prefix: str = "cli") -> str:
    """An unguessable session id (128 random bits after the prefix)."""
    return f"{prefix}-{secrets.token_urlsafe(16)}"


def new_session_token() -> str:
    """The secret that makes a session this client's (256 random bits)."""
    return secrets.token_urlsafe(32)


_LOST = object()  # in an inbox: the dialog's liveliness token went away


class _Inbox:
    """What the robot says in one session, handed over from Zenoh's threads: to a queue, or
    (once ``forward_to`` is called) to a function, such as a put onto an event loop."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._queue: queue.Queue = queue.Queue()
        self._forward: Callable[[Any], None] | None = None

    def put(self, item: Any) -> None:
        with self._lock:
            if self._forward is not None:
                self._forward(item)
            else:
                self._queue.put(item)

    def get(self, timeout: float) -> Any:
        return self._queue.get(timeout=timeout)

    def forward_to(self, forward: Callable[[Any], None] | None) -> None:
        """From now on hand every item to ``forward`` (those waiting first); None: queue them
        again."""
        with self._lock:
            while forward is not None:
                try:
                    forward(self._queue.get_nowait())
                except queue.Empty:
                    break
            self._forward = forward


class DialogClient:
    """One session's exchange over an open BusClient, untyped: utterances out, Says in, in
    order. Every utterance carries the session's token, which only the dialog receives: the
    dialog takes no utterance for this session from anybody without it. (``Session`` is the
    typed face of it.)"""

    def __init__(self, client: BusClient, session_id: str | None = None, *,
                 sender: str | None = None):
        self.client = client
        self.session_id = session_id or new_session_id()
        self.token = new_session_token()
        self.inbox = _Inbox()
        # only this session's: what others hear (their WAVs too) never comes here
        self._subscriber = client.subscribe(keys.session_say(self.session_id), self._on_say)
        self._probe = client.session.declare_publisher(keys.UTTERANCE)  # whether one listens
        # ``sender``: whom a front end speaks for (common.client.SENDER), for the dialog's
        # shares per sender: one robot or place in line each
        self._send = client.publisher(keys.UTTERANCE, sender=sender)
        self._last: Utterance | None = None   # sent again when the dialog was too busy for it
        self.busy_retries = 0
        # The dialog's token goes at once when its process dies or the router does.
        self._presence = client.watch_presence(self._on_presence)

    def _on_presence(self, service: str, alive: bool) -> None:
        if service == "dialog" and not alive:
            self.inbox.put(_LOST)

    def _on_say(self, say: Say) -> None:
        if say.session_id != self.session_id:
            return
        if say.retry_after_s is not None and self._last is not None \
                and self.busy_retries < MAX_BUSY_RETRIES:
            # turned away in a flood, nothing started: the same words again in a moment (on a
            # timer: a Zenoh callback must not wait)
            self.busy_retries += 1
            again = threading.Timer(say.retry_after_s, self._send, (self._last,))
            again.daemon = True
            again.start()
            return
        self.inbox.put(say)

    def close(self) -> None:
        for entity in (self._subscriber, self._probe, self._presence):
            with contextlib.suppress(Exception):
                entity.undeclare()

    def __enter__(self) -> "DialogClient":
        return self

    def __exit__(self, *exc: object) -> None:
        if self._last is not None:  # (it said something: the robot may be its)
            with contextlib.suppress(Exception):
                self.end()
        self.close()

    def end(self) -> None:
        """This session's client is done with it (``Utterance.ends``): the robot it holds — a
        session outside a conversation holds the robot itself, until it is done — goes to the
        next one in line, also while it still waits for it. Leaving the ``with`` block does
        it; sending it again, or for a session that holds nothing, does no harm. (A
        ``Conversation`` ends all of its sessions with ``Conversation.end``.)"""
        self._send(Utterance(session_id=self.session_id, token=self.token, ends=True))

    def wait_for_dialog(self, timeout: float = 10.0) -> None:
        """Until the dialog service subscribes to utterances; DialogUnavailable past timeout."""
        deadline = time.monotonic() + timeout
        while not self._probe.matching_status.matching:
            if time.monotonic() > deadline:
                raise DialogUnavailable(
                    "no dialog service is listening (start the stack with 'specrepair up', "
                    "or pass --local)")
            time.sleep(0.02)

    def stop(self) -> None:
        """Ask the dialog to stop this session's run in progress (``Utterance.stop``; not kept
        to be sent again as the last words are)."""
        self._send(Utterance(session_id=self.session_id, token=self.token, stop=True))

    def utter(self, text: str | None = None, *, audio_wav: bytes | None = None,
              **options: Any) -> None:
        self._last = Utterance(session_id=self.session_id, text=text, audio_wav=audio_wav,
                               token=self.token, **options)
        self._send(self._last)

    def next_say(self, timeout: float) -> Say:
        """The next thing the robot says in this session; queue.Empty past ``timeout``,
        DialogLost when the dialog or the router went away."""
        say = self.inbox.get(timeout=timeout)
        if say is _LOST:
            raise self.lost()
        return say

    def lost(self) -> DialogLost:
        """Why the dialog's token went: the router (when the link goes too, a moment after the
        tokens it carried) or the dialog itself."""
        deadline = time.monotonic() + 1.0
        while time.monotonic() < deadline:
            if not self.client.connected():
                return DialogLost("I lost the router: the bus stopped responding")
            time.sleep(0.05)
        return DialogLost("I lost the dialog: it stopped responding")


class Session:
    """One instruction's session: send it, read what the robot says and asks, answer, until
    it is ``Finished``; then ``result`` is its SessionResult."""

    def __init__(self, link: DialogClient, options: dict[str, Any] | None = None):
        self.link = link
        # The session's options go with every utterance: the dialog takes them from the one
        # that starts the session (its first instruction: a "yes" before it does not).
        self.options = dict(options or {})
        self.result: SessionResult | None = None
        # The cell (robot and camera) the session holds, as the dialog last said (None: none
        # yet): its live view is ``robot/<cell>/v2/view``.
        self.cell: str | None = None

    @property
    def id(self) -> str:
        return self.link.session_id

    def stop(self) -> None:
        """Stop the session's run while the arm moves: the robot leaves it where it is and the
        session ends ``Finished`` with ``result.stopped`` ("Stopped. ..."); with no run going
        the robot says "Nothing is running." and the session goes on as it was."""
        self.link.stop()

    def answer(self, text: str | None = None, *, audio_wav: bytes | None = None) -> None:
        """The user's words: the answer to a question, or (when the robot waits for one) an
        instruction; typed, or a WAV recording for the dialog to hear."""
        self.link.utter(text, audio_wav=audio_wav, **self.options)

    def next_event(self, timeout: float) -> Event:
        """The next event; NoAnswer past ``timeout`` seconds, DialogLost when the dialog or
        the router went away."""
        try:
            say = self.link.next_say(timeout=max(0.0, timeout))
        except queue.Empty:
            raise NoAnswer(f"the robot said nothing for {timeout:g} s") from None
        return self._seen(say)

    def events(self, within: float = DEFAULT_WAIT_S) -> Iterator[Event]:
        """Every event until ``Finished`` (the last one yielded); NoAnswer when the session
        has not ended within ``within`` seconds."""
        deadline = time.monotonic() + within
        while True:
            try:
                event = self.next_event(deadline - time.monotonic())
            except NoAnswer:
                raise NoAnswer(f"the session did not end within {within:g} s") from None
            yield event
            if isinstance(event, Finished):
                return

    async def aevents(self, within: float = DEFAULT_WAIT_S) -> AsyncIterator[Event]:
        """``events`` for an asyncio task: Zenoh's threads hand each Say to the running loop
        (``call_soon_threadsafe``); nothing here blocks the loop."""
        loop = asyncio.get_running_loop()
        arrived: asyncio.Queue = asyncio.Queue()
        self.link.inbox.forward_to(lambda item: loop.call_soon_threadsafe(arrived.put_nowait,
                                                                          item))
        deadline = loop.time() + within
        try:
            while True:
                try:
                    say = await asyncio.wait_for(arrived.get(), deadline - loop.time())
                except asyncio.TimeoutError:
                    raise NoAnswer(f"the session did not end within {within:g} s") from None
                if say is _LOST:
                    raise await loop.run_in_executor(None, self.link.lost)
                event = self._seen(say)
                yield event
                if isinstance(event, Finished):
                    return
        finally:
            self.link.inbox.forward_to(None)

    def run(self, answer: Callable[[Question], str], *, within: float = DEFAULT_WAIT_S,
            show: Callable[[Event], None] = lambda event: None) -> SessionResult:
        """Answer every question with ``answer(question)`` until the end; the result."""
        for event in self.events(within):
            show(event)
            if isinstance(event, Question):
                self.answer(answer(event))
        return self.result

    def _seen(self, say: Say) -> Event:
        event = event_of(say)
        self.cell = say.cell or self.cell
        if isinstance(event, Finished):
            self.result = event.result
        return event

    def close(self) -> None:
        self.link.close()

    def __enter__(self) -> "Session":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# --- a conversation --------------------------------------------------------------------------

SceneArgument = str | Path | Scene | None


def _scene_fields(scene: SceneArgument) -> dict[str, Any]:
    """The Utterance fields that name ``scene``: a built-in by name, anything else inline."""
    if scene is None:
        return {}
    if isinstance(scene, str) and scene in builtin_scene_names():
        return {"scene": scene}
    return {"world": scene if isinstance(scene, Scene) else load_scene(str(scene))}


class Conversation:
    """Instructions one after the other over one bus client, each a ``Session``, in one world:
    the first session loads ``scene`` (a built-in name, a scene file, or a Scene; None: the
    world the robot has); each later one starts from the world the last run left, and loads
    the scene again only when the user asks to start over."""

    def __init__(self, client: BusClient, *, scene: SceneArgument = None,
                 execute: bool = True, record: bool = False, ask_again: bool = True,
                 prefix: str = "cli", sender: str | None = None):
        self.client = client
        self._scene = _scene_fields(scene)  # SceneError (a ValueError) for a bad one
        # ``sender``: whom a front end over one client speaks for (a web page's tab: one robot
        # or place in line each); None: the client itself
        if sender is not None and not SENDER.match(sender):
            raise ValueError(f"bad sender {sender!r}: 1-64 of a-z, A-Z, 0-9, '-' and '_'")
        self.sender = sender
        self.execute, self.record, self.ask_again, self.prefix = execute, record, ask_again, prefix
        self.sessions = 0
        self.latest: Session | None = None  # the session opened last (``stop``)
        # The robot is this conversation's from its first session until ``end`` (or it does
        # nothing for the dialog's idle time): the id says which sessions are one conversation.
        self.id = new_session_id("conv")

    @classmethod
    @contextlib.contextmanager
    def connect(cls, endpoints: Sequence[str] | None = None, *, identity: str = CLI,
                **options: Any) -> Iterator["Conversation"]:
        """A conversation with the running stack (at ``endpoints``, else where the settings
        say: ``common.config``), as ``identity``. Unreachable when no router answers."""
        with BusClient(client_config(endpoints, identity=identity)) as client:
            talk = cls(client, **options)
            try:
                yield talk
            finally:
                talk.end()

    @classmethod
    @contextlib.contextmanager
    def local(cls, *, environ: dict[str, str] | None = None,
              progress: Callable[[str], None] = lambda line: None,
              **options: Any) -> Iterator["Conversation"]:
        """A conversation with a stack of its own, started for the duration
        (``common.stack.local_stack``). StackError when it cannot start."""
        from common.stack import local_stack

        with local_stack(environ=environ, progress=progress) as stack, stack.client() as client:
            talk = cls(client, **options)
            try:
                yield talk
            finally:
                talk.end()

    def __enter__(self) -> "Conversation":
        return self

    def __exit__(self, *exc: object) -> None:
        self.end()

    def end(self) -> None:
        """The conversation is over: the robot goes to the next one in line (also while this
        one still waits for it). Sending it again, or with nothing begun, does no harm."""
        if self.sessions == 0:
            return
        with contextlib.suppress(Exception):  # the bus gone: the idle time frees it
            self.client.publisher(keys.UTTERANCE, sender=self.sender)(Utterance(
                session_id=new_session_id(self.prefix), conversation=self.id, ends=True,
                token=new_session_token()))

    def _new(self, session_id: str | None, wait_s: float) -> Session:
        link = DialogClient(self.client, session_id or new_session_id(self.prefix),
                            sender=self.sender)
        try:
            link.wait_for_dialog(timeout=wait_s)
        except DialogUnavailable:
            link.close()
            raise
        self.latest = Session(link, self._options())
        return self.latest

    def stop(self) -> None:
        """Stop the run of the conversation's latest session while the arm moves
        (``Session.stop``); the next instruction goes on from the world as the run left it.
        Nothing begun: nothing sent."""
        if self.latest is not None:
            self.latest.stop()

    def _options(self) -> dict[str, Any]:
        """The first utterance's options: the first session loads the scene; a later one
        goes on in the world as it is (``continues``), the scene kept for starting over."""
        options = dict(self._scene, execute=self.execute, record=self.record,
                       ask_again=self.ask_again, continues=self.sessions > 0,
                       conversation=self.id)
        self.sessions += 1
        return options

    def open(self, *, session_id: str | None = None, wait_s: float = 10.0) -> Session:
        """A new session, the dialog listening, nothing said yet: its first ``answer`` is the
        instruction. DialogUnavailable when no dialog listens within ``wait_s``."""
        return self._new(session_id, wait_s)

    def instruct(self, text: str | None = None, *, audio_wav: bytes | None = None,
                 session_id: str | None = None, wait_s: float = 10.0) -> Session:
        """A new session with an instruction (typed, or a WAV recording); DialogUnavailable
        when no dialog listens within ``wait_s``."""
        session = self._new(session_id, wait_s)
        session.answer(text, audio_wav=audio_wav)
        return session

    def look(self, *, session_id: str | None = None, wait_s: float = 10.0) -> Session:
        """A new session that begins with the robot saying what it sees ("I see a red cube on
        my left, ..."), the scene loaded first if it must be, then waits for an instruction."""
        session = self._new(session_id, wait_s)
        session.link.utter(None, look=True, **session.options)
        return session


# --- what a session's end means ---------------------------------------------------------------

@dataclass(frozen=True)
class Outcome:
    """A session's exit status, as every command gives it, and the reason for a non-zero one."""

    status: int
    reason: str = ""


def outcome(result: SessionResult, *, execute: bool = True) -> Outcome:
    """0 when the task was done (without execution: when a plan was found); 2 when the robot
    could not understand or accept the instruction (not understood, called off, impossible as
    stated) or the person stopped the run; 1 when the system failed (a service lost or out of time, a run that did not
    finish the task, a session the dialog could not store: "not saved: ...")."""
    ended = _outcome(result, execute=execute)
    if result.not_saved:
        return Outcome(1, "; ".join(filter(None, [ended.reason,
                                                  f"not saved: {result.not_saved}"])))
    return ended


def _outcome(result: SessionResult, *, execute: bool) -> Outcome:
    last = next((t.text for t in reversed(result.transcript) if t.speaker == "robot"
                 and t.text != "The session is over."), "no reason given")
    if result.problems:
        return Outcome(2, f"the instruction was not understood: "
                          f"{'; '.join(' '.join(p.split()) for p in result.problems)}")
    if result.verdict is None and result.cancelled and result.clarifications:
        asked = result.clarifications[-1]
        return Outcome(2, f"called off when asked which one {asked.phrase!r} meant "
                          f"({asked.answer!r}); nothing was done")
    if result.verdict is None:
        return Outcome(1, f"the session failed: {last}")
    if result.stopped:
        return Outcome(2, "stopped by the person during the run; the task was not completed")
    if result.verdict != "realizable":
        return Outcome(2, f"the instruction cannot be carried out as it stands "
                          f"({result.verdict}): {last}")
    if not execute or result.task_complete:
        return Outcome(0)
    if not result.executed:
        return Outcome(1, f"the plan was not run: {last}")
    return Outcome(1, f"the task was not completed: {last}")


def result_document(result: SessionResult) -> dict:
    """A session's result as JSON (``specrepair session --json``, docs/cli.md)."""
    return {
        "session_id": result.session_id,
        "transcript": msgspec.to_builtins(result.transcript),
        "prompts": msgspec.to_builtins(result.prompts),
        "verdict": result.verdict,
        "spec": result.spec,
        "executed": result.executed,
        "task_complete": result.task_complete,
        "final_world": msgspec.to_builtins(result.final_world) if result.final_world else None,
        "cell": result.cell,
        "scene": result.scene,
        "problems": list(result.problems),
        "clarifications": msgspec.to_builtins(result.clarifications),
        "not_saved": result.not_saved,
        "stopped": result.stopped,
    }
