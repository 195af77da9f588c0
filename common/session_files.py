"""What a session leaves in a directory: ``session --out DIR`` and the web page's run pages.

``write_outputs`` writes transcript.json, spec.structuredslugs, controller.json and
controller.dot (the whole controller) and report.html (``common.report``) beside the run's video
and final PNG, which are copied from the robot first (``common.recordings``).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import msgspec

from common.conversation import result_document
from common.messages import SessionResult

OUT_FILES = ("transcript.json", "spec.structuredslugs", "controller.json", "controller.dot",
             "report.html")
MEDIA_SUFFIXES = (".webm", ".mp4", ".png", ".gif")


def write_outputs(result: SessionResult, out, show: Callable[[str], None]) -> list[Path]:
    """The session's files into ``out``: a directory's path or an ``OutputDirectory``
    (``common.files``: nothing in the way is opened or followed); the paths written. ``show``
    is told what was written, and when a run left no video or PNG."""
    from common.files import OutputDirectory
    from common.report import controller_file, session_page

    if not isinstance(out, OutputDirectory):
        with OutputDirectory(out) as directory:
            return write_outputs(result, directory, show)
    written = [out.write("transcript.json", json.dumps(result_document(result), indent=1)
                         + "\n"),
               out.write("spec.structuredslugs", result.spec)]
    if result.controller is not None:
        written.append(out.write("controller.json", msgspec.json.format(
            msgspec.json.encode(result.controller)) + b"\n"))
        written.append(out.write("controller.dot", controller_file(result)))
    media = sorted(name for name in out.names()
                   if Path(name).suffix in MEDIA_SUFFIXES and not name.startswith("."))
    if result.executed and not media:
        show(f"note: the robot wrote no video or PNG into {out.path}")
    written.append(out.write("report.html", session_page(result, media=media)))
    show(f"wrote {', '.join(p.name for p in written + [out.path / m for m in media])} "
         f"in {out.path}")
    return written
