"""``specrepair chat``: talk to the dialog service by text or speech.

The robot opens by saying what it sees ("I see a red cube on my left, two blue cubes, and two
open bins."). Each instruction goes on in the world the last one left; the scene (``--scene``)
is loaded once, and again when you say "start over" or "reset the table".

Shows (and, when there is a sound output device, plays) what the robot says; instructions and
answers are typed, or spoken: ``--wav F`` sends a recording as the first instruction, ``--mic``
records each utterance from the microphone (press Enter, speak; the recording ends by itself
after a pause, by voice activity detection, or at ``--seconds`` at the latest). A line is read
whenever the robot waits for one; after a session ends a new one starts with the next
instruction; an empty line, "quit" or end of input stops. Exit status: ``Chat.run``.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import queue
import signal
import sys
import threading
import time
import wave
from collections.abc import Iterable, Iterator

from common.conversation import (Conversation, DialogUnavailable, Finished, NoAnswer, Question,
                                 Session)
from common.messages import SessionResult
from services.cli.errors import CommandError
from services.cli.output import (MAX_WAV_BYTES, add_bus_arguments, read_input, read_line,
                                 scene_argument, terminal_text)
from services.cli.session_cmd import conversation, exit_status, start, wait_s

RECORD_RATE = 16_000
SILENCE_S = 900.0  # the robot says something at least this often while a session is open
WAIT_SLICE_S = 0.2  # a Ctrl-C noted while chat waits is acted on within this


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("chat", help="talk to the robot by text or speech")
    parser.add_argument("--scene", metavar="S", help="a built-in scene's name or a scene file")
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--mic", action="store_true", help="speak instructions and answers")
    source.add_argument("--wav", metavar="F", help="a recording of the first instruction")
    parser.add_argument("--seconds", type=float, default=15.0,
                        help="the longest a --mic recording lasts (default 15); it ends by "
                             "itself after a pause")
    parser.add_argument("--local", action="store_true",
                        help="start a local stack for the duration")
    parser.add_argument("--quiet", action="store_true", help="show the robot's words only")
    add_bus_arguments(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.scene:
        scene_argument(args.scene)  # a one-line error for a bad one, before anything starts
    first_audio = _read_wav(args.wav) if args.wav else None
    if args.mic:
        _check_microphone()
    player = None if args.quiet else Player.if_available()
    with conversation(args, scene=args.scene, prefix="chat") as talk:
        chat = Chat(talk, player, args)
        try:
            return chat.run(first_audio)
        except DialogUnavailable as exc:  # none listening, or lost during the session
            raise CommandError(str(exc), status=1) from None


class Chat:
    def __init__(self, talk: Conversation, player, args):
        self.talk, self.player, self.args = talk, player, args

    def run(self, first_audio: bytes | None) -> int:
        """Sessions, one after the other, until the user stops; the exit status is the last
        session's (as ``specrepair session`` gives it), 2 when input ended in the middle of
        one, 0 when none was started. The first one opens with what the robot sees."""
        status, instructed = 0, False
        session = start(lambda: self.talk.look(wait_s=wait_s(self.args)))
        audio = first_audio
        while True:
            with session:
                result = self.converse(session, audio, instructed=instructed)
            audio, instructed = None, True
            if result is None:
                if not self._instructed:
                    return status
                print("specrepair chat: input ended before the session did; nothing more was done",
                      file=sys.stderr)
                return 2
            status = exit_status(result, prog="chat")
            heard = self._instruction()
            if heard is None:
                return status
            text, recording = heard
            session = start(lambda: self.talk.instruct(text, audio_wav=recording,
                                                       wait_s=wait_s(self.args)))

    def _instruction(self) -> tuple[str | None, bytes | None] | None:
        """The next instruction, typed or spoken (text or WAV); None when the user stops."""
        if self.args.mic:
            print("you> (press Enter, then speak; end of input stops) ", end="", flush=True)
            if not read_line():
                return None
            return None, record(self.args.seconds)
        text = self._input("you> ")
        return None if text is None else (text, None)

    def converse(self, session: Session, audio: bytes | None, *,
                  instructed: bool) -> SessionResult | None:
        """Until the session is finished: its result, or None if the user stopped first. A
        line is read whenever the robot waits for one (a question, "tell me again", "tell me
        what to do first"), and only then; ``audio``, a first instruction already recorded.
        Ctrl-C while the robot works stops its run (``Session.stop``); a second one ends.
        Ctrl-C is noted, never raised, while chat waits for the robot and shows what it said
        (``HeldInterrupts``): it is acted on at the wait, wherever it came; at a prompt, or
        while the microphone records, it ends chat as anywhere else."""
        self._instructed = instructed
        with HeldInterrupts() as held:
            return self._converse(session, audio, held)

    def _converse(self, session: Session, audio: bytes | None,
                  held: "HeldInterrupts") -> SessionResult | None:
        stopping = False
        while True:
            try:
                event = self._next_event(session, held)
            except KeyboardInterrupt:
                # Ctrl-C while the robot works stops its run (the arm left where it is); with
                # none going the robot says "Nothing is running."; once more ends chat
                if stopping:
                    raise
                stopping = True
                session.stop()
                print("specrepair chat: stopping the robot (Ctrl-C again ends chat)",
                      file=sys.stderr, flush=True)
                continue
            except NoAnswer:
                raise CommandError(f"the robot has been silent for {SILENCE_S / 60:g} minutes; "
                                   f"stopping", status=1) from None
            if event.heard is not None:   # the first answer to a recording: what was heard
                print(f"(heard: {terminal_text(event.heard, one_line=True) or 'nothing'})",
                      flush=True)
            print(f"robot: {terminal_text(event.text, one_line=True)}", flush=True)
            if self.player is not None and event.wav:
                self.player.play(event.wav)
            if isinstance(event, Finished):
                return event.result
            if not event.awaiting_reply:
                continue
            with held.released():   # Ctrl-C at a prompt, or while recording, ends chat
                if audio is not None:
                    session.answer(audio_wav=audio)
                    audio, self._instructed = None, True
                elif not self._instructed and not isinstance(event, Question):
                    heard = self._instruction()  # the robot said what it sees: an instruction
                    if heard is None:
                        return None
                    session.answer(heard[0], audio_wav=heard[1])
                    self._instructed = True
                elif self.args.mic:
                    session.answer(audio_wav=record(self.args.seconds))
                else:
                    text = self._input("you> ")
                    if text is None:
                        return None
                    session.answer(text)

    @staticmethod
    def _next_event(session: Session, held: "HeldInterrupts"):
        """The session's next event, waited for in short slices so that a Ctrl-C noted by
        ``held`` is acted on within one (KeyboardInterrupt); NoAnswer after ``SILENCE_S``. A
        SIGINT may be taken by any thread of the process (Zenoh's), and Python runs its
        handler only when the main thread wakes: in one long wait that could be when the robot
        next spoke, "Done: the task is complete.", after the run it was meant to stop."""
        deadline = time.monotonic() + SILENCE_S
        while True:
            if held.take():
                raise KeyboardInterrupt
            left = deadline - time.monotonic()
            try:
                return session.next_event(timeout=min(WAIT_SLICE_S, max(0.0, left)))
            except NoAnswer:
                if left <= WAIT_SLICE_S:
                    raise

    def _input(self, prompt: str) -> str | None:
        print(prompt, end="", flush=True)
        line = read_line()
        if not line or line.strip().lower() in ("", "quit", "exit", "bye"):
            return None
        return line.strip()


class HeldInterrupts:
    """Ctrl-C (SIGINT) noted and not raised while held (``take`` tells whether one came), so
    that it lands where chat waits for the robot: raised anywhere else (in the middle of a line
    the robot printed while its arm moved, or between two lines) it would end chat instead of
    stopping the run. ``released`` gives Ctrl-C back for a while (at a prompt). Only in the
    main thread (elsewhere no handler can be set, and Ctrl-C is not delivered)."""

    def __init__(self):
        self.came = False
        self._previous = None

    def __enter__(self) -> "HeldInterrupts":
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._hold)
        return self

    def __exit__(self, *_exc) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None

    @contextlib.contextmanager
    def released(self) -> Iterator[None]:
        """Ctrl-C as it was before (KeyboardInterrupt) for the duration; held again after. One
        that came while held is raised at once: pressed while the robot asked, it is a Ctrl-C
        at the prompt."""
        if self.take():
            raise KeyboardInterrupt
        if self._previous is None:
            yield
            return
        signal.signal(signal.SIGINT, self._previous)
        try:
            yield
        finally:
            signal.signal(signal.SIGINT, self._hold)

    def _hold(self, _signum: int, _frame: object) -> None:
        self.came = True

    def take(self) -> bool:
        """Whether a Ctrl-C came while held; forgotten once told."""
        came, self.came = self.came, False
        return came


def _read_wav(path: str) -> bytes:
    data = read_input(path, max_bytes=MAX_WAV_BYTES)
    try:
        with wave.open(io.BytesIO(data)):
            pass
    except (wave.Error, EOFError) as exc:
        raise CommandError(f"{path} is not a PCM WAV file ({exc})") from None
    return data


def _check_microphone() -> None:
    try:
        import sounddevice
        sounddevice.query_devices(kind="input")
    except Exception as exc:
        raise CommandError(f"--mic needs a sound input device: {exc}", status=1) from None


def record(seconds: float, source: Iterable[bytes] | None = None) -> bytes:
    """One utterance from the default microphone (or from ``source``, blocks of 16 kHz mono
    PCM), ended by voice activity detection or after ``seconds``, as WAV bytes."""
    from common.vad import wav_bytes
    from common.vad import VadSettings, capture

    print("(listening...)", file=sys.stderr, flush=True)
    settings = VadSettings(max_s=seconds)
    audio, reason = capture(source if source is not None else microphone(), settings)
    print(f"(done listening: {reason})", file=sys.stderr, flush=True)
    return wav_bytes(audio)


def microphone(block_s: float = 0.05) -> Iterator[bytes]:
    """Blocks of 16 kHz mono 16-bit PCM from the default input device, as they come."""
    import sounddevice

    with sounddevice.RawInputStream(samplerate=RECORD_RATE, channels=1, dtype="int16",
                                    blocksize=int(RECORD_RATE * block_s)) as stream:
        while True:
            data, _overflowed = stream.read(int(RECORD_RATE * block_s))
            yield bytes(data)


class Player:
    """Plays WAVs on the default output device, one after the other, without blocking."""

    def __init__(self):
        self._queue: queue.Queue[bytes] = queue.Queue()
        threading.Thread(target=self._loop, name="chat-player", daemon=True).start()

    @classmethod
    def if_available(cls) -> "Player | None":
        try:
            import sounddevice
            sounddevice.query_devices(kind="output")
        except Exception:
            return None
        return cls()

    def play(self, wav: bytes) -> None:
        self._queue.put(wav)

    def _loop(self) -> None:
        import numpy as np
        import sounddevice

        while True:
            data = self._queue.get()
            try:
                with wave.open(io.BytesIO(data)) as w:
                    rate = w.getframerate()
                    samples = np.frombuffer(w.readframes(w.getnframes()), dtype=np.int16)
                sounddevice.play(samples, rate)
                sounddevice.wait()
            except Exception:
                time.sleep(0.1)  # no sound this time; the text was shown
