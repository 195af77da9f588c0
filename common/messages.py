"""Every v1 message on the bus (docs/keys.md; described in docs/messages.md), as frozen keyword-only msgspec Structs.

Constraints live in the types (``Annotated[..., Meta(...)]``) so that decoding is validation:
a payload that decodes is trusted inside the service. A new field always gets a default; a
changed meaning gets a new type and a new key version.
"""

from __future__ import annotations

from typing import Annotated, Literal

import msgspec
from msgspec import Meta

from common.grounding import GroundingSet, Scope, Span
from common.scenes import ObjectId, Scene, Side, Task
from common.spec import Assumption, Conjunct, Name, Spec
from common.strategy import Controller, CounterStrategy, StrategyExcerpt

SessionId = Annotated[str, Meta(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")]
RunId = Annotated[str, Meta(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")]
SessionToken = Annotated[str, Meta(min_length=22, max_length=128, pattern=r"^[A-Za-z0-9_-]+$")]
TokenHash = Annotated[str, Meta(pattern=r"^[0-9a-f]{64}$")]
# A robot's lease: which conversation the dialog granted the cell to (a fresh id per grant).
LeaseId = Annotated[str, Meta(pattern=r"^[A-Za-z0-9_-]{8,64}$")]
# A file of a recording: a plain name (no path, no leading dot).
FileName = Annotated[str, Meta(min_length=1, max_length=128,
                               pattern=r"^[A-Za-z0-9_-][A-Za-z0-9_.-]*$")]
RECORDING_CHUNK_BYTES = 4 * 1024 * 1024
MAX_TEXT_CHARS = 10_000  # an instruction or answer; longer ones are answered "too long"
Text = Annotated[str, Meta(max_length=MAX_TEXT_CHARS)]
ShortText = Annotated[str, Meta(max_length=2_000)]
Seconds = Annotated[float, Meta(ge=0.0, le=1e7)]
TimeLimit = Annotated[float, Meta(gt=0.0, le=3_600.0)]
Wav = Annotated[bytes, Meta(max_length=20_000_000)]
Verdict = Literal["realizable", "unrealizable", "unsatisfiable"]
Valuation = Annotated[dict[Name, bool], Meta(max_length=4_096)]

MAX_FRAME_PIXELS = 1920 * 1080


class ErrorReply(msgspec.Struct, frozen=True, kw_only=True):
    """What a queryable sends with ``reply_err``: a code and a one-line reason."""

    code: Literal["bad_request", "not_implemented", "unavailable", "timeout", "too_large",
                  "refused", "internal"]
    message: ShortText
    service: Annotated[str, Meta(max_length=64)] = ""


# --- dialog ----------------------------------------------------------------------------------

class Utterance(msgspec.Struct, frozen=True, kw_only=True):
    """What the user said in a session: text, or a WAV recording to transcribe."""

    session_id: SessionId
    text: Text | None = None
    audio_wav: Wav | None = None
    # The scene to start the session in (built-in name); only read with the first utterance.
    scene: Annotated[str, Meta(max_length=256)] | None = None
    execute: bool = True
    # Only read with the first utterance: ask the robot to record the execution (video and final
    # PNG) under its own directory; the client fetches the files (``robot/<cell>/v2/recording``).
    # (``out_dir``, a directory the robot was told to write into, is gone: it is ignored.)
    record: bool = False
    # A scene given inline (a scene file's content) instead of by name; first utterance only.
    world: Scene | None = None
    # First utterance only: when the instruction is not understood, ask for another (a chat)
    # rather than end the session with the reasons in ``SessionResult.problems`` (one command).
    ask_again: bool = True
    # First utterance only: this session goes on in a conversation, from the world as the last
    # run left it; ``scene``/``world`` is not loaded then, but kept for the user's "start over".
    continues: bool = False
    # First utterance only, without text: the robot (loads the scene if it must,) says what it
    # sees, and waits for an instruction.
    look: bool = False
    # The session's secret, chosen by the client that starts it and sent with every utterance:
    # once a session started with one, the dialog takes utterances for it only with the same.
    token: SessionToken | None = None
    # The conversation this session is one of (an unguessable id its client chose, sent only
    # to the dialog): the robot stays the conversation's between its sessions (its lease,
    # ``services/dialog/lease.py``) until it ends or is idle. None: the session is one alone.
    conversation: SessionId | None = None
    # Without text: the conversation is over; the robot goes to the next one in line.
    ends: bool = False
    # Without text: stop this session's run in progress (the arm stays where it is); the
    # session ends as stopped and the conversation goes on from the world as the run left it.
    # With no run going the robot says "Nothing is running." and nothing changes.
    stop: bool = False


class PromptRecord(msgspec.Struct, frozen=True, kw_only=True):
    """One yes/no question of a session and how it was answered."""

    text: ShortText
    assumption: Assumption
    answer: Literal["yes", "no", "pending"] = "pending"
    # The part of the counter-strategy this assumption was mined from that a person can read
    # (``common.strategy.excerpt``): how the world keeps the goal from being met without it.
    counterstrategy: StrategyExcerpt | None = None


class ClarificationRecord(msgspec.Struct, frozen=True, kw_only=True):
    """One "which one do you mean?" question of a session and how it was answered."""

    text: ShortText
    phrase: ShortText
    candidates: Annotated[list[ObjectId], Meta(max_length=64)] = []
    answer: Text = ""
    # The object the answer picked out; None while unanswered or when it did not decide.
    chosen: ObjectId | None = None


class TranscriptLine(msgspec.Struct, frozen=True, kw_only=True):
    speaker: Literal["user", "robot"]
    text: Text


class SessionResult(msgspec.Struct, frozen=True, kw_only=True):
    """The outcome of a whole session, as ``specrepair session --json`` prints it."""

    session_id: SessionId
    transcript: list[TranscriptLine] = []
    prompts: list[PromptRecord] = []
    verdict: Verdict | None = None
    spec: Annotated[str, Meta(max_length=2_000_000)] = ""
    executed: bool = False
    task_complete: bool = False
    final_world: Scene | None = None
    # The controller that was (or would have been) executed, for ``session --out``.
    controller: Controller | None = None
    # Why the instruction was not understood, when the session ended for that.
    problems: Annotated[list[ShortText], Meta(max_length=50)] = []
    # The questions asked to tell objects apart, before any yes/no question.
    clarifications: Annotated[list[ClarificationRecord], Meta(max_length=64)] = []
    # The robot's run of the controller (the last one), whose recording ``robot/<cell>/v2/recording``
    # serves; None when nothing ran.
    run_id: RunId | None = None
    # The user called the session off ("never mind") when asked; nothing was done.
    cancelled: bool = False
    # Why the session could not be kept in the dialog's store (a full disk), when it could not:
    # the command then says "not saved: ..." and exits 1.
    not_saved: ShortText | None = None
    # The scene the session asked for, which it ran in (the robot held for its conversation
    # from the load on); None when it asked for none and took the world the robot had.
    scene: Annotated[str, Meta(max_length=256)] | None = None
    # The cell (robot and perception) the session ran in; None when it used none.
    cell: Annotated[str, Meta(pattern=r"^[a-z0-9][a-z0-9-]{0,31}$")] | None = None
    # The person stopped the run (``Utterance.stop``): executed, the task not complete.
    stopped: bool = False


class Say(msgspec.Struct, frozen=True, kw_only=True):
    """What the robot says: a prompt (a question), info, an error, or done.

    A prompt is a yes/no question about ``assumption``, or, with ``clarification``, a question
    about which object a phrase means; either way the answer comes back as an ``Utterance``.
    """

    session_id: SessionId
    kind: Literal["prompt", "info", "error", "done"]
    text: Text
    seq: Annotated[int, Meta(ge=0)] = 0
    wav: Wav | None = None
    assumption: Assumption | None = None
    result: SessionResult | None = None
    clarification: "Clarification | None" = None
    # The session waits for the user's words now: set on the last Say before it does (a
    # question, "tell me again", "tell me what to do first"), so that a client knows when to
    # read the next line. Not set on ``done``: the session is over.
    awaiting_reply: bool = False
    # Set on the first Say that answers a recording: the words the robot heard in it ("" when
    # it heard nothing it could take), for a client to show in place of "(spoken)".
    heard: Text | None = None
    # Set on an ``error`` that turned a new session away because the dialog is busy (a flood):
    # nothing was started, and the client may send the same words again after this long.
    retry_after_s: Annotated[float, Meta(ge=0, le=60)] | None = None
    # Set on an ``info`` while the session waits for the robot, held by another: its place in
    # line, 2 for second (the one served now is first); said again when it changes.
    place: Annotated[int, Meta(ge=2)] | None = None
    # The cell the session holds when this was said (None: none yet, or none needed): a front
    # end watches only that cell's live view (``robot/<cell>/v2/view``).
    cell: Annotated[str, Meta(pattern=r"^[a-z0-9][a-z0-9-]{0,31}$")] | None = None


class CellsRequest(msgspec.Struct, frozen=True, kw_only=True):
    """Which cells the dialog knows, and what each is doing (``specrepair status``)."""


class CellState(msgspec.Struct, frozen=True, kw_only=True):
    cell: Annotated[str, Meta(pattern=r"^[a-z0-9][a-z0-9-]{0,31}$")]
    # free; in use by a conversation (``session`` its latest session); lost: its robot's
    # token went away, and it is not leased until it is back
    state: Literal["free", "in_use", "lost"]
    session: SessionId | None = None
    scene: Annotated[str, Meta(max_length=256)] | None = None  # loaded now (as last seen)


class CellsReply(msgspec.Struct, frozen=True, kw_only=True):
    cells: Annotated[list[CellState], Meta(max_length=4_096)]
    waiting: Annotated[int, Meta(ge=0)] = 0  # conversations in line for a cell


# --- grounder --------------------------------------------------------------------------------

class Candidate(msgspec.Struct, frozen=True, kw_only=True):
    """One object an unclear phrase may mean, and the words that tell it from the others."""

    object: ObjectId
    # What tells it apart, to follow "the one ...": "on your left", "closest to you".
    distinct: ShortText
    # A whole description of it: "the blue cube on your left".
    description: ShortText


class Clarification(msgspec.Struct, frozen=True, kw_only=True):
    """A phrase of the instruction that the grounder cannot decide alone: the robot asks.

    ``ambiguous``: it fits every candidate and nothing in the instruction decides;
    ``no_referent``: it points back at something never mentioned ("the other one" first);
    ``still_ambiguous``: the answers so far narrowed it to these candidates but not to one;
    ``fits_none``: the last answer fits none of the candidates (they are offered again).
    """

    reason: Literal["ambiguous", "no_referent", "still_ambiguous", "fits_none"]
    span: Span
    # What the candidates all are, in the user's words: "blue cube", "red block", "cube".
    kind: ShortText
    candidates: Annotated[list[Candidate], Meta(max_length=64)]
    # With fits_none: the answer that fitted none of them.
    answer: ShortText = ""


class Choice(msgspec.Struct, frozen=True, kw_only=True):
    """The user's answer to a Clarification: the phrase at ``start``:``end`` means the one of
    ``candidates`` that ``answer`` describes ("the one on your left", "the second one")."""

    start: Annotated[int, Meta(ge=0)]
    end: Annotated[int, Meta(ge=0)]
    answer: Text
    candidates: Annotated[list[ObjectId], Meta(min_length=1, max_length=64)]


class GroundRequest(msgspec.Struct, frozen=True, kw_only=True):
    """An instruction and the world to ground it in, with the answers to earlier
    clarification questions about its phrases (in the order they were given)."""

    text: Text
    world: Scene
    choices: Annotated[list[Choice], Meta(max_length=64)] = []


class GroundReply(msgspec.Struct, frozen=True, kw_only=True):
    """The Grounding Set and the GR(1) spec it makes; ``problems`` says what was not understood."""

    task: Task
    scopes: list[Scope] = []
    formulas: list[Conjunct] = []
    spec: Spec = Spec()
    spec_text: Annotated[str, Meta(max_length=2_000_000)] = ""
    grounding: GroundingSet = GroundingSet()
    # For every grounded object, the user's own words for it ("the blue block").
    references: dict[ObjectId, ShortText] = {}
    problems: list[ShortText] = []
    # Phrases the robot must ask about before it can act, in instruction order. When there are
    # any, nothing is grounded (no scopes, no spec): the robot asks, never guesses.
    clarifications: Annotated[list[Clarification], Meta(max_length=64)] = []
    # What the robot will do, in its own words made from the grounding ("put the blue cube in
    # the left bin, then put the red cube on the blue cube"); empty when it has no steps.
    plan: ShortText = ""
    # The instruction said only what not to do ("don't move any of the cubes"): nothing to do,
    # and that is understood (no scopes, no problems).
    nothing_to_do: bool = False
    # With no scopes: the instruction the robot would carry out had it understood every word
    # ("put the red cube in the left bin", in words it grounds as they are); problems[0] asks
    # "Should I ...?", and a yes grounds this instead.
    proposal: ShortText = ""


# --- synth -----------------------------------------------------------------------------------

class SynthRequest(msgspec.Struct, frozen=True, kw_only=True):
    """A spec to check; with ``init_state`` the env's perceived initial state is added first."""

    spec: Spec
    init_state: Valuation | None = None
    want_strategy: bool = True
    want_counterstrategy: bool = False
    mine: bool = True
    # Assumption formulas the user already refused: never proposed again.
    rejected: Annotated[list[Annotated[str, Meta(max_length=10_000)]], Meta(max_length=256)] = []
    time_limit_s: TimeLimit = 60.0


class SynthReply(msgspec.Struct, frozen=True, kw_only=True):
    """Verdict, controller or counter-strategy, ranked candidate assumptions, and a core."""

    verdict: Verdict
    seconds: Seconds
    controller: Controller | None = None
    counterstrategy: CounterStrategy | None = None
    candidates: list[Assumption] = []
    # Unsatisfiable: a minimal unsatisfiable core of sys conjuncts; unrealizable: a minimal
    # unrealizable core of sys guarantees. Each keeps its provenance tag.
    core: list[Conjunct] = []


# --- perception ------------------------------------------------------------------------------

class WorldQuery(msgspec.Struct, frozen=True, kw_only=True):
    """Ask perception for its current world (no fields yet; a new one would get a default)."""


class WorldState(msgspec.Struct, frozen=True, kw_only=True):
    """The world as perception sees it, with the valuation of its sensor propositions (docs/propositions.md)."""

    world: Scene
    sensors: Valuation
    sim_time: Seconds = 0.0
    frame_seq: Annotated[int, Meta(ge=0)] = 0
    # Objects kept with their last pose while the camera cannot see them.
    unobserved: list[ObjectId] = []
    frames_rejected: Annotated[int, Meta(ge=0)] = 0
    # The robot's scene epoch of the frame this world was seen in (SceneReply.epoch).
    scene_epoch: Annotated[int, Meta(ge=0)] = 0


# --- robot -----------------------------------------------------------------------------------

class RgbdFrame(msgspec.Struct, frozen=True, kw_only=True):
    """One camera frame: RGB (uint8, row-major HxWx3), depth (float32 metres, HxW), pinhole
    intrinsics, and the camera-to-base extrinsics as a row-major 4x4 matrix."""

    seq: Annotated[int, Meta(ge=0)]
    sim_time: Seconds
    width: Annotated[int, Meta(ge=1, le=1920)]
    height: Annotated[int, Meta(ge=1, le=1080)]
    rgb: Annotated[bytes, Meta(max_length=MAX_FRAME_PIXELS * 3)]
    depth: Annotated[bytes, Meta(max_length=MAX_FRAME_PIXELS * 4)]
    fx: Annotated[float, Meta(gt=0.0)]
    fy: Annotated[float, Meta(gt=0.0)]
    cx: float
    cy: float
    extrinsics: Annotated[list[float], Meta(min_length=16, max_length=16)]
    # Which load or reset of the robot's scene this frame shows (SceneReply.epoch).
    scene_epoch: Annotated[int, Meta(ge=0)] = 0
    # The robot waits for this frame's world (a run is going on): perception publishes it even
    # when nothing changed; otherwise it publishes a world only when it changed.
    awaited: bool = False

    def __post_init__(self) -> None:
        pixels = self.width * self.height
        if len(self.rgb) != pixels * 3:
            raise ValueError(f"rgb has {len(self.rgb)} bytes, {self.width}x{self.height}x3 "
                             f"needs {pixels * 3}")
        if len(self.depth) != pixels * 4:
            raise ValueError(f"depth has {len(self.depth)} bytes, {self.width}x{self.height} "
                             f"float32 needs {pixels * 4}")


class ActionBinding(msgspec.Struct, frozen=True, kw_only=True):
    """Which primitive an action proposition runs, with which arm, on which object."""

    proposition: Name
    primitive: Literal["pickup", "drop", "stack"]
    gripper: Side
    object: ObjectId


MAX_CAPTION_LINES = 16
CAPTION_CHARS = 240


class CaptionLine(msgspec.Struct, frozen=True, kw_only=True):
    """One line of the dialog that a recorded run's video shows: who said it, and what."""

    speaker: Literal["user", "robot"]
    text: Annotated[str, Meta(max_length=CAPTION_CHARS)]


class ExecuteRequest(msgspec.Struct, frozen=True, kw_only=True):
    """Run a controller; ``promises`` are the accepted assumptions the simulated person keeps."""

    run_id: RunId
    controller: Controller
    bindings: Annotated[list[ActionBinding], Meta(max_length=256)]
    promises: Annotated[list[Assumption], Meta(max_length=64)] = []
    time_limit_s: TimeLimit = 300.0
    # Record a video and a final PNG under the robot's own directory, named by ``run_id``.
    record: bool = False
    # What the recording's captions show of the dialog that led to the run: the instruction,
    # each question and its answer, in order (the robot adds the action it is doing).
    captions: Annotated[list[CaptionLine], Meta(max_length=MAX_CAPTION_LINES)] = []
    # The SHA-256 (hex) of the session's token, when the session has one: the robot keeps it
    # with the recording and serves the recording only to a request with that token.
    token_hash: TokenHash | None = None
    # The lease of the conversation the run is for (``LeaseRequest``): the robot refuses a run
    # for a conversation that does not hold its cell.
    lease: LeaseId | None = None


class ExecuteReply(msgspec.Struct, frozen=True, kw_only=True):
    accepted: bool
    run_id: RunId
    reason: ShortText = ""


class RobotStatus(msgspec.Struct, frozen=True, kw_only=True):
    """Execution progress, published every controller step and at the end."""

    run_id: RunId
    # ``stale_plan``: the run did not start, the world is not the one its plan starts from.
    # ``stopped``: the person stopped it (``StopRequest``); the arm was left where it was.
    state: Literal["running", "done", "failed", "violated", "timeout", "stale_plan", "stopped"]
    sim_time: Seconds
    controller_state: Annotated[int, Meta(ge=-1)] = -1
    actions_on: list[Name] = []
    goals_met: Annotated[int, Meta(ge=0)] = 0
    message: ShortText = ""
    final_world: Scene | None = None


class StopRequest(msgspec.Struct, frozen=True, kw_only=True):
    """End run ``run_id`` at the simulation's next tick, the arm left where it is (only the
    dialog asks, for the session whose run it is)."""

    run_id: RunId
    # The lease of the conversation the run is for (``LeaseRequest``): the robot refuses a stop
    # for a conversation that does not hold its cell.
    lease: LeaseId | None = None


class StopReply(msgspec.Struct, frozen=True, kw_only=True):
    """Whether the run will stop (its last RobotStatus is then ``stopped``); if not, why
    (no run going, or another run than the one named: a stale stop)."""

    accepted: bool
    run_id: RunId
    reason: ShortText = ""


MAX_VIEW_JPEG_BYTES = 1_000_000


class ViewFrame(msgspec.Struct, frozen=True, kw_only=True):
    """One picture of a recorded run as it happens, for a live view: the recording's frame
    (the viewer, the overhead inset, the captions) as a JPEG, with what the robot does now."""

    run_id: RunId
    seq: Annotated[int, Meta(ge=0)]
    # Simulated seconds since the run started.
    elapsed_s: Seconds
    jpeg: Annotated[bytes, Meta(min_length=1, max_length=MAX_VIEW_JPEG_BYTES)]
    # What the robot is doing ("Now: picking up the red cube"), as the video's caption says it.
    action: ShortText = ""
    # Controller steps taken so far, and goals met of the controller's goals.
    step: Annotated[int, Meta(ge=0)] = 0
    goals_met: Annotated[int, Meta(ge=0)] = 0
    goals: Annotated[int, Meta(ge=0)] = 0


class RecordingRequest(msgspec.Struct, frozen=True, kw_only=True):
    """Ask for the files of a recorded run: without ``name`` the list of them, with it up to
    ``RECORDING_CHUNK_BYTES`` of that file from ``offset``."""

    run_id: RunId
    name: FileName | None = None
    offset: Annotated[int, Meta(ge=0)] = 0
    # The token of the session the run was for (``Utterance.token``); a recording made for a
    # session with a token is served only with it.
    token: SessionToken | None = None


class RecordedFile(msgspec.Struct, frozen=True, kw_only=True):
    name: FileName
    size: Annotated[int, Meta(ge=0)]


class RecordingReply(msgspec.Struct, frozen=True, kw_only=True):
    """The files of a run (a listing), or one chunk of one of them: ``data`` is the file's
    bytes from ``offset``; the file has ``size`` bytes in all."""

    run_id: RunId
    files: Annotated[list[RecordedFile], Meta(max_length=64)] = []
    name: FileName | None = None
    offset: Annotated[int, Meta(ge=0)] = 0
    size: Annotated[int, Meta(ge=0)] = 0
    data: Annotated[bytes, Meta(max_length=RECORDING_CHUNK_BYTES)] = b""


class SceneRequest(msgspec.Struct, frozen=True, kw_only=True):
    """Load a scene (by built-in name or inline), reset the current one to its start, or get
    the scene that is loaded now without changing anything."""

    op: Literal["load", "reset", "get"]
    name: Annotated[str, Meta(max_length=256)] | None = None
    scene: Scene | None = None
    # A load or reset is for the conversation holding this lease (``LeaseRequest``); the robot
    # refuses one for a conversation that does not hold its cell. A ``get`` needs none.
    lease: LeaseId | None = None


class LeaseRequest(msgspec.Struct, frozen=True, kw_only=True):
    """The dialog tells a cell's robot which conversation holds the cell now: ``lease``, a fresh
    id per grant, or None when nobody does. From then on the robot takes a load, reset or run
    only with that lease. (Required, None included: an empty request is no revocation.)"""

    lease: LeaseId | None


class LeaseReply(msgspec.Struct, frozen=True, kw_only=True):
    lease: LeaseId | None  # the lease the robot holds now (None: nobody's)


class SceneReply(msgspec.Struct, frozen=True, kw_only=True):
    """The scene as it was loaded (its start, not the world now) and its epoch."""

    scene: Scene
    sim_time: Seconds = 0.0
    # Counts loads and resets; every camera frame and world state carries the epoch it shows.
    epoch: Annotated[int, Meta(ge=0)] = 0
