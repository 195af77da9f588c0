"""A dialog session's state, grouped by what it is about: the options the session started with,
what the robot has seen, the plan (instruction, grounding, spec, assumptions, controller), the
questions asked (yes/no, which-one, did-you-say), and the execution of the plan. ``loop.py``
changes them; nothing else does."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from common.messages import (Choice, Clarification, ClarificationRecord, GroundReply,
                             PromptRecord, RobotStatus, SceneRequest, WorldState)
from common.propositions import initial_state_formula
from common.scenes import Scene
from common.spec import Assumption, Conjunct, Spec
from common.strategy import Controller, StrategyExcerpt

INIT_STATE_SOURCE = "perceived initial state"
Stage = Literal["plain", "init", "repair"]
Span = tuple[int, int]  # a phrase's tokens: start, end


@dataclass
class Options:
    """What the utterance that started the session asked for."""

    configured: bool = False  # set by the first instruction (or look); later ones do not
    scene_name: str | None = None
    scene_request: SceneRequest | None = None
    execute: bool = True
    record_video: bool = False
    ask_again: bool = True
    keep_world: bool = False  # go on in the world as the last run left it


@dataclass
class Seen:
    """The scene loaded and the world perceived."""

    loaded_scene: Scene | None = None
    scene_epoch: int = 0
    world: WorldState | None = None
    polls: int = 0  # world reads that did not show the scene just loaded yet
    looking: Literal["first", "again"] | None = None  # about to say what the robot sees

    def scene(self) -> Scene | None:
        return self.world.world if self.world is not None else self.loaded_scene


@dataclass
class Plan:
    """The instruction and what was made of it."""

    instruction: str = ""
    problems: list[str] = field(default_factory=list)
    grounded: GroundReply | None = None
    spec: Spec | None = None
    init_state: dict[str, bool] | None = None
    stage: Stage = "plain"
    verdict: str | None = None
    controller: Controller | None = None
    accepted: list[Assumption] = field(default_factory=list)
    refused: list[Assumption] = field(default_factory=list)
    candidates: list[Assumption] = field(default_factory=list)
    last_core: list[Conjunct] = field(default_factory=list)
    counter: StrategyExcerpt | None = None  # what the last candidates were mined from
    replanning: bool = False  # the world changed before a run: plan again from it

    def start(self, instruction: str) -> None:
        """A new instruction starts afresh: no assumptions or new plan of an old one."""
        self.instruction = instruction
        self.accepted, self.refused, self.candidates = [], [], []
        self.replanning = False

    def final_spec(self) -> Spec | None:
        """The spec as it stands, with the perceived initial state once it has been used."""
        if self.spec is None:
            return None
        if self.init_state and self.stage != "plain":
            return self.spec.with_conjuncts([Conjunct(
                section="env_init", formula=initial_state_formula(self.init_state),
                source=INIT_STATE_SOURCE)])
        return self.spec

    def implies_refused(self, candidate: Assumption) -> bool:
        """Whether ``candidate`` asks for more than one the user refused: []<>(a & b) implies
        []<>a, so after "no" to the weaker one the stronger one cannot hold either."""
        literals = candidate.literals.items()
        return any(r.literals.items() <= literals for r in self.refused)

    def perceived_init(self, world: WorldState | None) -> dict[str, bool] | None:
        """The perceived values of the spec's inputs: its initial state."""
        inputs = {v.name for v in self.spec.inputs}
        sensors = world.sensors if world is not None else {}
        return {k: v for k, v in sensors.items() if k in inputs} or None

    def references(self) -> dict[str, str]:
        return dict(self.grounded.references) if self.grounded is not None else {}


@dataclass
class Questions:
    """What the robot asked and was answered."""

    # Yes/no questions about assumptions: every one asked, the one pending (with its text), and
    # whether its answer so far was unclear.
    prompts: list[PromptRecord] = field(default_factory=list)
    question: tuple[Assumption, str] | None = None
    unclear: int = 0
    # Which-questions: the answers so far (sent with every grounding), the question asked now,
    # every question's record with its phrase and reason, the first record of this
    # instruction, and per phrase its first reason and how many answers fitted none of its
    # candidates.
    choices: list[Choice] = field(default_factory=list)
    which: Clarification | None = None
    clarifications: list[ClarificationRecord] = field(default_factory=list)
    asked: list[tuple[Span, str]] = field(default_factory=list)
    asked_from: int = 0
    first_reason: dict[Span, str] = field(default_factory=dict)
    misfits: dict[Span, int] = field(default_factory=dict)
    # A spoken instruction's hypotheses, best first, while it is decided which one was said
    # (None once it is, and for typed text): the groundings of those tried so far (in the same
    # order) and the readings to confirm ("Did you say ...?", ``hypotheses.weigh`` decides).
    hypotheses: list[str] | None = None
    agree: bool = False   # the best is taken only when the next means the same
    read_back: bool = False   # and what is taken is confirmed first (heard in noise)
    replies: list[GroundReply] = field(default_factory=list)
    to_confirm: list[tuple[str, GroundReply]] = field(default_factory=list)
    # The readings the person said were not what they said, kept while they say it again
    # (until a reading is taken): not asked about again.
    refused: list[tuple] = field(default_factory=list)
    # "I don't know what 'zorp' means here. Should I put ...?": what a yes grounds instead.
    proposal: str = ""

    def start(self, hypotheses: list[str] | None, agree: bool = False,
              read_back: bool = False) -> None:
        """A new instruction: no answers to which-questions yet, its own hypotheses."""
        self.hypotheses, self.replies, self.to_confirm = hypotheses, [], []
        self.agree, self.read_back = agree, read_back
        self.choices, self.first_reason, self.misfits = [], {}, {}
        self.asked_from = len(self.clarifications)


@dataclass
class Execution:
    """The runs of the plan on the robot."""

    runs: int = 0
    run_id: str | None = None
    early_status: RobotStatus | None = None  # a status that overtook the ExecuteReply
    last_status: float = 0.0  # when the run's last status came (the session's clock)
    executed: bool = False
    task_complete: bool = False
    final_world: Scene | None = None
    claimed_at: float = 0.0  # the sim time the robot said the run was done at

    def next_run(self, session_id: str) -> str:
        self.runs += 1
        self.run_id = f"{session_id}-{self.runs}"[-64:]
        self.early_status = None
        return self.run_id
