"""Recording an execution: a WebM video (VP8, through OpenCV) and a PNG of the last frame, always
under the robot's own directory, ``<state dir>/recordings/<run id>/``, and serving those files
back in chunks (``specrepair/robot/<cell>/v2/recording``), so that a client fills its ``--out`` itself.

Nothing from the bus names a path: a run id that is not a plain directory name is refused, and
only regular files directly in a run's directory are listed or read (no links followed).
The newest ``KEEP_RECORDINGS`` runs are kept; older ones are removed when a new one starts.
"""

from __future__ import annotations

import contextlib
import hashlib
import hmac
import logging
import os
import queue
import re
import shutil
import stat
import threading
from pathlib import Path

import cv2
import numpy as np

from common.messages import RECORDING_CHUNK_BYTES, RecordedFile, RecordingReply, RecordingRequest
from common.paths import state_dir

log = logging.getLogger(__name__)

VIDEO_FPS = 10.0
# VP8 in WebM: what every browser plays (Chromium and Firefox, without the system's codecs), and
# OpenCV writes it with no dependency more. Measured by ``bench sim`` with recording (sorting-02,
# 301 frames of 960x720): VP8 24.8 ms a frame, 1.6 MB, 15 s of CPU for the run; H.264 through
# PyAV (``av``, a 30 MB wheel) 13.4 ms a frame, 0.3 MB, 11.6 s; both meet the 2x real-time goal.
# OpenCV's ``mp4v`` (MPEG-4 part 2, 5.8 ms) is played by no browser.
VIDEO_SUFFIX = ".webm"
VIDEO_FOURCC = "VP80"
KEEP_RECORDINGS = 50
MAX_FILES = 64
_PLAIN_NAME = re.compile(r"^[A-Za-z0-9_-][A-Za-z0-9_.-]{0,127}$")


class RecordingError(ValueError):
    """A recording that cannot be made or read; the message says which and why."""


def default_root() -> Path:
    return state_dir() / "recordings"


def run_directory(root: Path, run_id: str) -> Path:
    """The directory of ``run_id``'s recording under ``root``; RecordingError if the id is not
    a plain name (no separators, no leading dot)."""
    if not _PLAIN_NAME.match(run_id):
        raise RecordingError(f"run id {run_id!r} cannot name a recording")
    return root / run_id


def prune(root: Path, keep: int = KEEP_RECORDINGS) -> list[str]:
    """Remove all but the ``keep`` newest run directories under ``root``; their names."""
    try:
        runs = [p for p in root.iterdir() if p.is_dir() and not p.is_symlink()]
    except FileNotFoundError:
        return []
    runs.sort(key=lambda p: p.stat().st_mtime, reverse=True)
    removed = []
    for old in runs[keep:]:
        shutil.rmtree(old, ignore_errors=True)
        removed.append(old.name)
    return removed


def list_files(root: Path, run_id: str) -> list[RecordedFile]:
    """The regular files of ``run_id``'s recording, by name."""
    directory = run_directory(root, run_id)
    if directory.is_symlink() or not directory.is_dir():
        raise RecordingError(f"no recording of run {run_id!r}")
    files = []
    for entry in sorted(os.scandir(directory), key=lambda e: e.name):
        if _PLAIN_NAME.match(entry.name) and entry.is_file(follow_symlinks=False):
            files.append(RecordedFile(name=entry.name, size=entry.stat(follow_symlinks=False).st_size))
    return files[:MAX_FILES]


def read_chunk(root: Path, run_id: str, name: str, offset: int,
               limit: int = RECORDING_CHUNK_BYTES) -> RecordingReply:
    """Up to ``limit`` bytes of one file of ``run_id``'s recording, from ``offset``."""
    directory = run_directory(root, run_id)
    if not _PLAIN_NAME.match(name):
        raise RecordingError(f"{name!r} is not a file of a recording")
    if directory.is_symlink():
        raise RecordingError(f"no recording of run {run_id!r}")
    try:
        fd = os.open(directory / name, os.O_RDONLY | os.O_NOFOLLOW)
    except OSError:
        raise RecordingError(f"run {run_id!r} has no recorded file {name!r}") from None
    with os.fdopen(fd, "rb") as file:
        info = os.fstat(file.fileno())
        if not stat.S_ISREG(info.st_mode):
            raise RecordingError(f"run {run_id!r} has no recorded file {name!r}")
        if offset > info.st_size:
            raise RecordingError(f"offset {offset} is past the end of {name} "
                                 f"({info.st_size} bytes)")
        file.seek(offset)
        data = file.read(limit)
    return RecordingReply(run_id=run_id, name=name, offset=offset, size=info.st_size, data=data)


OWNER_FILE = ".owner"   # the SHA-256 of the session's token (a leading dot: never served)


def check_token(root: Path, run_id: str, token: str | None) -> None:
    """RecordingError unless ``token`` is the token of the session ``run_id`` was recorded
    for (a run recorded for a session without one is served to anyone who may ask)."""
    directory = run_directory(root, run_id)
    try:
        fd = os.open(directory / OWNER_FILE, os.O_RDONLY | os.O_NOFOLLOW)
    except FileNotFoundError:
        return
    except OSError:
        raise RecordingError(f"no recording of run {run_id!r}") from None
    with os.fdopen(fd, "rb") as file:
        owner = file.read(200).decode("ascii", "replace").strip()
    given = hashlib.sha256(token.encode()).hexdigest() if token else ""
    if not hmac.compare_digest(given, owner):
        # the same answer as for no recording at all: a stranger learns nothing of the run
        raise RecordingError(f"no recording of run {run_id!r} for this session's token")


def answer(root: Path, request: RecordingRequest) -> RecordingReply:
    """What ``specrepair/robot/<cell>/v2/recording`` answers: the listing, or one chunk (only with
    the token of the session the run was recorded for, ``check_token``)."""
    check_token(root, request.run_id, request.token)
    if request.name is None:
        return RecordingReply(run_id=request.run_id, files=list_files(root, request.run_id))
    return read_chunk(root, request.run_id, request.name, request.offset)


class Recorder:
    """Writes RGB frames to ``<out_dir>/<name>.webm``; ``close()`` writes ``<name>.png`` too.

    Frames are converted and encoded on a thread of the recorder's own (OpenCV lets go of the
    interpreter while it encodes), so that the simulation runs on meanwhile; at most
    ``QUEUED_FRAMES`` wait, beyond that ``add`` waits for the encoder: no frame is dropped.
    """

    QUEUED_FRAMES = 8

    def __init__(self, out_dir: str | Path, name: str, width: int, height: int,
                 fps: float = VIDEO_FPS) -> None:
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.video_path = self.out_dir / f"{name}{VIDEO_SUFFIX}"
        self.png_path = self.out_dir / f"{name}.png"
        self.fps = fps
        self.size = (width, height)
        self._writer = cv2.VideoWriter(str(self.video_path),
                                       cv2.VideoWriter_fourcc(*VIDEO_FOURCC), fps, (width, height))
        if not self._writer.isOpened():
            raise OSError(f"OpenCV cannot write a {VIDEO_FOURCC} video to {self.video_path}")
        self._last: np.ndarray | None = None
        self._error: BaseException | None = None
        self._queue: queue.Queue[np.ndarray | None] = queue.Queue(self.QUEUED_FRAMES)
        self._thread = threading.Thread(target=self._encode, name=f"encode {name}", daemon=True)
        self._thread.start()
        self.frames = 0

    def add(self, rgb: np.ndarray) -> None:
        """Queue one (height, width, 3) RGB frame; the recorder keeps it (do not change it)."""
        if self._error is not None:
            raise OSError(f"encoding {self.video_path.name} failed: {self._error}")
        if self._thread is None:
            raise ValueError(f"the recording {self.video_path.name} is closed")
        if rgb.shape != (self.size[1], self.size[0], 3):
            raise ValueError(f"a frame of {rgb.shape[1]}x{rgb.shape[0]} in a video of "
                             f"{self.size[0]}x{self.size[1]}")
        self._last = rgb
        self._queue.put(rgb)
        self.frames += 1

    def _encode(self) -> None:
        while (rgb := self._queue.get()) is not None:
            if self._error is None:
                try:
                    self._writer.write(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
                except Exception as exc:  # noqa: BLE001 - reported by add and close
                    self._error = exc

    def close(self) -> None:
        """Encode what is queued, finish the file and write the PNG of the last frame."""
        if self._thread is None:
            return
        self._queue.put(None)
        self._thread.join()
        self._thread = None
        self._writer.release()
        if self._last is not None:
            cv2.imwrite(str(self.png_path), cv2.cvtColor(self._last, cv2.COLOR_RGB2BGR))
        if self._error is not None:
            raise OSError(f"encoding {self.video_path.name} failed: {self._error}")
        log.info("recorded %d frames to %s", self.frames, self.video_path)


def start_recording(root: Path, run_id: str, width: int, height: int,
                    token_hash: str | None = None) -> Recorder:
    """A Recorder for ``run_id`` in its own directory under ``root`` (0700), after pruning
    old runs, keeping ``token_hash`` (the session's token's SHA-256) as the run's owner;
    RecordingError if it cannot be made."""
    directory = run_directory(root, run_id)
    try:
        root.mkdir(mode=0o700, parents=True, exist_ok=True)
        prune(root, KEEP_RECORDINGS - 1)
        if directory.is_symlink():
            directory.unlink()
        with contextlib.suppress(FileExistsError):
            directory.mkdir(mode=0o700)
        owner = directory / OWNER_FILE
        with contextlib.suppress(FileNotFoundError):
            owner.unlink()  # (a run id used again: the new session owns it)
        if token_hash is not None:
            fd = os.open(owner, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
            with os.fdopen(fd, "w") as file:
                file.write(token_hash)
        return Recorder(directory, run_id, width, height)
    except OSError as exc:
        raise RecordingError(f"cannot record run {run_id!r}: {exc}") from None
