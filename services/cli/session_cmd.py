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
import json
import queue
import sys
import time
from pathlib import Path
from typing import Iterator

import msgspec

from common.client import BusClient, Unreachable
from common.config import BusConfigError, client_config
from common.credentials import CLI
from common.messages import MAX_TEXT_CHARS, Say, SessionResult
from common.scenes import builtin_scene_names
from services.cli.errors import CommandError
from services.cli.output import add_bus_arguments, print_json, scene_argument
from services.cli.recordings import RecordingUnavailable, fetch_recording
from services.dialog.answers import cancels
from services.dialog.client import DialogClient, DialogLost, DialogUnavailable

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
    scene = scene_argument(args.scene)
    if not args.instruction.strip():
        raise CommandError("--instruction is empty")
    if len(args.instruction) > MAX_TEXT_CHARS:
        raise CommandError(f"--instruction has {len(args.instruction):,} characters, more than "
                           f"the {MAX_TEXT_CHARS:,} the robot takes")
    answers = Answers(args.answer or [ASK])
    out_dir = _out_dir(args.out) if args.out else None
    with bus(args) as client, DialogClient(client) as dialog:
        try:
            dialog.wait_for_dialog(timeout=10.0 if not args.local else 30.0)
        except DialogUnavailable as exc:
            raise CommandError(str(exc), status=1) from None
        by_name = args.scene in builtin_scene_names()
        dialog.utter(args.instruction, scene=args.scene if by_name else None,
                     world=None if by_name else scene, execute=not args.no_execute,
                     record=out_dir is not None, ask_again=False)
        show = (lambda line: print(line, file=sys.stderr)) if args.json else print
        show(f"you: {args.instruction}")
        result = converse(dialog, answers, args.timeout, show)
        if out_dir is not None and result.executed and result.run_id:
            copy_recording(client, result.run_id, out_dir, show)
    if out_dir is not None:
        write_outputs(result, out_dir, show)
    if args.json:
        print_json(session_document(result))
    return exit_status(result, execute=not args.no_execute)


def exit_status(result: SessionResult, *, execute: bool = True, prog: str = "session") -> int:
    """The same statuses as every command: 0 when the task was done (with ``--no-execute``,
    when a plan was found); 2 when the robot could not understand or accept the instruction
    (not understood, called off, impossible as stated); 1 when the system failed (a service
    lost or out of time, a run that did not finish the task). The reason goes to stderr."""
    def fail(status: int, reason: str) -> int:
        print(f"specrepair {prog}: {reason}", file=sys.stderr)
        return status
    last = next((t.text for t in reversed(result.transcript) if t.speaker == "robot"
                 and t.text != "The session is over."), "no reason given")
    if result.problems:
        return fail(2, f"the instruction was not understood: "
                       f"{'; '.join(' '.join(p.split()) for p in result.problems)}")
    if result.verdict is None and result.clarifications \
            and cancels(result.clarifications[-1].answer):
        asked = result.clarifications[-1]
        return fail(2, f"called off when asked which one {asked.phrase!r} meant "
                       f"({asked.answer!r}); nothing was done")
    if result.verdict is None:
        return fail(1, f"the session failed: {last}")
    if result.verdict != "realizable":
        return fail(2, f"the instruction cannot be carried out as it stands ({result.verdict}): "
                       f"{last}")
    if not execute or result.task_complete:
        return 0
    if not result.executed:
        return fail(1, f"the plan was not run: {last}")
    return fail(1, f"the task was not completed: {last}")


@contextlib.contextmanager
def bus(args: argparse.Namespace) -> Iterator[BusClient]:
    """A client of the running stack, or of a local stack started for the duration."""
    if not args.local:
        try:
            config = client_config(args.connect, identity=CLI)
        except BusConfigError as exc:
            raise CommandError(str(exc)) from None
        try:
            with BusClient(config) as client:
                yield client
        except Unreachable as exc:
            raise CommandError(f"cannot reach the bus ({exc}); is the stack up?",
                               status=1) from None
        return
    from common.stack import StackError, local_stack

    with contextlib.ExitStack() as resources:
        try:  # beside any detached stack, untouched by down
            stack = resources.enter_context(local_stack(
                progress=lambda line: print(line, file=sys.stderr, flush=True)))
        except StackError as exc:
            raise CommandError(f"cannot start a local stack: {exc}", status=1) from None
        yield resources.enter_context(stack.client())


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

    def next(self, say: Say) -> str:
        """The answer to the question ``say`` asks."""
        answer = self.given[min(self.used, len(self.given) - 1)]
        self.used += 1
        return _ask(say) if answer.lower() == ASK else answer


def converse(dialog: DialogClient, answers: Answers, timeout: float, show) -> SessionResult:
    """Answer the robot's questions until it says ``done``; the session's result."""
    deadline = time.monotonic() + timeout
    while True:
        remaining = deadline - time.monotonic()
        try:
            say: Say = dialog.next_say(timeout=max(0.1, remaining))
        except queue.Empty:
            raise CommandError(f"the session did not end within {timeout:g} s", status=1) from None
        except DialogLost as exc:
            raise CommandError(str(exc), status=1) from None
        show(f"robot: {say.text}")
        if say.kind == "done":
            if say.result is None:
                raise CommandError("the dialog ended the session without a result", status=1)
            return say.result
        if say.kind == "prompt":
            reply = answers.next(say)
            show(f"you: {reply}")
            dialog.utter(reply)


def _ask(say: Say) -> str:
    """The answer typed at the terminal: to a which-question in the user's words, else yes/no."""
    which = say.clarification is not None
    while True:
        print(f"{say.text}{'' if which else ' [yes/no]'} ", end="", file=sys.stderr, flush=True)
        line = sys.stdin.readline()
        if not line:
            raise CommandError("no answer on standard input (use --answer TEXT)", status=1)
        if line.strip() or not which:  # an empty reply to a yes/no question is unclear
            return line.strip() or "unclear"


def session_document(result: SessionResult) -> dict:
    """The JSON of ``specrepair session`` (docs/cli.md)."""
    return {
        "session_id": result.session_id,
        "transcript": msgspec.to_builtins(result.transcript),
        "prompts": msgspec.to_builtins(result.prompts),
        "verdict": result.verdict,
        "spec": result.spec,
        "executed": result.executed,
        "task_complete": result.task_complete,
        "final_world": msgspec.to_builtins(result.final_world) if result.final_world else None,
        "problems": list(result.problems),
        "clarifications": msgspec.to_builtins(result.clarifications),
    }


def _out_dir(path: str) -> Path:
    out = Path(path).resolve()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CommandError(f"cannot create --out {path}: {exc}") from None
    return out


def copy_recording(client: BusClient, run_id: str, out: Path, show) -> None:
    """The run's video and final PNG, from the robot's own directory into ``out``."""
    try:
        fetch_recording(client, run_id, out)
    except RecordingUnavailable as exc:
        show(f"note: no recording copied: {exc}")


def write_outputs(result: SessionResult, out: Path, show) -> list[Path]:
    """transcript.json, spec.structuredslugs, controller.json and controller.dot (the whole
    controller), and report.html (``services.cli.report``), beside the recording's video and
    final PNG (copied from the robot by ``copy_recording``)."""
    from services.cli.report import controller_file, session_page

    written = [out / "transcript.json", out / "spec.structuredslugs"]
    written[0].write_text(json.dumps(session_document(result), indent=1) + "\n")
    written[1].write_text(result.spec)
    if result.controller is not None:
        path = out / "controller.json"
        path.write_bytes(msgspec.json.format(msgspec.json.encode(result.controller)) + b"\n")
        written.append(path)
        path = out / "controller.dot"
        path.write_text(controller_file(result))
        written.append(path)
    media = sorted(p.name for p in out.iterdir() if p.suffix in (".mp4", ".png", ".gif"))
    if result.executed and not media:
        show(f"note: the robot wrote no video or PNG into {out}")
    report = out / "report.html"
    report.write_text(session_page(result, media=media))
    written.append(report)
    show(f"wrote {', '.join(p.name for p in written + [out / m for m in media])} in {out}")
    return written
