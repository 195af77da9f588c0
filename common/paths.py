"""Where specrepair keeps its state: ``$SPECREPAIR_HOME``, or the XDG state directory."""

from __future__ import annotations

import os
from pathlib import Path

HOME_ENV = "SPECREPAIR_HOME"


def state_dir() -> Path:
    """The root of the stack record, the logs and the session store."""
    if os.environ.get(HOME_ENV):
        return Path(os.environ[HOME_ENV])
    base = os.environ.get("XDG_STATE_HOME") or str(Path.home() / ".local" / "state")
    return Path(base) / "specrepair"
