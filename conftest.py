"""Every test run keeps its state (stack records, credentials, sessions, recordings) in a fresh
directory of its own, never in the user's ``$SPECREPAIR_HOME`` or its credentials. The peer
suite of GR(1) specs, when ``$SPECREPAIR_PEER_SPECS`` names none, is looked for where CI keeps it
(a ``peer-specs`` folder in the ``shared`` directory beside the clone); its tests skip without
it."""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

_HOME: list[str] = []


def pytest_configure(config) -> None:
    _HOME.append(tempfile.mkdtemp(prefix="specrepair-test-home-"))
    os.environ["SPECREPAIR_HOME"] = _HOME[-1]
    os.environ.pop("SPECREPAIR_AUTH_DIR", None)
    # no test's `specrepair synth` leaves a resident solver behind (its own tests start theirs)
    os.environ["SPECREPAIR_RESIDENT"] = "0"
    os.environ.setdefault("SPECREPAIR_PEER_SPECS",
                          str(Path(__file__).resolve().parent.parent / "shared" / "peer-specs"))


def pytest_unconfigure(config) -> None:
    for home in _HOME:
        shutil.rmtree(home, ignore_errors=True)
