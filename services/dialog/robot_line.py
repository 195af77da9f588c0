"""The dialog's adapter for the robot's lease (``lease.py``, pure): a session starts only once
its holder (its conversation, or itself) has the robot, else its utterance is parked and it is
told its place in line; what the lease says (served, places, an idle holder warned or let go)
carried out. ``RobotLine`` is a part of ``service.Dialog``, apart for its size: it uses the
Dialog's sessions, its ``_say``, ``_apply``, ``_record`` and its clock, on the one worker
thread."""

from __future__ import annotations

import copy
import dataclasses
import logging
import os
import secrets
import threading
import time

import msgspec

from common import keys
from common.messages import CellState, CellsReply, ExecuteRequest, LeaseRequest, SceneRequest, \
    Utterance
from services.dialog import prompts
from services.dialog.actions import Action, Call, Record, Speak
from services.dialog.hypotheses import Spoken
from services.dialog.lease import cell_order
from services.dialog.lease import Expired, Granted, InLine, Lease, LeaseLimits, Lost, Notice, \
    Warned
from services.dialog import events as ev
from services.dialog.loop import Session
from services.dialog.stopping import run_to_stop

log = logging.getLogger("services.dialog.service")

IDLE_ENV = "SPECREPAIR_DIALOG_IDLE_S"
MAX_WAITING = 256  # conversations in line for the robot


class RobotLine:
    """The lease's part of ``service.Dialog``."""

    def _init_line(self, limits: LeaseLimits) -> None:
        # The robots' leases (``lease.py``): a holder is a conversation (or a session alone);
        # a new session starts only once its holder has a robot, else its first utterance is
        # parked here and it is told its place in line.
        self.lease = Lease(limits)
        self._parked: dict[str, tuple[Utterance, str, tuple[str, ...]]] = {}  # holder -> first
        self._holder_of: dict[str, str] = {}     # session id -> its holder
        self._told_at: dict[str, str] = {}       # holder -> its latest session (told there)
        self._ending: set[str] = set()           # holders that ended during a run
        self._sender_of: dict[str, str] = {}     # holder -> the sender it came from
        self._sender_of_session: dict[str, str] = {}  # new session id -> its sender
        self.lease_refused = 0  # new conversations of a sender that holds or waits already
        self.cell_scene: dict[str, str] = {}     # cell -> the scene it has loaded (last seen)
        # What each cell's robot was told of its lease (``robot/<cell>/v2/lease``), kept in
        # step with the lease by one call at a time per cell; lease ids are this dialog's own.
        self._robot_lease: dict[str, str | None] = {}
        self._robot_lease_locks: dict[str, threading.Lock] = {}
        self._lease_prefix = secrets.token_hex(6)
        self._later(self._lease_tick_s(), ev.LeaseDue())

    def _needs_robot(self, session: Session | None, message: Utterance, text: str,
                     spoken: Spoken) -> bool:
        """Whether the words would have the session ask the robot or its camera (the loop
        is pure: tried on a copy of the session, or a new one, and the copy dropped)."""
        trial = copy.deepcopy(session) if session is not None else Session(
            message.session_id, limits=self.limits, clock=self.clock)
        return any(isinstance(a, Call) and a.service in ("robot", "perception")
                   for a in utter(trial, message, text, spoken))

    def _start_when_free(self, message: Utterance, text: str,
                         spoken: Spoken) -> None:
        """A session not holding the robot: it goes on once its holder has it, else it waits
        in line (its utterance parked)."""
        holder = self._holder(message)
        parked = self._parked.get(holder)
        sender = self._sender_of_session.pop(message.session_id, None)
        if sender is not None and self.lease.place(holder) == 0 and self._has_robot_or_place(
                sender):
            # one cell held and one place in line per sender: a flood of new conversations
            # from one client waits behind nobody but its own first one
            self.lease_refused += 1
            self.admission.forget(message.session_id)
            if self.admission.may_answer_busy(sender, self.clock()):
                self._say(message.session_id, Speak("error", prompts.ALREADY_HAVE))
            return
        if parked is not None and parked[0].session_id != message.session_id:
            self._reply(message.session_id, "error", prompts.sentence(
                "This conversation is already waiting for the robot in another session"))
            return
        if parked is None and len(self._parked) >= MAX_WAITING:
            self._reply(message.session_id, "error", prompts.sentence(
                f"The line for the robot is full ({MAX_WAITING} waiting); try again later"))
            return
        notices = self.lease.ask(holder, self.clock())
        if sender is not None:
            self._sender_of[holder] = sender
        if isinstance(notices[0], InLine) and parked is None:
            self._parked[holder] = (message, text, spoken)
            self._told_at[holder] = message.session_id
        if isinstance(notices[0], InLine):  # waiting in line is not starting (admission)
            self.admission.waiting(message.session_id)
        self._notify(notices)
        if isinstance(notices[0], Granted):
            self._start(message, text, spoken, fresh=notices[0].fresh)

    def _start(self, message: Utterance, text: str, spoken: Spoken, *,
               fresh: bool) -> None:
        """The session begins, its holder having the robot; ``fresh``: the robot's world is
        not the conversation's own (another had the robot since), so its scene is loaded."""
        holder = self._holder(message)
        session = self.sessions.get(message.session_id) or self._new_session(message.session_id)
        self._holder_of.setdefault(session.id, holder)
        self._told_at[holder] = session.id
        self._apply(session, utter(session, message, text, spoken, fresh=fresh))

    def _notify(self, notices: list[Notice]) -> None:
        """Carry out what the lease says: a session served, places told, an idle holder
        warned or let go."""
        if len(self._sender_of) > 2 * MAX_WAITING:  # keep those that hold or wait
            self._sender_of = {h: s for h, s in self._sender_of.items()
                               if self.lease.place(h) > 0}
        for notice in notices:
            told = self._told_at.get(notice.holder)
            match notice:
                case Granted(holder, fresh):
                    parked = self._parked.pop(holder, None)
                    if parked is not None:
                        self._say(parked[0].session_id, Speak("info", prompts.YOUR_TURN))
                        self._start(*parked, fresh=fresh)
                case InLine(holder, place) if told is not None:
                    self._say(told, Speak("info", prompts.in_line(
                        place, robots=len(self.lease.cells))), place=place)
                case Warned(holder, left_s) if told is not None:
                    self._say(told, Speak("info", prompts.idle_warning(left_s)))
                case Expired(holder, idle_s):
                    log.info("let the robot go from %s: nothing happened for %g s", holder,
                             idle_s)
                    self._let_go(holder, prompts.let_go(idle_s))
                case Lost(holder, cell):
                    # its session ends with one line; the holder waits for nothing (its next
                    # session asks again, for whichever cell is free then)
                    log.warning("lost the robot of cell %s, held by %s", cell, holder)
                    session = self.sessions.get(told or "")
                    if session is not None and not session.done:
                        self._apply(session, session.on_lost("robot", own=True))
                    self._told_at.pop(holder, None)
        self._revoke_leases()

    def _let_go(self, holder: str, why: str) -> None:
        """The holder does not have the robot any more: its open session is abandoned."""
        session_id = self._told_at.get(holder)
        session = self.sessions.get(session_id or "")
        if session_id is not None:
            self._say(session_id, Speak("error", why))
        if session is not None and not session.done:
            self._abandon(session)

    def _abandon(self, session: Session) -> None:
        """An open session given up: gone from the dialog, stored as abandoned."""
        del self.sessions[session.id]
        self._record(session.id, Record("state", {"state": "abandoned"}))
        self._scheduled.pop(session.id, None)

    def _end_conversation(self, message: Utterance) -> None:
        """The conversation is over (or called off while it waits): the robot is free. Its
        session still open is abandoned (an answer after the end would plan for a robot it no
        longer holds); one whose run is going has the run stopped first, and the robot goes
        on to the next once that run has ended (``_release_when_ended``)."""
        holder = message.conversation or message.session_id
        if not self._may_reply(message.session_id, message.token):
            return
        self._parked.pop(holder, None)
        for session in [s for sid, s in self.sessions.items()
                        if not s.done and self._holder_of.get(sid, sid) == holder]:
            run_id = run_to_stop(session)
            cell = self.cell_of_session(session.id)
            if run_id is not None and cell is not None:
                log.info("conversation %s ended during run %s: stopping it first", holder,
                         run_id)
                self._ending.add(holder)
                self._pool.submit(self._ask_stop, session.id, run_id, cell,
                                  starting=session.state == "starting_execution")
                return
            self._abandon(session)
        self._notify(self.lease.release(holder, self.clock()))
        self._told_at.pop(holder, None)

    def _release_when_ended(self, session: Session, holder: str) -> None:
        """A conversation that ended during its session's run lets the robot go once the
        session is over (the run stopped, or done)."""
        if holder in self._ending and session.done:
            self._ending.discard(holder)
            self._notify(self.lease.release(holder, self.clock()))
            self._told_at.pop(holder, None)

    def _has_robot_or_place(self, sender: str) -> bool:
        """Whether one of ``sender``'s holders has the robot or waits for it."""
        return any(who == sender and self.lease.place(holder) > 0
                   for holder, who in self._sender_of.items())

    def _holder(self, message: Utterance) -> str:
        """Who holds the robot for the utterance's session: its conversation, or itself."""
        return self._holder_of.get(message.session_id) or message.conversation \
            or message.session_id

    def _lease_tick_s(self) -> float:
        return min(1.0, self.lease.limits.idle_s / 8)

    def _holds_robot(self, session_id: str) -> bool:
        return self.lease.holds(self._holder_of.get(session_id, session_id))

    def cell_of_session(self, session_id: str) -> str | None:
        """The cell the session's holder has now (None: none)."""
        return self.lease.cell_of(self._holder_of.get(session_id, session_id))

    def _on_cell(self, service: str, cell: str, alive: bool) -> None:
        """A cell's robot or perception token came or went: the lease learns of its robot,
        and the session that holds the cell (only it) of either."""
        name = f"{service}/{cell}"
        if alive:
            self.lost.discard(name)
            if service == "robot":
                self._robot_lease.pop(cell, None)  # a robot (re)started is under no lease
                self._notify(self.lease.add_cell(cell, self.clock()))
                if cell not in self.cell_scene:
                    self._pool.submit(self._ask_scene, cell)
            for session_id, call in list(self._scheduled.items()):
                if call.service == service and self.cell_of_session(session_id) == cell:
                    self._send_scheduled(session_id, call.id)
            return
        self.lost.add(name)
        log.warning("the %s of cell %s went away", service, cell)
        if service == "robot":
            self._notify(self.lease.lose_cell(cell, self.clock()))
            return
        holder = self.lease.holder_of(cell)
        session = self.sessions.get(self._told_at.get(holder or "", ""))
        if session is not None and not session.done:
            self._apply(session, session.on_lost(service))

    def _lease_name(self, cell: str) -> str | None:
        """The lease id of the grant ``cell`` is under now (None: nobody holds it)."""
        grant = self.lease.grant_of(cell)
        return None if grant is None else f"{self._lease_prefix}-{grant}"

    def _with_lease(self, call: Call, cell: str) -> Call:
        """A robot call that changes the cell (a load, a reset, a run) names the lease its
        session's holder has the cell under."""
        request = call.request
        if isinstance(request, ExecuteRequest) or (isinstance(request, SceneRequest)
                                                   and request.op != "get"):
            request = msgspec.structs.replace(request, lease=self._lease_name(cell))
            return dataclasses.replace(call, request=request)
        return call

    def _tell_lease(self, cell: str) -> None:
        """Tell ``cell``'s robot the lease it is under now, unless it knows it already (on the
        request pool, one at a time per cell); NoReply or RemoteError as any call's."""
        with self._robot_lease_locks.setdefault(cell, threading.Lock()):
            lease = self._lease_name(cell)
            if self._robot_lease.get(cell) == lease:
                return
            self.request(keys.at(keys.LEASE, cell), LeaseRequest(lease=lease), 10.0)
            self._robot_lease[cell] = lease

    def _revoke_leases(self) -> None:
        """A robot whose cell nobody holds any more (or another holder does) is told so at
        once: a request of its former holder's is refused from then on."""
        for cell, told in list(self._robot_lease.items()):
            if told is not None and told != self._lease_name(cell) and cell in self.lease.cells:
                self._pool.submit(self._revoke_lease, cell)

    def _revoke_lease(self, cell: str) -> None:
        try:
            self._tell_lease(cell)
        except Exception as exc:  # (its next holder's first call tells it again)
            log.warning("could not tell cell %s's robot of its lease: %s", cell, exc)

    def _ask_scene(self, cell: str) -> None:
        """The scene a new cell has loaded, for ``cells`` (on the request pool; a robot still
        starting its simulation is asked again, for 30 s at most)."""
        for wait in (1, 2, 4, 8, 15):
            try:
                reply = self.request(keys.at(keys.SCENE, cell), SceneRequest(op="get"), 10.0)
            except Exception as exc:
                log.info("could not ask cell %s for its scene yet: %s", cell, exc)
                time.sleep(wait)
                continue
            self.cell_scene.setdefault(cell, reply.scene.name)
            return

    def cells(self) -> CellsReply:
        """Every cell the dialog knows: free, in use by a session, or lost; and its scene.
        (Read from any thread: copies of the worker's tables.)"""
        held = dict(self.lease.cells)
        told = dict(self._told_at)
        states = [CellState(cell=cell, state="free" if holder is None else "in_use",
                            session=None if holder is None else told.get(holder),
                            scene=self.cell_scene.get(cell))
                  for cell, holder in held.items()]
        states += [CellState(cell=cell, state="lost", scene=self.cell_scene.get(cell))
                   for cell in list(self.lease.lost)]
        return CellsReply(cells=sorted(states, key=lambda c: cell_order(c.cell)),
                          waiting=len(self.lease.line))


def utter(session: Session, message: Utterance, text: str, spoken: Spoken, *,
           fresh: bool = False) -> list[Action]:
    """The session's actions for the words; ``fresh``: the robot's world is not its
    conversation's any more, so the scene is loaded even by a session that continues."""
    return session.on_utterance(
        text, scene=message.world or message.scene, execute=message.execute,
        record=message.record, ask_again=message.ask_again,
        continues=message.continues and not fresh, look=message.look, alternatives=spoken.others,
        agree=spoken.agree, read_back=spoken.read_back)


def lease_limits() -> LeaseLimits:
    """``SPECREPAIR_DIALOG_IDLE_S``: how long a conversation that does nothing keeps the
    robot (default 300 s; it is warned 30 s before, or a tenth of a shorter time)."""
    raw = os.environ.get(IDLE_ENV, "").strip()
    if not raw:
        return LeaseLimits()
    try:
        idle = float(raw)
        return LeaseLimits(idle_s=idle, warn_s=min(30.0, idle / 10))
    except ValueError:
        raise ValueError(f"{IDLE_ENV}={raw!r}: expected seconds above 0") from None
