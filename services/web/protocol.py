"""The messages between the page and the server over the conversation's WebSocket, as JSON
text frames: pure, checked at the boundary (``BadMessage``: one line, the connection kept).

From the page:

- ``{"type": "instruct", "scene": NAME, "text": "...", "execute": true}`` starts a session on a
  built-in scene (a new scene starts a new conversation; the same one goes on in its world);
- ``{"type": "answer", "text": "yes"}``: the answer to the robot's question, or the words it
  waits for;
- ``{"type": "stop"}``: stop the run while the arm moves (the robot leaves it where it is).

To the page: ``said`` (``text``, ``kind``, ``awaiting_reply``; ``place`` while in line for
a robot), ``question`` (``text``, ``which``, ``candidates``:
``label`` and the ``answer`` a tap sends), ``finished`` (``text``, ``status``, ``reason``,
``verdict``, ``stopped``), ``files`` (the session's files: ``services.web.runs``), ``error``
(``text``: one line; ``idle``: no session is under way; ``awaiting_reply``: the robot still
waits for the words it asked for); any of the first three with ``heard`` when it is the
first answer to a recording (the words the robot heard, "" for none: the page shows them in
place of "(spoken)"); and the live view's frames as binary messages
(``services.web.live.frame_message``).
"""

from __future__ import annotations

import io
import json
import wave
from dataclasses import dataclass
from typing import Any

from common.conversation import Event, Finished, Question, Waiting, outcome

MAX_MESSAGE_BYTES = 4_096
MAX_TEXT_CHARS = 500
AUDIO_RATE = 16_000          # what the robot's recognizer hears at
MAX_AUDIO_S = 30.0
MAX_AUDIO_BYTES = MAX_MESSAGE_BYTES + 44 + int(MAX_AUDIO_S * AUDIO_RATE) * 2


class BadMessage(ValueError):
    """A message from the page that is not one of ours; its one-line reason."""


@dataclass(frozen=True)
class Instruct:
    scene: str
    text: str
    execute: bool = True


@dataclass(frozen=True)
class Answer:
    text: str


@dataclass(frozen=True)
class Stop:
    """Stop the session's run in progress."""


def _text(value: Any) -> str:
    if not isinstance(value, str):
        raise BadMessage("'text' must be a string")
    text = " ".join(value.split())
    if not text:
        raise BadMessage("'text' is empty")
    if len(text) > MAX_TEXT_CHARS:
        raise BadMessage(f"'text' is longer than {MAX_TEXT_CHARS} characters")
    if any(ord(c) < 32 or 0x7f <= ord(c) < 0xa0 for c in text):
        raise BadMessage("'text' holds control characters")
    return text


def _scene_and_mode(message: dict, scenes: set[str]) -> tuple[str, bool]:
    """A new session's scene (a built-in's name) and whether to run it on the robot."""
    scene = message.get("scene")
    if not isinstance(scene, str) or scene not in scenes:
        raise BadMessage("'scene' must name a built-in scene or one uploaded")
    execute = message.get("execute", True)
    if not isinstance(execute, bool):
        raise BadMessage("'execute' must be true or false")
    return scene, execute


def parse(data: str | bytes | None, scenes: set[str]) -> Instruct | Answer | Stop:
    """One message from the page; BadMessage with the reason when it is not one."""
    if not isinstance(data, str):
        raise BadMessage("messages are JSON text frames")
    if len(data.encode("utf-8", "surrogatepass")) > MAX_MESSAGE_BYTES:
        raise BadMessage(f"the message is larger than {MAX_MESSAGE_BYTES} bytes")
    try:
        message = json.loads(data)
    except ValueError:
        raise BadMessage("the message is not JSON") from None
    if not isinstance(message, dict):
        raise BadMessage("the message must be a JSON object")
    kind = message.get("type")
    if kind == "answer":
        return Answer(_text(message.get("text")))
    if kind == "stop":
        if set(message) != {"type"}:
            raise BadMessage("a 'stop' has nothing but its 'type'")
        return Stop()
    if kind != "instruct":
        raise BadMessage("'type' must be 'instruct', 'answer' or 'stop'")
    scene, execute = _scene_and_mode(message, scenes)
    return Instruct(scene, _text(message.get("text")), execute)


@dataclass(frozen=True)
class Speak:
    """Spoken words (a 16 kHz mono 16-bit WAV of at most 30 s): an instruction on ``scene``
    when no session is under way, else the answer the robot waits for."""

    scene: str
    wav: bytes
    execute: bool = True


def check_wav(data: bytes) -> float:
    """The WAV's length in seconds; BadMessage unless it is 16 kHz mono 16-bit PCM of at
    most MAX_AUDIO_S seconds."""
    try:
        with wave.open(io.BytesIO(data)) as recording:
            shape = (recording.getframerate(), recording.getnchannels(), recording.getsampwidth())
            frames = recording.getnframes()
    except (wave.Error, EOFError, ValueError):
        raise BadMessage("the recording is not a WAV file") from None
    if shape != (AUDIO_RATE, 1, 2):
        raise BadMessage(f"the recording must be {AUDIO_RATE} Hz mono 16-bit, not "
                         f"{shape[0]} Hz, {shape[1]} channels, {8 * shape[2]}-bit")
    if frames / AUDIO_RATE > MAX_AUDIO_S:
        raise BadMessage(f"the recording is longer than {MAX_AUDIO_S:g} s")
    return frames / AUDIO_RATE


def parse_audio(data: bytes | None, scenes: set[str]) -> Speak:
    """A binary message from the page: a line of JSON (``{"type": "speak", "scene": NAME,
    "execute": true}``), a newline, the WAV; BadMessage with the reason when it is not one."""
    if not isinstance(data, bytes):
        raise BadMessage("a recording comes as a binary frame")
    if len(data) > MAX_AUDIO_BYTES:
        raise BadMessage(f"the recording is longer than {MAX_AUDIO_S:g} s")
    head, newline, wav = data.partition(b"\n")
    if not newline or len(head) > MAX_MESSAGE_BYTES:
        raise BadMessage("a recording starts with a line of JSON")
    try:
        message = json.loads(head)
    except ValueError:
        raise BadMessage("a recording starts with a line of JSON") from None
    if not isinstance(message, dict) or message.get("type") != "speak":
        raise BadMessage("a recording's 'type' must be 'speak'")
    scene, execute = _scene_and_mode(message, scenes)
    check_wav(wav)
    return Speak(scene, wav, execute)


def error(text: str, *, idle: bool = True, awaiting: bool = False) -> dict:
    """A one-line error; ``idle``: no session is under way (the page may instruct again);
    ``awaiting``: the robot still waits for the words it asked for (what was refused never
    reached it)."""
    return {"type": "error", "text": " ".join(str(text).split())[:MAX_TEXT_CHARS], "idle": idle,
            "awaiting_reply": awaiting}


def event_message(event: Event, *, execute: bool) -> dict:
    """The page's message for one event of a session; with ``heard`` when the event is the
    first answer to a recording (the words the robot heard in it)."""
    message = _event_message(event, execute=execute)
    if event.heard is not None:
        message["heard"] = event.heard
    return message


def _event_message(event: Event, *, execute: bool) -> dict:
    if isinstance(event, Finished):
        ended = outcome(event.result, execute=execute)
        return {"type": "finished", "text": event.text, "status": ended.status,
                "reason": ended.reason, "verdict": event.result.verdict,
                "stopped": event.result.stopped,
                # done only when the task is: a plan not run, or nothing to do, is not "Done."
                "complete": event.result.task_complete}
    if isinstance(event, Question):
        candidates = [] if event.clarification is None else [
            {"label": c.description,
             "answer": f"the one {c.distinct}" if c.distinct else c.description}
            for c in event.clarification.candidates]
        return {"type": "question", "text": event.text, "which": event.which,
                "candidates": candidates}
    said = {"type": "said", "text": event.text, "kind": event.kind,
            "awaiting_reply": event.awaiting_reply}
    if isinstance(event, Waiting):  # in line for a robot: its place, 2 for second
        said["place"] = event.place
    return said
