"""The ``specrepair`` command line.

Every command lives in a module ``services/cli/<name>_cmd.py`` with ``add_parser(subparsers)``,
which registers its sub-command(s) and sets ``func`` to a ``run(args) -> int``. The command line
is the one place allowed to import every service's pure core (DESIGN.md).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import pkgutil
import signal
import sys

from services.cli.errors import CommandError

log = logging.getLogger("specrepair")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="specrepair",
        description="Instructions to GR(1) specifications, repaired by asking about assumptions.")
    parser.add_argument("--log-level", default="WARNING",
                        choices=["DEBUG", "INFO", "WARNING", "ERROR"],
                        help="logging on stderr (default WARNING)")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in sorted(m.name for m in pkgutil.iter_modules(__path__) if m.name.endswith("_cmd")):
        importlib.import_module(f"{__name__}.{module}").add_parser(subparsers)
    return parser


def _exit_on_sigterm(signum: int, frame: object) -> None:
    # Raising lets `finally` blocks run, so a command that started a local stack stops it.
    raise SystemExit(128 + signum)


def main(argv: list[str] | None = None) -> int:
    signal.signal(signal.SIGTERM, _exit_on_sigterm)
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=getattr(logging, args.log_level),
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(args.func(args) or 0)
    except CommandError as exc:
        print(f"specrepair {args.command}: {exc}", file=sys.stderr)
        return exc.status
    except KeyboardInterrupt:
        print(f"specrepair {args.command}: interrupted", file=sys.stderr)
        return 130
