"""``specrepair web [--listen 127.0.0.1:8080] [--local [--cells N]] [--tls-cert PEM --tls-key PEM]
[--login]``: the web page (``services.web``, docs/web.md), served until Ctrl-C, talking to the
running stack or to one of its own; ``--add-user NAME`` and ``--token-link [NOTE]`` make its
logins."""

from __future__ import annotations

import argparse
import contextlib
import getpass
import socket
import sys
from pathlib import Path

from common.paths import state_dir

from services.cli.errors import CommandError
from services.cli.output import add_bus_arguments


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    from services.web.settings import DEFAULT_LISTEN

    parser = subparsers.add_parser(
        "web", help="serve the web page to talk to the robot",
        description="Serve the web page: pick a scene, type or say an instruction, answer the "
                    "robot's questions with a tap, watch it work. Beyond loopback only with "
                    "TLS and a login.")
    parser.add_argument("--listen", default=DEFAULT_LISTEN, metavar="HOST:PORT",
                        help=f"where the page is served (default {DEFAULT_LISTEN}; beyond "
                             f"loopback only with --tls-cert, --tls-key and a login)")
    parser.add_argument("--tls-cert", metavar="PEM", help="serve HTTPS with this certificate")
    parser.add_argument("--tls-key", metavar="PEM", help="... and this private key")
    parser.add_argument("--login", action="store_true",
                        help="ask for a login on loopback too (always beyond it)")
    parser.add_argument("--add-user", metavar="NAME",
                        help="add (or change) a login: the password is asked for (or read "
                             "as one line from standard input), only its hash is kept")
    parser.add_argument("--token-link", nargs="?", const="participant", metavar="NOTE",
                        help="make a login link for a study participant and print it")
    parser.add_argument("--local", action="store_true",
                        help="start a local stack for the duration")
    parser.add_argument("--cells", type=int, metavar="N",
                        help="with --local: its robots (cells), 1-8 (default 1): N people "
                             "at once")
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

    from services.web.login import LoginError, Logins, logins_path
    from services.web.settings import check_beyond_loopback, is_loopback

    try:
        host, port = parse_listen(args.listen, beyond=True)
        logins = Logins.load(logins_path(state_dir()))
        if args.add_user or args.token_link:
            return _add_login(args, logins, host, port)
        if args.cells is not None and not args.local:
            raise ValueError("--cells goes with --local (a running stack has its own cells: "
                             "'specrepair up --cells N')")
        if args.cells is not None and not 1 <= args.cells <= 8:
            raise ValueError(f"--cells {args.cells}: expected 1-8")
        if bool(args.tls_cert) != bool(args.tls_key):
            raise ValueError("--tls-cert and --tls-key go together")
        tls = (args.tls_cert, args.tls_key) if args.tls_cert else None
        for path in tls or ():
            if not Path(path).is_file():
                raise ValueError(f"no such file: {path}")
        check_beyond_loopback(host, tls, logins.any)
        login = args.login or not is_loopback(host)
        if login and not logins.any:
            raise ValueError("--login: there is no login yet: add one with "
                             "'specrepair web --add-user NAME' or '--token-link'")
    except (ValueError, LoginError) as exc:
        raise CommandError(str(exc)) from None
    _check_free(host, port)
    settings = WebSettings(host=host, port=port, local=args.local, tls=tls, login=login,
                           connect=tuple(args.connect) if args.connect else None,
                           cells=args.cells or 1)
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
        uvicorn.run(app, host=host, port=port, **UVICORN_OPTIONS,
                    **({"ssl_certfile": tls[0], "ssl_keyfile": tls[1]} if tls else {}))
    return 0


def _add_login(args: argparse.Namespace, logins, host: str, port: int) -> int:
    """``--add-user NAME`` (the password asked for twice at a terminal, else one line of
    standard input) or ``--token-link [NOTE]`` (the link printed once)."""
    if args.add_user:
        if sys.stdin.isatty():
            password = getpass.getpass(f"password for {args.add_user}: ")
            if getpass.getpass("again: ") != password:
                raise CommandError("the two passwords differ")
        else:
            password = sys.stdin.readline().rstrip("\n")
        logins.add_user(args.add_user, password)
        logins.save()
        print(f"added the login {args.add_user} to {logins.path}", file=sys.stderr)
    if args.token_link:
        token = logins.add_link(args.token_link)
        logins.save()
        shown = f"[{host}]" if ":" in host else host
        scheme = "https" if args.tls_cert else "http"
        print(f"{scheme}://{shown}:{port}/login?token={token}")
    return 0
