"""``specrepair session``: one whole interaction with the running dialog service (or a local
stack started for the duration), answered from the command line or at the terminal.

``--answer TEXT`` may be given several times: the answers are used in order, one for each
question the robot asks (a which-question, "Which blue cube do you mean: ...?", or a yes/no
question), and the last one is used again for every question after it. ``ask`` answers at the
terminal; ``--answer yes`` alone answers yes to everything. Exit status: ``exit_status``.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
from pathlib import Path
from typing import Iterator

from common.client import BusClient, Unreachable
from common.config import BusConfigError
from common.conversation import (Conversation, DialogLost, DialogUnavailable, NoAnswer, Question,
                                 Session, outcome, result_document)
from common.messages import MAX_TEXT_CHARS, SessionResult
from services.cli.errors import CommandError
from common.recordings import RecordingUnavailable, fetch_recording
from common.session_files import OUT_FILES, write_outputs
from services.cli.output import (add_bus_arguments, print_json, read_line, scene_argument,
                                 terminal_text)

DEFAULT_TIMEOUT_S = 900.0
ASK = "ask"
MAX_ANSWER_CHARS = 2_000


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "session", help="one whole interaction: instruction, questions, execution",
        description="Send an instruction to the dialog service, answer its questions "
                    "(--answer TEXT, repeatable, answers them in order; ask asks you), and "
                    "print the outcome.")
    parser.add_argument("--scene", required=True, metavar="S",
                        help="a built-in scene's name or a scene file's path")
    parser.add_argument("--instruction", required=True, metavar="TEXT")
    parser.add_argument("--answer", action="append", metavar="TEXT",
                        help="the answer to the next question: yes, no, the answer to a "
                             "which-question ('the one on your left'), or ask (at the "
                             "terminal); repeat it for later questions, the last one is used "
                             "for every question after it (default: ask)")
    parser.add_argument("--local", action="store_true",
                        help="start a local stack for the duration of the session")
    parser.add_argument("--no-execute", action="store_true",
                        help="stop at the controller; do not run it on the robot")
    parser.add_argument("--out", metavar="DIR", help="write transcript.json, "
                        "spec.structuredslugs, controller.json, controller.dot, report.html "
                        "(a page to read), the video and the final PNG")
    parser.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT_S,
                        help=f"seconds to wait for the whole session (default {DEFAULT_TIMEOUT_S:g})")
    parser.add_argument("--json", action="store_true", help="print the result as one JSON document")
    add_bus_arguments(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    scene_argument(args.scene)  # a one-line error for a bad one, before anything starts
    if not args.instruction.strip():
        raise CommandError("--instruction is empty")
    if len(args.instruction) > MAX_TEXT_CHARS:
        raise CommandError(f"--instruction has {len(args.instruction):,} characters, more than "
                           f"the {MAX_TEXT_CHARS:,} the robot takes")
    answers = Answers(args.answer or [ASK])
    deadline = time.monotonic() + args.timeout
    out_dir = _out_dir(args.out) if args.out else None
    with conversation(args, scene=args.scene, execute=not args.no_execute,
                      record=out_dir is not None, ask_again=False) as talk:
        session = start(lambda: talk.instruct(args.instruction, wait_s=wait_s(args)))
        with session:
            show = shown_on(sys.stderr if args.json else sys.stdout)
            show(f"you: {args.instruction}")
            result = converse(session, answers, args.timeout, show)
        if out_dir is not None:
            within(deadline, f"writing --out {args.out}",
                   lambda: save_outputs(talk.client, result, out_dir, show,
                                        token=session.link.token), timeout=args.timeout)
    if args.json:
        print_json(result_document(result))
    return exit_status(result, execute=not args.no_execute)


def exit_status(result: SessionResult, *, execute: bool = True, prog: str = "session") -> int:
    """The session's exit status (``common.conversation.outcome``: 0 done, 2 not understood or
    not accepted, 1 a failure of the system); the reason goes to stderr."""
    ended = outcome(result, execute=execute)
    if ended.status:
        print(f"specrepair {prog}: {terminal_text(ended.reason, one_line=True)}",
              file=sys.stderr)
    return ended.status


def shown_on(stream):
    """A function that prints one line of the session on ``stream``: the user's and the
    robot's words are shown as text, never acted on by the terminal (``terminal_text``)."""
    return lambda line: print(terminal_text(line, one_line=True), file=stream)


def wait_s(args: argparse.Namespace) -> float:
    """How long to wait for the dialog to listen: longer on a stack just started."""
    return 30.0 if args.local else 10.0


def start(open_session) -> Session:
    """``open_session()``, with no dialog listening a one-line error (status 1)."""
    try:
        return open_session()
    except DialogUnavailable as exc:
        raise CommandError(str(exc), status=1) from None


@contextlib.contextmanager
def conversation(args: argparse.Namespace, **options) -> Iterator[Conversation]:
    """A conversation with the running stack (``--connect``), or with a local stack started
    for the duration (``--local``); a failure to reach or start either is one line."""
    from common.stack import StackError

    with contextlib.ExitStack() as resources:
        try:
            if args.local:  # beside any detached stack, untouched by down
                talk = resources.enter_context(Conversation.local(
                    progress=lambda line: print(line, file=sys.stderr, flush=True), **options))
            else:
                talk = resources.enter_context(Conversation.connect(args.connect, **options))
        except BusConfigError as exc:
            raise CommandError(str(exc)) from None
        except Unreachable as exc:
            raise CommandError(f"cannot reach the bus ({exc}); is the stack up?",
                               status=1) from None
        except StackError as exc:
            raise CommandError(f"cannot start a local stack: {exc}", status=1) from None
        yield talk


class Answers:
    """The ``--answer`` values: one for each question in order, the last one repeated;
    ``ask`` asks at the terminal."""

    def __init__(self, given: list[str]):
        self.given = [" ".join(a.split()) for a in given]
        for answer in self.given:
            if not answer:
                raise CommandError("--answer is empty")
            if len(answer) > MAX_ANSWER_CHARS:
                raise CommandError(f"--answer {answer[:40]!r}... is longer than "
                                   f"{MAX_ANSWER_CHARS} characters")
        self.used = 0

    def next(self, question: Question) -> str:
        """The answer to ``question``."""
        answer = self.given[min(self.used, len(self.given) - 1)]
        self.used += 1
        return _ask(question) if answer.lower() == ASK else answer


def converse(session: Session, answers: Answers, timeout: float, show) -> SessionResult:
    """Answer the robot's questions until the session is finished; its result."""
    try:
        for event in session.events(within=timeout):
            show(f"robot: {event.text}")
            if isinstance(event, Question):
                reply = answers.next(event)
                show(f"you: {reply}")
                session.answer(reply)
    except NoAnswer as exc:
        raise CommandError(str(exc), status=1) from None
    except DialogLost as exc:
        raise CommandError(str(exc), status=1) from None
    return session.result


def _ask(question: Question) -> str:
    """The answer typed at the terminal: to a which-question in the user's words, else yes/no."""
    which = question.which
    while True:
        print(f"{terminal_text(question.text, one_line=True)}{'' if which else ' [yes/no]'} ",
              end="", file=sys.stderr, flush=True)
        line = read_line()
        if not line:
            raise CommandError("no answer on standard input (use --answer TEXT)", status=1)
        if line.strip() or not which:  # an empty reply to a yes/no question is unclear
            return line.strip() or "unclear"




def _out_dir(path: str) -> Path:
    """``--out DIR``, made if missing and checked before the session starts: nothing but a
    regular file in the way of the files it will hold (status 2, one line)."""
    from common.files import InTheWay, OutputDirectory, OutputFileError, refuse_planted_links
    try:
        refuse_planted_links(Path(path))   # (before resolving: a planted link is not followed)
        out = Path(path).resolve()
        with OutputDirectory(out) as directory:
            directory.check_in_the_way(*OUT_FILES)
    except InTheWay as exc:
        raise CommandError(f"--out: {exc}") from None
    except OutputFileError as exc:
        raise CommandError(f"--out: {exc}", status=1) from None
    return out


def within(deadline: float, what: str, work, *, timeout: float) -> None:
    """Run ``work()`` and return once it is done, or fail (status 1) at ``deadline`` whatever
    it is waiting for (a file system that does not answer): ``--timeout`` bounds the session,
    its files included. ``work``'s own CommandError or OSError is raised here."""
    import threading

    failure: list[BaseException] = []

    def run() -> None:
        try:
            work()
        except BaseException as exc:  # handed to the caller's thread
            failure.append(exc)

    thread = threading.Thread(target=run, name="session-out", daemon=True)
    thread.start()
    thread.join(max(0.0, deadline - time.monotonic()))
    if thread.is_alive():
        raise CommandError(f"{what} did not finish within the --timeout of {timeout:g} s",
                           status=1)
    if failure:
        raise failure[0]


def save_outputs(client: BusClient, result: SessionResult, out: Path, show, *,
                 token: str | None = None) -> None:
    """The recording (when the run made one; fetched with the session's ``token``) and the
    session's files, into ``out``."""
    from common.files import InTheWay, OutputDirectory, OutputFileError
    try:
        with OutputDirectory(out) as directory:
            directory.check_in_the_way(*OUT_FILES)
            if result.executed and result.run_id:
                copy_recording(client, result.run_id, directory, show, token=token,
                               cell=result.cell)
            write_outputs(result, directory, show)
    except InTheWay as exc:
        raise CommandError(f"--out: {exc}") from None
    except OutputFileError as exc:
        raise CommandError(f"--out: {exc}", status=1) from None


def copy_recording(client: BusClient, run_id: str, out, show, *,
                   token: str | None = None, cell: str | None = None) -> None:
    """The run's video and final PNG, from the robot's own directory into ``out`` (an
    ``OutputDirectory``)."""
    try:
        fetch_recording(client, run_id, out, token=token, cell=cell)
    except RecordingUnavailable as exc:
        show(f"note: no recording copied: {exc}")
