"""The messages between the page and the server over the conversation's WebSocket, as JSON
text frames: pure, checked at the boundary (``BadMessage``: one line, the connection kept).

From the page:

- ``{"type": "instruct", "scene": NAME, "text": "...", "execute": true}`` starts a session on a
  built-in scene (a new scene starts a new conversation; the same one goes on in its world);
- ``{"type": "answer", "text": "yes"}``: the answer to the robot's question, or the words it
  waits for.

To the page: ``said`` (``text``, ``kind``), ``question`` (``text``, ``which``, ``candidates``:
``label`` and the ``answer`` a tap sends), ``finished`` (``text``, ``status``, ``reason``,
``verdict``), ``files`` (the session's files: ``services.web.runs``), ``error`` (``text``: one
line; ``idle``: no session is under way); and the live view's frames as binary messages
(``services.web.live.frame_message``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

from common.conversation import Event, Finished, Question, outcome

MAX_MESSAGE_BYTES = 4_096
MAX_TEXT_CHARS = 500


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


def parse(data: str | bytes | None, scenes: set[str]) -> Instruct | Answer:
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
    if kind != "instruct":
        raise BadMessage("'type' must be 'instruct' or 'answer'")
    scene = message.get("scene")
    if not isinstance(scene, str) or scene not in scenes:
        raise BadMessage("'scene' must name a built-in scene")
    execute = message.get("execute", True)
    if not isinstance(execute, bool):
        raise BadMessage("'execute' must be true or false")
    return Instruct(scene, _text(message.get("text")), execute)


def error(text: str, *, idle: bool = True) -> dict:
    """A one-line error; ``idle``: no session is under way (the page may instruct again)."""
    return {"type": "error", "text": " ".join(str(text).split())[:MAX_TEXT_CHARS], "idle": idle}


def event_message(event: Event, *, execute: bool) -> dict:
    """The page's message for one event of a session."""
    if isinstance(event, Finished):
        ended = outcome(event.result, execute=execute)
        return {"type": "finished", "text": event.text, "status": ended.status,
                "reason": ended.reason, "verdict": event.result.verdict}
    if isinstance(event, Question):
        candidates = [] if event.clarification is None else [
            {"label": c.description,
             "answer": f"the one {c.distinct}" if c.distinct else c.description}
            for c in event.clarification.candidates]
        return {"type": "question", "text": event.text, "which": event.which,
                "candidates": candidates}
    return {"type": "said", "text": event.text, "kind": event.kind,
            "awaiting_reply": event.awaiting_reply}
