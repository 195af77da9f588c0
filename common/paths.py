"""Where specrepair keeps its state: ``$SPECREPAIR_HOME``, or the XDG state directory."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

HOME_ENV = "SPECREPAIR_HOME"


def state_dir(environ: Mapping[str, str] | None = None) -> Path:
    """The root of the stack record, the logs, the credentials and the session store."""
    environ = os.environ if environ is None else environ
    if environ.get(HOME_ENV):
        return Path(environ[HOME_ENV])
    base = environ.get("XDG_STATE_HOME") or str(Path.home() / ".local" / "state")
    return Path(base) / "specrepair"
