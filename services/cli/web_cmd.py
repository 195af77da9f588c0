"""``specrepair web [--listen 127.0.0.1:8080] [--local]``: the web page (``services.web``,
docs/web.md), served until Ctrl-C, talking to the running stack or to one of its own."""

from __future__ import annotations

import argparse
import contextlib
import socket
import sys

from services.cli.errors import CommandError
from services.cli.output import add_bus_arguments


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    from services.web.settings import DEFAULT_LISTEN

    parser = subparsers.add_parser(
        "web", help="serve the web page to talk to the robot",
        description="Serve the web page: pick a scene, type an instruction, answer the robot's "
                    "questions with a tap. Loopback only for now (no TLS nor login yet).")
    parser.add_argument("--listen", default=DEFAULT_LISTEN, metavar="HOST:PORT",
                        help=f"where the page is served (default {DEFAULT_LISTEN}; a loopback "
                             f"address only)")
    parser.add_argument("--local", action="store_true",
                        help="start a local stack for the duration")
    add_bus_arguments(parser)
    parser.set_defaults(func=run)


def _check_free(host: str, port: int) -> None:
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind((host, port))
        except OSError as exc:
            raise CommandError(f"cannot listen on {host}:{port}: {exc.strerror}",
                               status=1) from None


def run(args: argparse.Namespace) -> int:
    import uvicorn

    from common.client import Unreachable
    from common.config import BusConfigError
    from common.stack import StackError
    from services.web.app import create_app, default_bus
    from services.web.serve import UVICORN_OPTIONS
    from services.web.settings import WebSettings, parse_listen

    try:
        host, port = parse_listen(args.listen)
    except ValueError as exc:
        raise CommandError(str(exc)) from None
    _check_free(host, port)
    settings = WebSettings(host=host, port=port, local=args.local,
                           connect=tuple(args.connect) if args.connect else None)
    with contextlib.ExitStack() as resources:
        try:
            if args.local:
                print("starting a local stack ...", file=sys.stderr, flush=True)
            client = resources.enter_context(default_bus(settings)())
        except BusConfigError as exc:
            raise CommandError(str(exc)) from None
        except Unreachable as exc:
            raise CommandError(f"cannot reach the bus ({exc}); is the stack up? "
                               f"(or pass --local)", status=1) from None
        except StackError as exc:
            raise CommandError(f"cannot start a local stack: {exc}", status=1) from None
        app = create_app(settings, bus=lambda: contextlib.nullcontext(client))
        print(f"the page is at {settings.url} (Ctrl-C stops)", flush=True)
        uvicorn.run(app, host=host, port=port, **UVICORN_OPTIONS)
    return 0
