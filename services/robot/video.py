"""A recorded run's video: the viewer's picture with the overhead camera as an inset, and
captions burnt in below it.

Each video frame (``VIDEO_WIDTH`` x ``VIDEO_HEIGHT``) is the viewer's 960x540 picture, the
overhead camera's latest frame (the one perception was sent) shrunk into its top-left corner,
and a caption band under both: what the user said, each question the robot asked with the
answer it got (``ExecuteRequest.captions``), and the action the robot is doing now, from the
action propositions the controller has on (``RobotStatus.actions_on``, said in words through
their bindings). ``compose_frame`` is pure; ``RunVideo`` is the simulation hook that renders
the viewer at the video's rate only, and writes the last frame as the run's PNG when it ends.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import cv2
import numpy as np

from common.messages import CaptionLine, ExecuteRequest, RobotStatus
from common.propositions import action_words, object_words
from common.scenes import Scene
from services.robot.camera_hook import CameraHook, rgb_of
from services.robot.live_view import LiveView
from services.robot.recording import Recorder
from services.robot.simulation import Hook, Simulation
from services.robot.viewer import HEIGHT as VIEW_HEIGHT
from services.robot.viewer import WIDTH as VIEW_WIDTH
from services.robot.viewer import ViewerRenderer
from services.robot.world_model import World

log = logging.getLogger(__name__)

CAPTION_HEIGHT = 180
VIDEO_WIDTH, VIDEO_HEIGHT = VIEW_WIDTH, VIEW_HEIGHT + CAPTION_HEIGHT
INSET_WIDTH, INSET_HEIGHT = 256, 192
INSET_MARGIN = 12
# Top left: over the wall beside the robot's head (the left arm stretches out to the top
# right in the neutral pose).
INSET_X = INSET_MARGIN
FONT = cv2.FONT_HERSHEY_SIMPLEX
DIALOG_SCALE, ACTION_SCALE = 0.55, 0.72
LINE_STEP = 24
TEXT_LEFT = 16
# Colours in RGB.
BAND_RGB = (22, 24, 28)
USER_RGB = (235, 235, 235)
ROBOT_RGB = (140, 200, 255)
ACTION_RGB = (255, 214, 90)
CLOCK_RGB = (150, 150, 150)
FRAME_RGB = (240, 240, 240)


@dataclass
class Captions:
    """What the caption band says: the dialog's lines, the action now, the simulated time."""

    dialog: list[CaptionLine] = field(default_factory=list)
    action: str = "Now: getting ready"
    sim_time: float = 0.0


def _ascii(text: str) -> str:
    """OpenCV's Hershey fonts draw ASCII only; other characters become their nearest ASCII
    spelling or '?'."""
    text = (text.replace("\u2019", "'").replace("\u2018", "'").replace("\u201c", '"')
            .replace("\u201d", '"').replace("\u2013", "-").replace("\u2014", "-"))
    return text.encode("ascii", "replace").decode("ascii")


def _fit(text: str, scale: float, width: int, thickness: int = 1) -> str:
    """``text`` cut (with '...') to fit ``width`` pixels in FONT at ``scale``."""
    if cv2.getTextSize(text, FONT, scale, thickness)[0][0] <= width:
        return text
    while text and cv2.getTextSize(text + "...", FONT, scale, thickness)[0][0] > width:
        text = text[:-1]
    return text.rstrip() + "..."


def dialog_rows(dialog: list[CaptionLine], rows: int) -> list[tuple[str, tuple[int, int, int]]]:
    """The dialog as at most ``rows`` caption rows (text, colour): a question and its answer
    share a row; with more than fit, the instruction and the latest rows are shown."""
    out: list[tuple[str, tuple[int, int, int]]] = []
    i = 0
    while i < len(dialog):
        line = dialog[i]
        if line.speaker == "robot":
            text = f"Robot: {line.text}"
            if i + 1 < len(dialog) and dialog[i + 1].speaker == "user":
                text += f"   You: {dialog[i + 1].text}"
                i += 1
            out.append((_ascii(text), ROBOT_RGB))
        else:
            out.append((_ascii(f"You: {line.text}"), USER_RGB))
        i += 1
    if len(out) > rows:
        out = out[:1] + [("...", CLOCK_RGB)] + out[len(out) - rows + 2:]
    return out


def shrink_overhead(overhead: np.ndarray) -> np.ndarray:
    """The overhead camera's picture at the inset's size (as it is, if it has that size)."""
    if overhead.shape[:2] == (INSET_HEIGHT, INSET_WIDTH):
        return overhead
    return cv2.resize(overhead, (INSET_WIDTH, INSET_HEIGHT), interpolation=cv2.INTER_AREA)


def compose_frame(view: np.ndarray, overhead: np.ndarray | None, captions: Captions) -> np.ndarray:
    """One video frame (VIDEO_HEIGHT, VIDEO_WIDTH, 3) RGB: ``view`` with ``overhead`` as an
    inset in its top-left corner (a grey box while there is none) and the caption band."""
    frame = np.empty((VIDEO_HEIGHT, VIDEO_WIDTH, 3), dtype=np.uint8)
    frame[:VIEW_HEIGHT] = view
    frame[VIEW_HEIGHT:] = BAND_RGB
    x0, y0 = INSET_X, INSET_MARGIN
    cv2.rectangle(frame, (x0 - 2, y0 - 2), (x0 + INSET_WIDTH + 1, y0 + INSET_HEIGHT + 1),
                  FRAME_RGB, 2)
    if overhead is None:
        frame[y0:y0 + INSET_HEIGHT, x0:x0 + INSET_WIDTH] = (90, 90, 90)
    else:
        frame[y0:y0 + INSET_HEIGHT, x0:x0 + INSET_WIDTH] = shrink_overhead(overhead)
    label_y = y0 + INSET_HEIGHT + 18
    cv2.rectangle(frame, (x0 - 2, label_y - 15), (x0 + INSET_WIDTH + 1, label_y + 5),
                  BAND_RGB, -1)
    cv2.putText(frame, "overhead camera (perception)", (x0 + 4, label_y), FONT, 0.45,
                FRAME_RGB, 1, cv2.LINE_AA)
    text_width = VIDEO_WIDTH - 2 * TEXT_LEFT
    y = VIEW_HEIGHT + 26
    rows = (CAPTION_HEIGHT - 60) // LINE_STEP
    for text, colour in dialog_rows(captions.dialog, rows):
        cv2.putText(frame, _fit(text, DIALOG_SCALE, text_width), (TEXT_LEFT, y), FONT,
                    DIALOG_SCALE, colour, 1, cv2.LINE_AA)
        y += LINE_STEP
    clock = f"t = {captions.sim_time:5.1f} s"
    clock_width = cv2.getTextSize(clock, FONT, DIALOG_SCALE, 1)[0][0]
    action = _fit(_ascii(captions.action), ACTION_SCALE,
                  text_width - clock_width - 24, 2)
    bottom = VIDEO_HEIGHT - 16
    cv2.putText(frame, action, (TEXT_LEFT, bottom), FONT, ACTION_SCALE, ACTION_RGB, 2,
                cv2.LINE_AA)
    cv2.putText(frame, clock, (VIDEO_WIDTH - TEXT_LEFT - clock_width, bottom), FONT,
                DIALOG_SCALE, CLOCK_RGB, 1, cv2.LINE_AA)
    return frame


class ActionCaption:
    """Says what a run's statuses show the robot doing, from the bound action propositions
    that are on; between actions, what it holds. Remembers which cube each arm picked up
    (until a drop or a stack of that arm has been on and is off again)."""

    def __init__(self, request: ExecuteRequest, scene: Scene) -> None:
        self.scene = scene
        self.bindings = {b.proposition: b for b in request.bindings}
        self.holding: dict[str, str] = {}    # arm -> cube
        self._releasing: set[str] = set()    # arms whose drop or stack was on last time

    def __call__(self, status: RobotStatus) -> str:
        if status.state == "done":
            return "Done: every goal met"
        if status.state != "running":
            reason = f": {status.message}" if status.message else ""
            return f"Stopped ({status.state.replace('_', ' ')}){reason}"
        on = [self.bindings[n] for n in status.actions_on if n in self.bindings]
        releasing = {b.gripper for b in on if b.primitive != "pickup"}
        for arm in self._releasing - releasing:
            self.holding.pop(arm, None)
        self._releasing = releasing
        doing = []
        for binding in on:
            doing.append(action_words(self.scene, binding, self.holding.get(binding.gripper)))
            if binding.primitive == "pickup":
                self.holding[binding.gripper] = binding.object
        if doing:
            return "Now: " + " and ".join(doing)
        if self.holding:
            held = [f"holding {object_words(self.scene, cube)} in the {arm} arm"
                    for arm, cube in sorted(self.holding.items())]
            return "Now: " + " and ".join(held)
        return "Now: watching the table"


class RunVideo:
    """Records one run: a simulation hook at the recorder's frame rate renders the viewer and
    composes it with the camera hook's latest overhead frame and the captions; each frame also
    goes to ``live`` (the live view), when there is one."""

    def __init__(self, sim: Simulation, camera: CameraHook, recorder: Recorder,
                 request: ExecuteRequest, scene: Scene, live: LiveView | None = None) -> None:
        self.sim, self.camera, self.recorder, self.live = sim, camera, recorder, live
        self.steps = 0
        self.goals_met = 0
        self.request, self.scene = request, scene
        self.captions = Captions(dialog=list(request.captions), sim_time=0.0)
        self._action = ActionCaption(request, scene)
        self._inset: np.ndarray | None = None
        self._inset_seq = -1
        self._started = sim.time
        self._renderer = ViewerRenderer(sim.world.model)
        self._broken = False
        self._hook: Hook | None = sim.add_hook("video", 1.0 / recorder.fps, self._tick)

    def on_status(self, status: RobotStatus) -> None:
        """Take the action caption and the progress from a status of the run."""
        self.captions.action = self._action(status)
        self.steps += status.state == "running"
        self.goals_met = status.goals_met

    def _add(self, frame: np.ndarray) -> None:
        self.recorder.add(frame)
        if self.live is not None:
            self.live.add(frame, self.captions.sim_time, self.captions.action, self.steps,
                          self.goals_met)

    def _frame(self, world: World) -> np.ndarray:
        self.captions.sim_time = world.time - self._started
        overhead = self.camera.last_frame
        if overhead is not None and overhead.seq != self._inset_seq:
            # the camera renders more slowly than the video: each picture is shrunk once
            self._inset, self._inset_seq = shrink_overhead(rgb_of(overhead)), overhead.seq
        return compose_frame(self._renderer.render(world.data), self._inset, self.captions)

    def _tick(self, world: World) -> None:
        try:
            self._add(self._frame(world))
        except OSError as exc:
            # A video that cannot be written (a full disk) ends the recording, not the run.
            log.error("recording stopped: %s", exc)
            self.sim.remove_hook(self._hook)
            self._broken = True

    def close(self) -> None:
        """End the recording with a frame of the world as the run left it, which is also
        the PNG."""
        if self._hook is None:
            return
        self.sim.remove_hook(self._hook)
        self._hook = None
        try:
            if not self._broken:
                self._add(self._frame(self.sim.world))
        except OSError as exc:
            log.error("recording stopped: %s", exc)
        finally:
            self._renderer.close()
            if self.live is not None:
                self.live.close()
            try:
                self.recorder.close()
            except OSError as exc:
                log.error("recording incomplete: %s", exc)
