"""Copying a run's recording from the robot into ``--out``: the robot writes only under its own
directory and serves the files on ``specrepair/robot/<cell>/v2/recording``; the command line asks for
the list, then each file in chunks, and writes them itself."""

from __future__ import annotations

from pathlib import Path

from common import keys
from common.client import BusClient, BusError
from common.messages import RecordingReply, RecordingRequest

MAX_FILE_BYTES = 2 * 1024 ** 3   # far above a 300 s run's video; a bound on what is written
CHUNK_TIMEOUT_S = 30.0


class RecordingUnavailable(RuntimeError):
    """The recording could not be fetched; the message says why."""


def fetch_recording(client: BusClient, run_id: str, out, *, token: str | None = None,
                    cell: str | None = None) -> list[Path]:
    """Copy every file of ``run_id``'s recording into ``out`` (a directory's path or a
    ``common.files.OutputDirectory``: nothing in the way is opened or followed) from the robot
    of ``cell`` (the session's, ``SessionResult.cell``; default c1); the paths written."""
    key = keys.at(keys.RECORDING, cell or keys.DEFAULT_CELL)
    from common.files import OutputDirectory
    if not isinstance(out, OutputDirectory):
        with OutputDirectory(out, create=False) as directory:
            return fetch_recording(client, run_id, directory, token=token, cell=cell)
    try:
        listing: RecordingReply = client.request(
            key, RecordingRequest(run_id=run_id, token=token),
            timeout=CHUNK_TIMEOUT_S)
    except BusError as exc:
        raise RecordingUnavailable(f"the robot did not list the recording of {run_id}: "
                                   f"{exc}") from None
    written = []
    for entry in listing.files:
        if entry.size > MAX_FILE_BYTES:
            raise RecordingUnavailable(f"{entry.name} is {entry.size} bytes, more than "
                                       f"{MAX_FILE_BYTES}")
        written.append(_fetch_file(client, key, run_id, entry.name, out, token))
    return written


def _fetch_file(client: BusClient, key: str, run_id: str, name: str, out,
                token: str | None) -> Path:
    with out.open(name) as file:  # a plain name (the message type allows no separator)
        offset = 0
        while True:
            try:
                chunk: RecordingReply = client.request(
                    key, RecordingRequest(run_id=run_id, name=name, offset=offset,
                                                     token=token),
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
    return out.path / name
