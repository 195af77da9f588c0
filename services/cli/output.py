"""Shared helpers of the commands: JSON output, text shown on a terminal, bus arguments, scene
arguments."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING, Any

import msgspec

from services.cli.errors import CommandError

if TYPE_CHECKING:
    from common.scenes import Scene

# Zenoh's settings and the scenes are imported where they are used, so that a command that
# needs neither (synth) does not pay for them at start.

_json = msgspec.json.Encoder()


def print_json(document: Any) -> None:
    """One JSON document on stdout, and nothing else there. JSON escapes the C0 controls
    itself; DEL, the C1 controls and the bidirectional ones are escaped here too (``\\u009b``:
    the same document, inert on a terminal)."""
    sys.stdout.write(_json.encode(document).decode().translate(_JSON_ESCAPES) + "\n")
    sys.stdout.flush()


# What a terminal would act on rather than show: C0 controls but tab and newline (ESC starts
# every escape sequence: clearing the screen, OSC 0 titles, OSC 8 links, OSC 52 clipboard
# writes), DEL, and C1 controls (U+009B is a one-character CSI, U+009D an OSC).
_CONTROLS = {code: None for code in (*range(0x00, 0x09), *range(0x0B, 0x20), 0x7F,
                                     *range(0x80, 0xA0))}
# Characters that reorder or hide the text around them (bidirectional embeddings, overrides
# and isolates, the directional marks, line and paragraph separators) are shown as their code.
_SHOWN = {code: f"<U+{code:04X}>" for code in (0x061C, 0x200E, 0x200F, 0x2028, 0x2029,
                                                *range(0x202A, 0x202F), *range(0x2066, 0x206A))}
_FOR_TERMINAL = {**_CONTROLS, **_SHOWN}
_ONE_LINE = {**_FOR_TERMINAL, 0x09: " ", 0x0A: " "}
_JSON_ESCAPES = {code: f"\\u{code:04x}" for code in (*_CONTROLS, *_SHOWN) if code >= 0x7F}


def terminal_text(text: object, *, one_line: bool = False) -> str:
    """``text`` as it may be shown on a terminal: control characters removed (C0 but tab and
    newline, DEL, C1), bidirectional controls shown as ``<U+202E>``; with ``one_line``, tabs and
    newlines become spaces. Every command passes text from users, scenes, files and the
    session store through it before printing it (docs/cli.md)."""
    return str(text).translate(_ONE_LINE if one_line else _FOR_TERMINAL)


MAX_INPUT_LINE_BYTES = 64 * 1024


def read_line() -> str:
    """One line typed on standard input ("" at its end), checked where it enters: UTF-8 text
    of at most ``MAX_INPUT_LINE_BYTES`` (CommandError, status 2, otherwise)."""
    stream = getattr(sys.stdin, "buffer", None)
    if stream is None:  # (a text stream put in its place)
        line = sys.stdin.readline(MAX_INPUT_LINE_BYTES + 1)
        data = line.encode("utf-8", "surrogateescape")
    else:
        data = stream.readline(MAX_INPUT_LINE_BYTES + 1)
    if len(data) > MAX_INPUT_LINE_BYTES:
        raise CommandError(f"a line of standard input is longer than {MAX_INPUT_LINE_BYTES:,}"
                           f" bytes")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise CommandError(f"standard input is not UTF-8 text (byte {exc.start} of the line: "
                           f"{data[exc.start:exc.start + 1]!r})") from None


def add_bus_arguments(parser: argparse.ArgumentParser) -> None:
    from common import config as bus_config
    parser.add_argument("--connect", action="append", metavar="ENDPOINT",
                        help=f"router endpoint (default {bus_config.DEFAULT_ENDPOINT}, "
                             f"${bus_config.CONNECT_ENV} or ${bus_config.CONFIG_ENV})")


MAX_BATCH_BYTES = 16 * 2**20
MAX_WAV_BYTES = 20_000_000   # as much as an Utterance carries
MAX_MODEL_BYTES = 256 * 2**20


def read_input(path: str, *, max_bytes: int) -> bytes:
    """The bytes of a regular file named on the command line, at most ``max_bytes``;
    CommandError (one line, status 2) for anything else (``/dev/zero``, a FIFO, too large)."""
    from common.files import InputFileError, read_bytes
    try:
        return read_bytes(path, max_bytes=max_bytes)
    except InputFileError as exc:
        raise CommandError(str(exc)) from None


def read_input_text(path: str, *, max_bytes: int) -> str:
    """As ``read_input``, decoded as UTF-8 (a byte that is not is a one-line error)."""
    from common.files import InputFileError, read_text
    try:
        return read_text(path, max_bytes=max_bytes)
    except InputFileError as exc:
        raise CommandError(str(exc)) from None


def scene_argument(value: str) -> Scene:
    """``--scene S``: a built-in scene's name or a scene file's path."""
    from common.scenes import SceneError, load_scene
    try:
        return load_scene(value)
    except SceneError as exc:
        raise CommandError(str(exc)) from None
