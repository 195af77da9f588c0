"""People at ``specrepair chat``, as real processes of a running stack: what each one says comes
from a script on its stdin, and what the robot says is read from its stdout as it comes. Every
process is killed on leaving, whatever happened in between."""

from __future__ import annotations

import queue
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager


class Chat:
    """One ``specrepair chat --scene S --quiet`` on the stack at ``endpoint``."""

    def __init__(self, endpoint: str, env: dict, scene: str):
        self.process = subprocess.Popen(
            [sys.executable, "-m", "services.cli", "chat", "--scene", scene, "--quiet",
             "--connect", endpoint], env=dict(env, PYTHONUNBUFFERED="1"), text=True,
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        self.lines: list[str] = []  # what the robot said, in order ("robot: ..." without it)
        self._new: queue.Queue[str] = queue.Queue()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.process.stdout:
            for said in line.split("robot: ")[1:]:  # (after a "you> " prompt on the same line)
                self.lines.append(said.strip())
                self._new.put(said.strip())
        self._new.put("")  # end of output

    def until(self, starts: str, timeout: float = 300.0) -> str:
        """Wait for the robot to say a line starting with ``starts``; the line."""
        deadline = time.monotonic() + timeout
        for said in self.lines:
            if said.startswith(starts):
                return said
        while True:
            try:
                said = self._new.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                raise AssertionError(f"the robot did not say {starts!r} within {timeout:g} s; "
                                     f"it said {self.lines}") from None
            if said.startswith(starts):
                return said
            if said == "" and self.process.poll() is not None:
                raise AssertionError(f"chat ended (status {self.process.returncode}) before "
                                     f"the robot said {starts!r}; it said {self.lines}; "
                                     f"stderr: {self.process.stderr.read()}")

    def say(self, *lines: str) -> None:
        """Type ``lines`` (read one at a time, whenever the robot waits for one)."""
        self.process.stdin.write("".join(f"{line}\n" for line in lines))
        self.process.stdin.flush()

    def finish(self, timeout: float = 300.0) -> tuple[int, str]:
        """Its exit status and stderr, once it ended."""
        self.process.wait(timeout=timeout)
        self._reader.join(timeout=5)
        return self.process.returncode, self.process.stderr.read()


@contextmanager
def chats(endpoint: str, env: dict) -> Iterator[Callable[[str], Chat]]:
    """``start(scene)`` starts one more chat; every chat started is killed on leaving."""
    started: list[Chat] = []

    def start(scene: str) -> Chat:
        started.append(Chat(endpoint, env, scene))
        return started[-1]
    try:
        yield start
    finally:
        for chat in started:
            if chat.process.poll() is None:
                chat.process.kill()
            chat.process.wait(timeout=30)
            for stream in (chat.process.stdin, chat.process.stdout, chat.process.stderr):
                try:
                    stream.close()
                except (OSError, ValueError):
                    pass

