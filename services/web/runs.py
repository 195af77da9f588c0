"""One's own past sessions: a finished session's files for the page, kept on disk per browser.

When a session ends, its files — the run's video and final picture (fetched from the robot with
the session's own token), transcript.json, the spec, the controller and report.html, as
``session --out`` writes them (``common.session_files``) — go under
``<state dir>/web/sessions/<browser>/<session id>/``, where ``<browser>`` is a hash of the
browser's cookie (the cookie itself is never written down). They are served only to that
browser, listed as its past sessions, and kept across restarts of the server: the newest
``KEEP_PER_BROWSER`` of a browser's sessions and ``KEEP_IN_ALL`` in all.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import re
import shutil
import stat
import threading
import time
from pathlib import Path

from common.client import BusClient
from common.messages import SessionResult
from common.recordings import RecordingUnavailable, fetch_recording
from common.report import instruction_of
from common.session_files import write_outputs

log = logging.getLogger(__name__)

KEEP_PER_BROWSER = 50
KEEP_IN_ALL = 500
ABOUT = ".about.json"   # what the list of past sessions shows (a leading dot: never served)
_PLAIN = re.compile(r"^[A-Za-z0-9_-][A-Za-z0-9_.-]{0,127}$")
VIDEO_SUFFIXES = (".webm", ".mp4")


def browser_dir(browser: str) -> str:
    return hashlib.sha256(browser.encode()).hexdigest()[:32]


def listing(key: str, names: list[str], sizes: dict[str, int], about: dict) -> dict:
    """What the page is told of one session: each file's link, the video, the picture, the
    report, and what it was (scene, instruction, outcome, when)."""
    url = f"/runs/{key}/"
    video = next((n for n in names if n.endswith(VIDEO_SUFFIXES)), None)
    picture = next((n for n in names if n.endswith(".png")), None)
    return {"type": "files", "key": key, **about,
            "files": [{"name": n, "url": url + n, "size": sizes[n]} for n in names],
            "video": url + video if video else None,
            "picture": url + picture if picture else None,
            "report": url + "report.html" if "report.html" in names else None}


class Runs:
    """The sessions' files under ``root`` (``<state dir>/web/sessions``)."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.root.mkdir(mode=0o700, parents=True, exist_ok=True)
        self._lock = threading.Lock()

    def keep(self, browser: str, key: str, client: BusClient | None, result: SessionResult,
             token: str | None, scene: str = "") -> dict:
        """Write ``result``'s files (and copy its run's recording) for ``browser`` under
        ``key`` (a plain name: the session id); its listing. Blocking: call it in a worker
        thread. OSError when they cannot be written."""
        if not _PLAIN.match(key):
            raise ValueError(f"not a plain name: {key!r}")
        mine = self.root / browser_dir(browser)
        mine.mkdir(mode=0o700, exist_ok=True)
        directory = mine / key
        directory.mkdir(mode=0o700)
        if client is not None and result.executed and result.run_id:
            try:
                fetch_recording(client, result.run_id, directory, token=token,
                                cell=result.cell)
            except RecordingUnavailable as exc:
                log.warning("no recording of %s: %s", result.run_id, exc)
        write_outputs(result, directory, log.info)
        about = {"scene": scene, "instruction": instruction_of(result),
                 "verdict": result.verdict, "executed": result.executed,
                 "task_complete": result.task_complete, "at": round(time.time(), 3)}
        (directory / ABOUT).write_text(json.dumps(about))
        self._prune(mine)
        return self.session(browser, key)

    def _prune(self, mine: Path) -> None:
        with self._lock:
            for old in _by_age(mine.iterdir())[KEEP_PER_BROWSER:]:
                shutil.rmtree(old, ignore_errors=True)
            every = [s for b in self.root.iterdir() if b.is_dir() for s in b.iterdir()]
            for old in _by_age(every)[KEEP_IN_ALL:]:
                shutil.rmtree(old, ignore_errors=True)

    def path(self, browser: str, key: str, name: str) -> Path | None:
        """The file ``name`` of session ``key`` when ``browser`` ran it (a regular file, no
        link followed); None otherwise."""
        if not _PLAIN.match(key) or not _PLAIN.match(name) or name.startswith("."):
            return None
        path = self.root / browser_dir(browser) / key / name
        try:
            info = os.lstat(path)
        except OSError:
            return None
        return path if stat.S_ISREG(info.st_mode) else None

    def session(self, browser: str, key: str) -> dict | None:
        """The listing of one of ``browser``'s sessions; None when it has none of that name."""
        if not _PLAIN.match(key):
            return None
        directory = self.root / browser_dir(browser) / key
        try:
            about = json.loads((directory / ABOUT).read_text())
            entries = sorted(os.scandir(directory), key=lambda e: e.name)
        except (OSError, ValueError):
            return None
        files = [e for e in entries if not e.name.startswith(".")
                 and e.is_file(follow_symlinks=False)]
        return listing(key, [e.name for e in files],
                       {e.name: e.stat(follow_symlinks=False).st_size for e in files}, about)

    def sessions(self, browser: str) -> list[dict]:
        """``browser``'s past sessions, newest first."""
        mine = self.root / browser_dir(browser)
        if not mine.is_dir():
            return []
        found = (self.session(browser, d.name) for d in _by_age(mine.iterdir()))
        return [s for s in found if s is not None]


def _by_age(directories) -> list[Path]:
    """Directories, newest first."""
    dated = []
    for directory in directories:
        try:
            dated.append((directory.lstat().st_mtime, directory.name, directory))
        except OSError:
            continue
    return [d for _, _, d in sorted(dated, key=lambda t: (t[0], t[1]), reverse=True)]
