"""The ``specrepair`` command line.

Every command lives in a module ``services/cli/<name>_cmd.py`` with ``add_parser(subparsers)``,
which registers its sub-command(s) and sets ``func`` to a ``run(args) -> int``. The command line
is the one place allowed to import every service's pure core (docs/cli.md describes it).

Starting is kept cheap: ``COMMANDS`` names each command's module and its one-line help, so that
``specrepair --help`` imports no command module and ``specrepair NAME ...`` imports only NAME's
(a test checks the table against what the modules register). A command module imports what is
heavy (CUDD, Zenoh, MuJoCo, the grounder's model) inside the function that needs it. A
``*_cmd.py`` module not in the table still works: it is imported and registered on every start.
``specrepair synth`` is first offered to the resident solver (``services.cli.resident``),
before even argparse is imported.
"""

from __future__ import annotations

import os
import sys
TYPE_CHECKING = False  # (typing costs more to import than the rest of this module)

if TYPE_CHECKING:
    import argparse

# command -> (its module in services/cli, its one-line help), in the order --help lists them.
COMMANDS: dict[str, tuple[str, str]] = {
    "bench": ("bench_cmd", "performance benchmarks"),
    "chat": ("chat_cmd", "talk to the robot by text or speech"),
    "credentials": ("stack_cmd",
                    "make the stack's credentials (if missing) and show where they are"),
    "eval": ("eval_cmd", "evaluations (grounding)"),
    "ground": ("ground_cmd", "ground an instruction to a GR(1) spec"),
    "monitor": ("monitor_cmd", "print every message on the bus, decoded"),
    "perceive": ("perceive_cmd", "render a scene and run perception on the frame"),
    "session": ("session_cmd", "one whole interaction: instruction, questions, execution"),
    "sessions": ("sessions_cmd", "list the stored dialog sessions (or show one)"),
    "speak": ("speech_cmd", "text to a WAV file (Piper when installed, else espeak-ng via"
                            " pyttsx3)"),
    "listen": ("speech_cmd", "a WAV file to text (pocketsphinx with the packaged speech model,"
                             " or Vosk with VOSK_MODEL)"),
    "router": ("stack_cmd", "run a Zenoh router (the stack's hub)"),
    "scenes": ("scenes_cmd", "list the built-in scenes, or render one as a PNG"),
    "up": ("stack_cmd", "start the router and every service as processes"),
    "down": ("stack_cmd", "stop what 'specrepair up' started"),
    "status": ("stack_cmd", "which services are alive (status 0 only when all five are)"),
    "synth": ("synth_cmd", "check a GR(1) spec in slugs' format; optionally repair it"),
    "train": ("train_cmd", "train the grounding model and the speech model on the corpus"),
    "web": ("web_cmd", "serve the web page to talk to the robot"),
}


def command_modules() -> list[str]:
    """Every ``*_cmd`` module of this package, listed or not."""
    return sorted(name[:-3] for name in os.listdir(os.path.dirname(__file__))
                  if name.endswith("_cmd.py"))


def _global_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--log-level", default="WARNING",
                        choices=["DEBUG", "INFO", "WARNING", "ERROR"],
                        help="logging on stderr (default WARNING)")


def _command_named(argv: list[str]) -> str | None:
    """The command word of ``argv`` (after the global options), if any."""
    import argparse
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--log-level")
    pre.add_argument("command", nargs="?")
    try:
        known, _ = pre.parse_known_args(argv)
    except SystemExit:  # a malformed global option: the full parser reports it
        return None
    return known.command


# Parsers kept for reuse, by command (``keep_parser``): the resident solver makes the synth
# parser once and every child of it reuses it (making it again costs each child ~4 ms).
_KEPT: dict[str, argparse.ArgumentParser] = {}


def keep_parser(command: str) -> None:
    """Make ``command``'s parser now and have ``build_parser`` return it from now on (for a
    command whose options depend on nothing but its module)."""
    _KEPT.pop(command, None)
    _KEPT[command] = build_parser([command])


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The parser for ``argv``: the named command's real sub-parser, the others listed only."""
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] in _KEPT:   # (global options before the command word: made anew)
        return _KEPT[argv[0]]
    command = _command_named(argv)
    import argparse
    import importlib
    parser = argparse.ArgumentParser(
        prog="specrepair",
        description="Instructions to GR(1) specifications, repaired by asking about assumptions.")
    _global_options(parser)
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    listed = {module for module, _ in COMMANDS.values()}
    if command in COMMANDS:
        importlib.import_module(f"{__name__}.{COMMANDS[command][0]}").add_parser(subparsers)
        return parser
    for name, (_, help_text) in COMMANDS.items():
        subparsers.add_parser(name, help=help_text, add_help=False)
    for module in command_modules():
        if module not in listed:
            importlib.import_module(f"{__name__}.{module}").add_parser(subparsers)
    return parser


def _exit_on_sigterm(signum: int, frame: object) -> None:
    # Raising lets `finally` blocks run, so a command that started a local stack stops it.
    raise SystemExit(128 + signum)


def _standard_streams() -> list[int]:
    """Give each closed one of fds 0-2 ``/dev/null``, before anything else can take the number
    (a socket that became fd 1 would be written to as the output); the fds that were closed."""
    closed = []
    for fd in (0, 1, 2):
        try:
            os.fstat(fd)
        except OSError:
            closed.append(fd)
            opened = os.open(os.devnull, os.O_RDWR)  # (the lowest free number: this fd)
            if opened != fd:
                os.dup2(opened, fd)
                os.close(opened)
    for name, fd, mode in (("stdin", 0, "r"), ("stdout", 1, "w"), ("stderr", 2, "w")):
        if getattr(sys, name) is None:
            setattr(sys, name, open(fd, mode, closefd=False, encoding="utf-8",
                                    errors="backslashreplace" if fd == 2 else "strict"))
    return closed


def _not_utf8(argv: list[str]) -> int | None:
    """The position of the first argument that is not UTF-8 text (Python keeps its bytes as
    lone surrogates), if any."""
    for position, argument in enumerate(argv, 1):
        try:
            argument.encode("utf-8")
        except UnicodeEncodeError:
            return position
    return None


def main(argv: list[str] | None = None) -> int:
    closed = _standard_streams()
    argv = sys.argv[1:] if argv is None else list(argv)
    bad = _not_utf8(argv)
    if 1 in closed or bad is not None:
        command = _command_named(argv) if bad is None else None
        prog = f"specrepair {command}" if command else "specrepair"
        if 1 in closed:  # nothing the command says could be seen, and it could not tell
            print(f"{prog}: standard output is closed (give it a file or /dev/null)",
                  file=sys.stderr)
            return 1
        shown = argv[bad - 1].encode("utf-8", "surrogateescape")[:60]
        print(f"{prog}: argument {bad} is not UTF-8 text ({shown!r})", file=sys.stderr)
        return 2
    if argv[:1] == ["synth"]:
        from services.cli import resident
        status = resident.run(argv)
        if status is not None:
            return status
    import logging
    import signal

    from services.cli.errors import CommandError
    signal.signal(signal.SIGTERM, _exit_on_sigterm)
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    logging.basicConfig(level=getattr(logging, args.log_level),
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    try:
        status = int(args.func(args) or 0)
        sys.stdout.flush()  # (here, so that output that cannot be written is this command's error)
        return status
    except CommandError as exc:
        from services.cli.output import terminal_text  # (reasons quote what they refused)
        print(f"specrepair {args.command}: {terminal_text(exc, one_line=True)}", file=sys.stderr)
        return exc.status
    except KeyboardInterrupt:
        print(f"specrepair {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader stopped reading (`specrepair sessions | head`): nothing more to say to it;
        # stdout is pointed at /dev/null so that the interpreter's final flush is quiet too
        _quiet_stdout()
        return 0
    except OSError as exc:
        # a file that could not be read or written, the output among them (a full disk): one
        # line, the traceback only at --log-level DEBUG
        logging.getLogger("specrepair").debug("%s failed", args.command, exc_info=True)
        print(f"specrepair {args.command}: {exc}", file=sys.stderr)
        try:
            sys.stdout.flush()
        except OSError:
            _quiet_stdout()
        return 1


def _quiet_stdout() -> None:
    """Point stdout at /dev/null, so that the interpreter's final flush of what could not be
    written says nothing more."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
