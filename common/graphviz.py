"""Graphviz's ``dot`` as a subprocess: Graphviz text to an SVG element to inline in a page."""

from __future__ import annotations

import shutil
import subprocess

DOT_TIMEOUT_S = 30.0
MAX_SVG_BYTES = 5_000_000


class NotDrawn(Exception):
    """Why a graph could not be drawn, in one line."""


def render_svg(dot_text: str, *, dot: str | None = None,
               timeout_s: float = DOT_TIMEOUT_S) -> str:
    """The ``<svg>`` element ``dot -Tsvg`` draws from ``dot_text`` (without the XML prologue);
    NotDrawn when there is no ``dot`` on the PATH (or at ``dot``), it fails, or it takes
    longer than ``timeout_s``."""
    program = dot or shutil.which("dot")
    if program is None:
        raise NotDrawn("Graphviz's dot is not installed (Debian: apt-get install graphviz)")
    try:
        done = subprocess.run([program, "-Tsvg"], input=dot_text.encode(), capture_output=True,
                              timeout=timeout_s, check=False)
    except subprocess.TimeoutExpired:
        raise NotDrawn(f"dot took longer than {timeout_s:g} s") from None
    except OSError as exc:
        raise NotDrawn(f"dot could not be run: {exc}") from None
    if done.returncode != 0:
        reason = " ".join(done.stderr.decode(errors="replace").split())[:300]
        raise NotDrawn(f"dot failed with status {done.returncode}: {reason or 'no reason given'}")
    svg = done.stdout.decode(errors="replace")
    start = svg.find("<svg")
    if start < 0:
        raise NotDrawn("dot wrote no SVG")
    if len(svg) > MAX_SVG_BYTES:
        raise NotDrawn(f"the picture would take {len(svg)} bytes, more than {MAX_SVG_BYTES}")
    return svg[start:].strip()
