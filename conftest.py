"""Every test run keeps its state (stack records, credentials, sessions, recordings) in a fresh
directory of its own, never in the user's ``$SPECREPAIR_HOME`` or its credentials."""

from __future__ import annotations

import os
import shutil
import tempfile

_HOME: list[str] = []


def pytest_configure(config) -> None:
    _HOME.append(tempfile.mkdtemp(prefix="specrepair-test-home-"))
    os.environ["SPECREPAIR_HOME"] = _HOME[-1]
    os.environ.pop("SPECREPAIR_AUTH_DIR", None)


def pytest_unconfigure(config) -> None:
    for home in _HOME:
        shutil.rmtree(home, ignore_errors=True)
