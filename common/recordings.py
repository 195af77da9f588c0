"""Copying a run's recording from the robot into ``--out``: the robot writes only under its own
directory and serves the files on ``specrepair/robot/v1/recording``; the command line asks for
the list, then each file in chunks, and writes them itself."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

from common import keys
from common.client import BusClient, BusError
from common.messages import RecordingReply, RecordingRequest

MAX_FILE_BYTES = 2 * 1024 ** 3   # far above a 300 s run's video; a bound on what is written
CHUNK_TIMEOUT_S = 30.0


class RecordingUnavailable(RuntimeError):
    """The recording could not be fetched; the message says why."""


def fetch_recording(client: BusClient, run_id: str, out: Path) -> list[Path]:
    """Copy every file of ``run_id``'s recording into ``out``; the paths written."""
    try:
        listing: RecordingReply = client.request(
            keys.RECORDING, RecordingRequest(run_id=run_id), timeout=CHUNK_TIMEOUT_S)
    except BusError as exc:
        raise RecordingUnavailable(f"the robot did not list the recording of {run_id}: "
                                   f"{exc}") from None
    written = []
    for entry in listing.files:
        if entry.size > MAX_FILE_BYTES:
            raise RecordingUnavailable(f"{entry.name} is {entry.size} bytes, more than "
                                       f"{MAX_FILE_BYTES}")
        written.append(_fetch_file(client, run_id, entry.name, out))
    return written


def _fetch_file(client: BusClient, run_id: str, name: str, out: Path) -> Path:
    fd, tmp = tempfile.mkstemp(prefix=f".{name}.", dir=out)
    try:
        with os.fdopen(fd, "wb") as file:
            offset = 0
            while True:
                try:
                    chunk: RecordingReply = client.request(
                        keys.RECORDING, RecordingRequest(run_id=run_id, name=name, offset=offset),
                        timeout=CHUNK_TIMEOUT_S)
                except BusError as exc:
                    raise RecordingUnavailable(f"the robot did not send {name}: {exc}") from None
                if chunk.name != name or chunk.offset != offset:
                    raise RecordingUnavailable(f"the robot answered for {chunk.name} at "
                                               f"{chunk.offset}, not {name} at {offset}")
                if chunk.size > MAX_FILE_BYTES:
                    raise RecordingUnavailable(f"{name} grew past {MAX_FILE_BYTES} bytes")
                file.write(chunk.data)
                offset += len(chunk.data)
                if offset >= chunk.size or not chunk.data:
                    break
        os.chmod(tmp, 0o644)
        path = out / name  # a plain name (the message type allows no separator)
        os.replace(tmp, path)
        return path
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
