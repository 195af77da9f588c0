"""The interaction loop (paper, Fig. 1) as a pure state machine.

A ``Session`` takes events — what the user said, a service's reply, an error reply, a request
that got no answer, the robot's status — and returns the actions that follow: ``Call`` (a
request to send, after an optional delay), ``Speak`` (what the robot says), ``Watch`` (follow
the robot's status of a run until a deadline) and ``Record`` (what to write to the session
store). It has no threads, no bus and no files; the adapter (``service.py``) carries the actions
out and feeds the outcomes back.

The loop, for an instruction (and a scene, on the first utterance):

1. load the scene in the robot (SceneRequest) if one is given; read the world from perception;
2. ground the instruction against that world. When a phrase fits several objects the grounder
   sends clarifications instead of a grounding, and the robot asks about the first one before
   anything else: a ``prompt`` Speak that carries the Clarification ("Which blue cube do you
   mean: the one on my left or the one on my right?"). The answer ("the one on your left") is
   added to the session's choices and the instruction is grounded again with all of them, until
   the grounder has nothing left to ask; "never mind" (``answers.cancels``) ends the session,
   nothing done. A Say of kind ``prompt`` with ``clarification`` set is such a which-question;
   with ``assumption`` set, a yes/no question (step 4);
3. synthesize. Realizable: execute. Unsatisfiable: explain from the core's provenance, end.
   Unrealizable: synthesize again with the perceived sensor valuation as the env's initial
   state (paper, step 2); realizable now: execute without asking;
4. still unrealizable: ask about the first ranked candidate assumption. "Yes" adds it and
   re-synthesizes; "no" refuses it (it is never proposed again) and asks about the next one,
   re-synthesizing for fresh candidates when the list is used up; until realizable, or nothing
   is left to propose: then say that the task cannot be guaranteed, and why;
5. execute: ExecuteRequest with the controller, the bindings of the grounding's action symbols
   and the accepted assumptions as promises; follow RobotStatus to its end; say what happened;
   end with a ``done`` Speak carrying the SessionResult (a run is done only when perception's
   world shows it: ``done_check``). When the world changed before the run started
   (``stale_plan``), the instruction is grounded again in the world perceived now, with the
   same choices, and planned for again with the accepted assumptions.

A service that does not answer is retried with a growing delay, after saying once "I can't reach
the planner, trying again"; when it answers the session goes on where it was.

A conversation goes on: a session that ``continues`` one reads the world as the last run left it
and loads its scene only when the user says "start over" (``answers.resets``); a session may
open with a ``look``, saying what the robot sees before the instruction. The transitions are the
tables at the end: ``ON_WORDS`` (the user's words, by state) and ``ON_REPLY`` (a service's reply,
by key); the session's state is grouped in ``state.py`` (options, seen, plan, questions,
execution).
"""

from __future__ import annotations

import itertools
import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any, Literal

import msgspec

from common import keys
from common.messages import (Choice, Clarification, ClarificationRecord, ErrorReply,
                             ExecuteReply, ExecuteRequest, GroundReply, GroundRequest,
                             PromptRecord, RobotStatus, SceneReply, SceneRequest, SessionResult,
                             SynthReply, SynthRequest, TranscriptLine, WorldQuery, WorldState)
from common.scenes import Scene
from common.slugs_format import write_structuredslugs
from common.spec import Assumption
from common.strategy import excerpt
from services.dialog import answers, done_check, hypotheses, prompts
from services.dialog.actions import (Action, Call, Limits, Outage, Record, SayKind, ServiceName,
                                     Speak, Watch)
from services.dialog.captions import caption_lines
from services.dialog.readings import bindings, chosen_object, shows
from services.dialog.state import Execution, Options, Plan, Questions, Seen, Stage

log = logging.getLogger(__name__)

State = Literal["new", "loading_scene", "perceiving", "grounding", "confirming", "clarifying",
                "synthesizing", "asking", "starting_execution", "executing", "checking", "done"]

MAX_HYPOTHESES = 10  # of a spoken instruction, grounded in turn
TERMINAL = ("done", "failed", "violated", "timeout", "stale_plan", "stopped")


# --- the session -----------------------------------------------------------------------------

class Session:
    """One interaction: from an instruction to a controller executed (or a reason why not)."""

    def __init__(self, session_id: str, *, limits: Limits = Limits(),
                 clock: Callable[[], float] = time.monotonic):
        self.id = session_id
        self.limits = limits
        self.clock = clock
        self.state: State = "new"
        self.options, self.seen, self.plan = Options(), Seen(), Plan()
        self.questions, self.execution = Questions(), Execution()
        self.transcript: list[TranscriptLine] = []
        self.result: SessionResult | None = None
        self.pending: Call | None = None
        self._outage: Outage | None = None
        self._ids = itertools.count(1)
        # The last utterance's options (``_configure`` takes them from the one that starts the
        # session) and what else a recognizer heard.
        self._offered: tuple = (None, True, False, True, False)
        self._heard_also = hypotheses.Spoken()

    # --- events ------------------------------------------------------------------------

    @property
    def done(self) -> bool:
        return self.state == "done"

    @property
    def awaiting_reply(self) -> bool:
        """Whether the session waits for the user's words (an instruction or an answer)."""
        return self.state in ("new", "confirming", "asking", "clarifying")

    def on_utterance(self, text: str | None, *, scene: str | Scene | None = None,
                     execute: bool = True, record: bool = False, ask_again: bool = True,
                     continues: bool = False, look: bool = False, alternatives: Sequence[str] = (),
                     agree: bool = False, read_back: bool = False) -> list[Action]:
        """What the user said; what it does depends on the state (``ON_WORDS``). ``scene`` (a
        built-in name or a whole scene), the execution options, ``ask_again`` and ``continues``
        (go on in the world as it is; the scene only for "start over") count only when the
        utterance starts the session; ``look`` without text: say what the robot sees first.
        ``alternatives``: what else a recognizer heard, best first; an instruction is taken
        from the first of them all that grounds, confirmed when that is not the best one, the
        best two mean different things (``agree``: or the next does not ground) or ``read_back``."""
        self._offered = (scene, execute, record, ask_again, continues)
        self._heard_also = hypotheses.Spoken(tuple(alternatives), agree, read_back)
        text = " ".join((text or "").split())
        if not text:
            if look and self.state == "new":
                self._configure()
                return self._look()
            return self._info(prompts.nothing_heard(yes_or_no=self.state in ("asking",
                                                                            "confirming")))
        return self._line("user", text) + ON_WORDS.get(self.state, Session._busy)(self, text)

    def _on_instruction(self, text: str) -> list[Action]:
        # Starting over is for a conversation; one instruction only reads it as an instruction.
        asks_again = self.options.ask_again if self.options.configured else self._offered[3]
        if asks_again and answers.resets(text):
            self._configure()
            return self._reset()
        if answers.classify(text) != "unclear":
            return self._info(prompts.NOT_STARTED)
        self._configure()
        return self._start(text, self._heard_also)

    def _busy(self, text: str) -> list[Action]:
        if self.state in ("starting_execution", "executing"):
            return self._info(prompts.EXECUTING)
        if answers.classify(text) != "unclear":
            return self._info(prompts.NO_QUESTION_PENDING)
        return self._info(prompts.BUSY)

    def on_reply(self, call_id: int, reply: Any) -> list[Action]:
        """The answer to a call (stale ones are ignored)."""
        call = self._take(call_id)
        if call is None:
            return []
        return self._back(call.service) + ON_REPLY[call.key](self, reply)

    def on_error(self, call_id: int, error: ErrorReply) -> list[Action]:
        """A typed error reply to a call."""
        call = self._take(call_id)
        if call is None:
            return []
        if error.code == "unavailable":
            return self._retry(call, answered=True)
        actions = self._back(call.service)
        if error.code == "not_implemented":
            return actions + self._finish(prompts.not_implemented(call.service), kind="error")
        if call.key == keys.GROUND and error.code in ("bad_request", "refused"):
            return actions + self._not_understood([error.message])
        if call.key == keys.SCENE:
            return actions + self._finish(prompts.sentence(
                f"I can't load the scene {self.options.scene_name}: {prompts.tidy(error.message)}"),
                kind="error")
        if call.key == keys.EXECUTE and error.code == "refused":
            return actions + self._finish(prompts.cannot_execute(error.message), kind="error")
        if call.key == keys.SYNTHESIZE and error.code == "timeout":
            return actions + self._finish(prompts.sentence(
                f"The planner ran out of time: {prompts.tidy(error.message)}"), kind="error")
        return actions + self._finish(prompts.service_failed(call.service, error.message),
                                      kind="error")

    def on_no_reply(self, call_id: int) -> list[Action]:
        """Nobody answered the call within its time limit: the service is down or stuck."""
        call = self._take(call_id)
        if call is None:
            return []
        return self._retry(call)

    def on_status(self, status: RobotStatus) -> list[Action]:
        """Execution progress of this session's run."""
        if status.run_id != self.execution.run_id or self.state not in ("starting_execution", "executing"):
            return []
        self.execution.last_status = self.clock()
        if status.final_world is not None:
            self.execution.final_world = status.final_world
        if status.state not in TERMINAL:
            return []
        if self.state == "starting_execution":
            self.execution.early_status = status  # the status overtook the ExecuteReply
            return []
        return self._on_run_end(status)

    def on_lost(self, service: ServiceName, own: bool = False) -> list[Action]:
        """``service``'s liveliness token went away (its process died, or the bus did). The
        session ends when it was waiting for that service — a call to it, or the robot and
        the camera during a run, or ``own``: its cell's — for what it had asked is lost."""
        if self.done:
            return []
        waiting = self.pending is not None and self.pending.service == service
        running = (self.state in ("starting_execution", "executing")
                   and service in ("robot", "perception"))
        if not (waiting or running or own):
            return []
        return self._finish(prompts.lost(service), kind="error")

    def waits_for(self, call: Call) -> bool:
        """Whether ``call`` is the one the session waits for (not superseded by a retry)."""
        return not self.done and self.pending is not None and self.pending.id == call.id

    def on_watch_timeout(self, run_id: str) -> list[Action]:
        if run_id != self.execution.run_id or self.state != "executing":
            return []
        quiet = self.clock() - self.execution.last_status
        if quiet < self.limits.status_gap_s:  # it is still reporting: watch on
            return [Watch(run_id, self.limits.status_gap_s - quiet)]
        return self._finish(prompts.sentence(
            f"I lost track of the robot: it sent nothing about the run for "
            f"{self.limits.status_gap_s:g} s"), kind="error")

    # --- steps -------------------------------------------------------------------------

    def _configure(self) -> None:
        """The session's options, from the utterance that starts it (an instruction, a look)."""
        if self.options.configured:
            return
        self.options.configured = True
        scene, self.options.execute, self.options.record_video, self.options.ask_again, continues = self._offered
        self.options.scene_name = scene.name if isinstance(scene, Scene) else scene
        self.options.scene_request = (
            SceneRequest(op="load", scene=scene) if isinstance(scene, Scene)
            else SceneRequest(op="load", name=scene) if scene is not None else None)
        self.options.keep_world = continues

    def _start(self, text: str, spoken: hypotheses.Spoken) -> list[Action]:
        self.plan.start(text)
        self.questions.start(spoken.weighed(text, MAX_HYPOTHESES), spoken.agree, spoken.read_back)
        return [Record("started", {"instruction": text, "scene": self.options.scene_name})] \
            + self._load_or_perceive()

    def _load_or_perceive(self) -> list[Action]:
        """Load the scene, the first time, unless the session goes on in the world as it is;
        then (or else) read the world."""
        if self.options.scene_request is not None and self.seen.loaded_scene is None \
                and not self.options.keep_world:
            return self._set_state("loading_scene") + self._call(
                "robot", keys.SCENE, self.options.scene_request, self.limits.scene_s)
        return self._perceive()

    def _look(self, again: bool = False) -> list[Action]:
        """Say what the robot sees (the scene loaded first if it must be), then wait."""
        self.seen.looking = "again" if again else "first"
        return self._load_or_perceive()

    def _reset(self) -> list[Action]:
        """"Start over": the conversation's scene loaded again, and what the robot sees now."""
        if self.options.scene_request is None:
            return self._info(prompts.NO_SCENE_TO_RESET)
        self.seen.loaded_scene, self.options.keep_world = None, False
        return self._look(again=True)

    def _on_scene(self, reply: SceneReply) -> list[Action]:
        self.seen.loaded_scene = reply.scene
        self.seen.scene_epoch = reply.epoch
        return self._perceive()

    def _perceive(self) -> list[Action]:
        self.seen.polls = 0
        return self._set_state("perceiving") + self._world_call()

    def _world_call(self, delay: float = 0.0) -> list[Action]:
        return self._call("perception", keys.WORLD, WorldQuery(), self.limits.world_s, delay)

    def _on_world(self, reply: WorldState) -> list[Action]:
        if self.state == "checking":
            return self._on_done_world(reply)
        loaded = self.seen.loaded_scene
        if loaded is not None and not shows(reply, loaded, self.seen.scene_epoch) \
                and self.seen.polls < self.limits.world_polls:
            # Perception has not seen a frame of the scene just loaded yet.
            self.seen.polls += 1
            return self._world_call(self.limits.world_poll_s)
        self.seen.world = reply
        if self.seen.looking is not None:
            again, self.seen.looking = self.seen.looking == "again", None
            return self._set_state("new") + self._info(prompts.seen(reply.world, again=again))
        return self._ground()

    def _ground(self) -> list[Action]:
        """Ground the instruction in the world perceived, with every answer to a which-question
        so far."""
        request = GroundRequest(text=self.plan.instruction, world=self.seen.world.world,
                                choices=list(self.questions.choices))
        return self._set_state("grounding") + self._call("grounder", keys.GROUND, request,
                                                         self.limits.ground_s)

    def _on_ground(self, reply: GroundReply) -> list[Action]:
        if self.questions.hypotheses is not None:
            return self._weigh_hypothesis(reply)
        if reply.clarifications:
            return self._ask_which(reply.clarifications[0])
        actions = self._settle_choices(reply)
        if reply.nothing_to_do and not reply.scopes:
            self.execution.task_complete = True   # what was asked was only what not to do
            return actions + self._finish(reply.plan or prompts.NOTHING_TO_DO)
        if not reply.scopes and reply.proposal and reply.problems:
            self.questions.proposal = reply.proposal   # asked; a yes grounds it instead
            return actions + self._set_state("confirming") + self._say("prompt",
                                                                       reply.problems[0])
        if not reply.scopes or not reply.spec.conjuncts:
            return actions + self._not_understood(reply.problems)
        self.plan.grounded = reply
        self.plan.spec = reply.spec
        if reply.problems and not self.plan.replanning:
            # words it could not read, in an instruction it still understood: say so first
            actions = actions + self._info(prompts.partly_understood(reply.problems))
        if self.plan.replanning:  # the same instruction in the world as it is now
            self.plan.replanning = False
            inputs = {v.name for v in reply.spec.inputs}
            self.plan.accepted = [a for a in self.plan.accepted if set(a.literals) <= inputs]
            self.plan.spec = self.plan.spec.with_conjuncts([a.conjunct() for a in self.plan.accepted])
            self.plan.init_state = self.plan.perceived_init(self.seen.world)
            return actions + [self._spec_record("grounded again in the world perceived now")] \
                + self._synthesize("repair")
        self.plan.init_state = self.plan.perceived_init(self.seen.world)
        return actions + [self._spec_record("grounded")] + self._synthesize("plain")

    # --- which of a recognizer's hypotheses was said -------------------------------------

    def _weigh_hypothesis(self, reply: GroundReply) -> list[Action]:
        """The grounding of one hypothesis of a spoken instruction: the next step as
        ``hypotheses.weigh`` decides it (go on with the best one when it grounds and the next
        best means the same or does not ground; confirm a lower one that grounds when the best
        does not, or the best two when they differ; say what was heard when none grounds)."""
        spoken, replies = self.questions.hypotheses, self.questions.replies
        replies.append(reply)
        step = hypotheses.weigh(replies, len(spoken), self.questions.agree,
                                self.questions.read_back, self.questions.refused)
        if step.step == "ground":
            self.plan.instruction = spoken[step.index]
            return self._ground()
        if step.step == "take":
            return self._take_hypothesis(spoken[step.index], replies[step.index])
        if step.step == "confirm":
            self.questions.to_confirm = [(spoken[i], replies[i]) for i in step.confirm]
            return self._confirm_next()
        return self._not_heard()

    def _take_hypothesis(self, text: str, reply: GroundReply) -> list[Action]:
        self.questions.hypotheses, self.questions.to_confirm, self.questions.refused = None, [], []
        self.plan.instruction = text
        return self._on_ground(reply)

    def _confirm_next(self) -> list[Action]:
        if not self.questions.to_confirm:
            return self._not_heard()
        self.questions.unclear = 0
        return self._set_state("confirming") + self._say(
            "prompt", prompts.did_you_say(self.questions.to_confirm[0][0]))

    def _on_confirmation(self, text: str) -> list[Action]:
        if answers.cancels(text):
            return self._finish(prompts.CANCELLED, cancelled=True)
        if self.questions.proposal:   # "Should I ...?" of words it did not know
            proposal, self.questions.proposal = self.questions.proposal, ""
            if answers.classify(text) != "yes":
                return self._not_understood([prompts.NOT_THAT])
            self.plan.instruction = proposal
            return self._ground()
        answer = answers.classify(text)
        if answer == "unclear" and self.questions.unclear == 0:
            self.questions.unclear = 1
            return self._say("prompt", prompts.ask_again(prompts.did_you_say(
                self.questions.to_confirm[0][0])))
        if answer == "yes":
            return self._take_hypothesis(*self.questions.to_confirm[0])
        reading = hypotheses.reading(self.questions.to_confirm.pop(0)[1])
        if answer == "no":   # unclear twice moves on, but only a no refuses the reading
            self.questions.refused.append(reading)
        return self._confirm_next()

    def _not_heard(self) -> list[Action]:
        """None of the hypotheses grounds (or none was the one): say the best one and ask for
        the instruction again — or, with one instruction only, end as not understood."""
        heard = (self.questions.hypotheses or [self.plan.instruction])[0]
        first = self.questions.replies[0] if self.questions.replies else None
        self.questions.hypotheses, self.questions.to_confirm = None, []
        problems = list(first.problems) if first is not None and first.problems else []
        if not self.options.ask_again:
            return self._not_understood(problems or [prompts.heard_wrong(heard)])
        self.plan.instruction = ""
        return self._set_state("new") + self._info(prompts.heard_wrong(heard))

    # --- which object a phrase means -----------------------------------------------------

    def _ask_which(self, clarification: Clarification) -> list[Action]:
        """Ask which of the candidates the clarification's phrase means; give up (as on an
        instruction not understood) when its answers keep fitting none of them."""
        span = (clarification.span.start, clarification.span.end)
        first = self.questions.first_reason.setdefault(span, clarification.reason)
        if clarification.reason == "fits_none":
            self.questions.misfits[span] = self.questions.misfits.get(span, 0) + 1
        if (not clarification.candidates or self.questions.misfits.get(span, 0) > self.limits.max_misfits
                or len(self.questions.clarifications) >= self.limits.max_clarifications):
            return self._not_understood([prompts.unclear_phrase(clarification)])
        text = prompts.which_question(clarification, by_phrase=first == "no_referent")
        self.questions.which = clarification
        self.questions.clarifications.append(ClarificationRecord(
            text=text[:2000], phrase=clarification.span.words[:2000],
            candidates=[c.object for c in clarification.candidates]))
        self.questions.asked.append((span, clarification.reason))
        return (self._set_state("clarifying")
                + [self._clarification_record(len(self.questions.clarifications) - 1)]
                + self._say("prompt", text, clarification=clarification))

    def _on_which_answer(self, text: str) -> list[Action]:
        asked, self.questions.which = self.questions.which, None
        index = len(self.questions.clarifications) - 1
        self.questions.clarifications[index] = msgspec.structs.replace(self.questions.clarifications[index],
                                                             answer=text)
        actions: list[Action] = [self._clarification_record(index)]
        if answers.cancels(text):
            return actions + self._finish(prompts.CANCELLED, cancelled=True)
        self.questions.choices.append(Choice(start=asked.span.start, end=asked.span.end, answer=text,
                                   candidates=[c.object for c in asked.candidates]))
        return actions + self._ground()

    def _settle_choices(self, reply: GroundReply) -> list[Action]:
        """Once a grounding asks nothing more, the object each phrase's last answer chose: the
        candidate grounded at that phrase (``chosen``), recorded."""
        actions: list[Action] = []
        last = {span: k for k, (span, _) in enumerate(self.questions.asked) if k >= self.questions.asked_from}
        for span, index in last.items():
            record = self.questions.clarifications[index]
            if record.chosen is not None or not record.answer or answers.cancels(record.answer):
                continue
            chosen = chosen_object(reply, span, record.candidates)
            if chosen is not None:
                self.questions.clarifications[index] = msgspec.structs.replace(record, chosen=chosen)
                actions.append(self._clarification_record(index))
        return actions

    def _synthesize(self, stage: Stage) -> list[Action]:
        self.plan.stage = stage
        request = SynthRequest(
            spec=self.plan.spec, init_state=self.plan.init_state if stage != "plain" else None,
            want_strategy=True, want_counterstrategy=stage != "plain", mine=stage != "plain",
            rejected=[a.formula for a in self.plan.refused],
            time_limit_s=self.limits.synth_s)
        return self._set_state("synthesizing") + self._call(
            "synth", keys.SYNTHESIZE, request, self.limits.synth_s + 10.0)

    def _on_synth(self, reply: SynthReply) -> list[Action]:
        stage = self.plan.stage
        self.plan.verdict = reply.verdict
        actions: list[Action] = [Record("verdict", {"verdict": reply.verdict, "stage": stage,
                                                    "seconds": reply.seconds})]
        if reply.verdict == "realizable":
            if reply.controller is None:
                return actions + self._finish(prompts.service_failed(
                    "synth", "it found the task realizable but sent no controller"), kind="error")
            self.plan.controller = reply.controller
            actions.append(Record("controller", {"controller": msgspec.to_builtins(
                reply.controller)}))
            return actions + self._execute()
        if reply.verdict == "unsatisfiable":
            return actions + self._finish(
                prompts.explain_unsatisfiable(reply.core, self.plan.instruction), kind="error")
        if stage == "plain":
            if self.plan.init_state:
                actions.append(self._spec_record("initial state added"))
            return actions + self._synthesize("init")
        self.plan.last_core = list(reply.core) or self.plan.last_core
        self.plan.counter = excerpt(reply.counterstrategy) if reply.counterstrategy else None
        known = {a.formula for a in (*self.plan.accepted, *self.plan.refused)}
        self.plan.candidates = [c for c in reply.candidates
                           if c.formula not in known and not self.plan.implies_refused(c)]
        return actions + self._ask_next()

    def _ask_next(self) -> list[Action]:
        if not self.plan.candidates or len(self.questions.prompts) >= self.limits.max_questions:
            return self._refuse()
        candidate = self.plan.candidates.pop(0)
        text = prompts.question(candidate, self.seen.scene(), self.plan.references())
        self.questions.question, self.questions.unclear = (candidate, text), 0
        self.questions.prompts.append(PromptRecord(text=text, assumption=candidate,
                                         counterstrategy=self.plan.counter))
        return (self._set_state("asking")
                + [self._assumption_record(candidate, text, "pending")]
                + self._say("prompt", text, assumption=candidate))

    def _on_answer(self, text: str) -> list[Action]:
        candidate, asked = self.questions.question
        answer = answers.classify(text)
        actions: list[Action] = []
        if answer == "unclear":
            if self.questions.unclear == 0:
                self.questions.unclear = 1
                return self._say("prompt", prompts.ask_again(asked), assumption=candidate)
            actions += self._info(prompts.TAKEN_AS_NO)
            answer = "no"
        self.questions.question = None
        self.questions.prompts[-1] = msgspec.structs.replace(self.questions.prompts[-1], answer=answer)
        actions.append(self._assumption_record(candidate, asked, answer))
        if answer == "yes":
            self.plan.accepted.append(candidate)
            self.plan.spec = self.plan.spec.with_conjuncts([candidate.conjunct()])
            return actions + [self._spec_record(f"assumption accepted: {candidate.formula}")] \
                + self._synthesize("repair")
        self.plan.refused.append(candidate)
        self.plan.candidates = [c for c in self.plan.candidates if not self.plan.implies_refused(c)]
        if self.plan.candidates:
            return actions + self._ask_next()
        return actions + self._synthesize("repair")  # fresh candidates, without the refused

    def _refuse(self) -> list[Action]:
        scene, references = self.seen.scene(), self.plan.references()
        statements = [prompts.statement(a, scene, references) for a in self.plan.refused]
        goal = prompts.goal_words(self.plan.refused, self.plan.last_core, self.plan.instruction)
        return self._finish(prompts.refusal(self.plan.refused, statements, goal))

    def _execute(self) -> list[Action]:
        if not self.options.execute:
            return self._finish(prompts.guaranteed_not_executed())
        self.execution.next_run(self.id)
        request = ExecuteRequest(
            run_id=self.execution.run_id, controller=self.plan.controller,
            bindings=bindings(self.plan.grounded, self.plan.controller), promises=list(self.plan.accepted),
            time_limit_s=self.limits.run_s, record=self.options.record_video,
            captions=caption_lines(self.plan.instruction, self.questions.clarifications, self.questions.prompts))
        plan = self.plan.grounded.plan if self.plan.grounded is not None else ""
        return (self._info(prompts.starting(plan))
                + self._set_state("starting_execution")
                + self._call("robot", keys.EXECUTE, request, self.limits.execute_s))

    def _on_execute(self, reply: ExecuteReply) -> list[Action]:
        if not reply.accepted:
            return self._finish(prompts.cannot_execute(reply.reason), kind="error")
        self.execution.executed = True
        self.execution.last_status = self.clock()
        actions = self._set_state("executing") + [Watch(self.execution.run_id, self.limits.status_gap_s)]
        if self.execution.early_status is not None:
            return actions + self._on_run_end(self.execution.early_status)
        return actions

    def _on_run_end(self, status: RobotStatus) -> list[Action]:
        if status.final_world is not None:
            self.execution.final_world = status.final_world
        if status.state == "done":  # complete only if perception's world shows it (done_check)
            self.execution.claimed_at, self.seen.polls = status.sim_time, 0
            return self._set_state("checking") + self._world_call()
        if status.state == "stopped":  # by the person (``stopping.py``): the world as it is
            return self._finish(prompts.stopped(self.execution.final_world), stopped=True)
        if status.state == "stale_plan" and self.execution.runs <= self.limits.max_replans:
            self.plan.replanning = True  # ground again (same choices) in the world seen now
            return (self._info(prompts.replanning())
                    + self._set_state("perceiving") + self._world_call())
        return self._finish(prompts.failed(status.state, status.message), kind="error")

    def _on_done_world(self, reply: WorldState) -> list[Action]:
        if reply.sim_time < self.execution.claimed_at and self.seen.polls < self.limits.world_polls:
            self.seen.polls += 1
            return self._world_call(self.limits.world_poll_s)
        missing = done_check.unseen(bindings(self.plan.grounded, self.plan.controller), reply)
        self.execution.task_complete = not missing
        return (self._finish(done_check.not_seen(missing), kind="error") if missing
                else self._finish(prompts.finished(self.execution.final_world)))

    def _not_understood(self, problems: list[str]) -> list[Action]:
        if not self.options.ask_again:  # one instruction only: the session ends, saying why
            self.plan.problems = [p[:2000] for p in problems[:50]]
            return self._finish(prompts.not_understood(problems, ask_again=False), kind="error")
        self.plan.instruction = ""
        return self._set_state("new") + self._info(prompts.not_understood(problems))

    def _finish(self, text: str, *, kind: SayKind = "done", **ended: bool) -> list[Action]:
        """End the session: the last sentence, then ``done`` with the whole result (``ended``:
        ``cancelled`` or ``stopped`` True, how it ended)."""
        actions: list[Action] = []
        if kind != "done":
            actions += self._say(kind, text)
            text = "The session is over."
        actions += self._line("robot", text)
        self.result = SessionResult(
            session_id=self.id, transcript=list(self.transcript), prompts=list(self.questions.prompts),
            verdict=self.plan.verdict, spec=self.final_spec_text(), executed=self.execution.executed,
            task_complete=self.execution.task_complete, final_world=self.execution.final_world,
            controller=self.plan.controller, problems=list(self.plan.problems), run_id=self.execution.run_id,
            clarifications=list(self.questions.clarifications[:64]), scene=self.options.scene_name, **ended)
        self.pending = None
        return (actions + self._set_state("done") + [Record("result", {"result": self.result})]
                + [Speak("done", text, result=self.result)])

    # --- calls and outages -------------------------------------------------------------

    def _call(self, service: ServiceName, key: str, request: Any, timeout_s: float,
              delay_s: float = 0.0) -> list[Action]:
        self.pending = Call(next(self._ids), service, key, request, timeout_s, delay_s)
        return [self.pending]

    def _take(self, call_id: int) -> Call | None:
        call = self.pending
        if call is None or call.id != call_id or self.done:
            return None
        self.pending = None
        return call

    def _retry(self, call: Call, *, answered: bool = False) -> list[Action]:
        """Call again with backoff; ``answered``: the service replied that it is not ready."""
        now = self.clock()
        actions: list[Action] = []
        if self._outage is None or self._outage.service != call.service:
            self._outage = Outage(call.service, now)
        outage = self._outage
        if not outage.announced and (not answered or now - outage.since >= self.limits.not_ready_s):
            outage.announced = True
            actions += self._say("error", prompts.cant_reach(call.service, answered=answered))
        if now - outage.since > self.limits.outage_s:
            return actions + self._finish(prompts.gave_up(call.service, answered=answered), kind="error")
        delay = min(self.limits.retry_first_s * 2 ** min(outage.attempts, 16), self.limits.retry_max_s)
        outage.attempts += 1
        self.pending = replace(call, id=next(self._ids), delay_s=delay)
        return actions + [self.pending]

    def _back(self, service: ServiceName) -> list[Action]:
        if self._outage is None or self._outage.service != service:
            return []
        announced, self._outage = self._outage.announced, None
        return self._info(prompts.reached_again(service)) if announced else []

    # --- helpers -----------------------------------------------------------------------

    def _say(self, kind: SayKind, text: str, *, assumption: Assumption | None = None,
             clarification: Clarification | None = None) -> list[Action]:
        return self._line("robot", text) + [Speak(kind, text, assumption=assumption,
                                                  clarification=clarification)]

    def _info(self, text: str) -> list[Action]:
        return self._say("info", text)

    def _line(self, speaker: Literal["user", "robot"], text: str) -> list[Action]:
        self.transcript.append(TranscriptLine(speaker=speaker, text=text))
        return [Record("line", {"speaker": speaker, "text": text})]

    def _set_state(self, state: State) -> list[Action]:
        if state == self.state:
            return []
        self.state = state
        return [Record("state", {"state": state})]

    def _spec_record(self, reason: str) -> Record:
        return Record("spec", {"text": self.final_spec_text(), "reason": reason})

    def _assumption_record(self, a: Assumption, text: str, answer: str) -> Record:
        return Record("assumption", {"formula": a.formula, "literals": dict(a.literals),
                                     "question": text, "answer": answer})

    def _clarification_record(self, index: int) -> Record:
        record = self.questions.clarifications[index]
        return Record("clarification", {
            "index": index, "question": record.text, "phrase": record.phrase,
            "reason": self.questions.asked[index][1], "candidates": list(record.candidates),
            "answer": record.answer, "chosen": record.chosen})

    def final_spec_text(self) -> str:
        spec = self.plan.final_spec()
        return write_structuredslugs(spec) if spec is not None else ""


# What a service's reply does, by the key of the call (the one pending: stale ones are dropped).
ON_REPLY: dict[str, Callable[[Session, Any], list[Action]]] = {
    keys.SCENE: Session._on_scene,          # loading_scene -> perceiving
    keys.WORLD: Session._on_world,          # perceiving -> grounding (or new); checking -> done
    keys.GROUND: Session._on_ground,        # grounding -> clarifying | confirming | synthesizing
    keys.SYNTHESIZE: Session._on_synth,     # synthesizing -> asking | starting_execution | done
    keys.EXECUTE: Session._on_execute,      # starting_execution -> executing
}

# What the user's words do, by the state the session is in (any other state: ``_busy``).
ON_WORDS: dict[State, Callable[[Session, str], list[Action]]] = {
    "new": Session._on_instruction,         # -> loading_scene | perceiving (or a look again)
    "confirming": Session._on_confirmation,  # "did you say ...?" -> grounding | done
    "asking": Session._on_answer,            # yes/no -> synthesizing | asking
    "clarifying": Session._on_which_answer,  # which one -> grounding | done
    "done": lambda session, text: session._info(prompts.SESSION_OVER),
}
