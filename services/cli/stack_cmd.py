"""``specrepair router``, ``up``, ``down``, ``status`` and ``credentials``: the local stack
without Docker, and the credentials every part of it authenticates with."""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import threading

import zenoh

from common import credentials
from common.client import BusClient, Unreachable
from common.config import (DEFAULT_ENDPOINT, TLS_CERT_ENV, TLS_KEY_ENV, BusConfigError,
                           check_listen, client_config, router_config, tls_settings)
from common.keys import SERVICES
from services.cli import stack
from services.cli.errors import CommandError
from services.cli.output import add_bus_arguments, print_json

log = logging.getLogger(__name__)


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    router = subparsers.add_parser("router", help="run a Zenoh router (the stack's hub)")
    router.add_argument("--listen", action="append", metavar="ENDPOINT",
                        help=f"endpoint to listen on (default {DEFAULT_ENDPOINT}; repeatable)")
    _add_tls_arguments(router)
    router.set_defaults(func=run_router)

    up = subparsers.add_parser("up", help="start the router and every service as processes")
    up.add_argument("--detach", action="store_true", help="return once everything is alive")
    up.add_argument("--listen", action="append", metavar="ENDPOINT",
                    help=f"the router's endpoint (default {DEFAULT_ENDPOINT}; repeatable: the "
                         f"services use the first loopback one)")
    _add_tls_arguments(up)
    up.add_argument("--services", default=",".join(SERVICES),
                    help="comma-separated services to start (default: all five)")
    up.add_argument("--timeout", type=float, default=60.0,
                    help="seconds to wait for everything to come alive (default 60)")
    up.set_defaults(func=run_up)

    down = subparsers.add_parser("down", help="stop what 'specrepair up' started")
    down.add_argument("--json", action="store_true")
    down.set_defaults(func=run_down)

    status = subparsers.add_parser("status", help="which services are alive")
    status.add_argument("--json", action="store_true")
    add_bus_arguments(status)
    status.set_defaults(func=run_status)

    creds = subparsers.add_parser(
        "credentials", help="make the stack's credentials (if missing) and show where they are",
        description="The stack's Zenoh users and passwords and the compose router's config, "
                    "made on first use (as 'up' does); prints their directory and files.")
    creds.add_argument("--json", action="store_true")
    creds.set_defaults(func=run_credentials)


def _add_tls_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--tls-cert", metavar="PEM",
                        help=f"the router's TLS certificate, for tls/ endpoints (${TLS_CERT_ENV})")
    parser.add_argument("--tls-key", metavar="PEM",
                        help=f"its private key (${TLS_KEY_ENV})")


def _stop_on_signals() -> threading.Event:
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    return stop


def _listening(args: argparse.Namespace):
    """The endpoints to listen on and their TLS settings; CommandError for a bad combination
    (beyond loopback without TLS)."""
    listen = args.listen or [DEFAULT_ENDPOINT]
    try:
        tls = tls_settings(args.tls_cert, args.tls_key)
        check_listen(listen, tls)
    except BusConfigError as exc:
        raise CommandError(str(exc)) from None
    return listen, tls


def run_router(args: argparse.Namespace) -> int:
    listen, tls = _listening(args)
    try:
        users = stack.prepare_credentials()
    except stack.StackError as exc:
        raise CommandError(str(exc), status=1) from None
    try:
        zconfig = router_config(listen, users_file=users, tls=tls)
    except BusConfigError as exc:
        raise CommandError(str(exc)) from None
    stop = _stop_on_signals()
    try:
        with zenoh.open(zconfig) as session:
            print(f"router {session.zid()} listening on {', '.join(listen)}; users in {users}",
                  file=sys.stderr, flush=True)
            stop.wait()
    except zenoh.ZError as exc:
        raise CommandError(f"cannot start the router: {exc}", status=1) from None
    return 0


def _progress(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def run_up(args: argparse.Namespace) -> int:
    services = [s.strip() for s in args.services.split(",") if s.strip()]
    listen, tls = _listening(args)
    try:
        local = stack.Stack(listen, services, tls=tls)
        stop = _stop_on_signals()
        local.start(timeout_s=args.timeout, progress=_progress)
    except stack.StackError as exc:
        raise CommandError(str(exc), status=1) from None
    _progress(f"stack up on {', '.join(listen)}: {', '.join(services)}; "
              f"logs in {stack.log_dir()}")
    if args.detach:
        _progress("stop it with 'specrepair down'")
        return 0
    _progress("Ctrl-C stops it")
    local.watch(stop.is_set, progress=_progress)
    stopped = local.stop()
    _progress(f"stopped {', '.join(stopped) or 'nothing'}")
    return 0


def run_down(args: argparse.Namespace) -> int:
    try:
        stopped = stack.down()
    except stack.StackError as exc:
        raise CommandError(str(exc), status=1) from None
    if args.json:
        print_json({"stopped": stopped})
    else:
        _progress(f"stopped {', '.join(stopped)}" if stopped else "no stack was running")
    return 0


def run_status(args: argparse.Namespace) -> int:
    try:
        zconfig = client_config(args.connect, identity=credentials.CLI)
    except BusConfigError as exc:
        raise CommandError(str(exc)) from None
    try:
        with BusClient(zconfig) as client:
            alive = client.alive()
    except Unreachable as exc:
        _progress(f"the router is not reachable ({exc}); nothing is alive")
        alive = []
    if args.json:
        print_json({"alive": alive})
    else:
        for name in SERVICES:
            print(f"{name:<11} {'alive' if name in alive else 'down'}")
    return 0


def run_credentials(args: argparse.Namespace) -> int:
    try:
        users = stack.prepare_credentials()
    except stack.StackError as exc:
        raise CommandError(str(exc), status=1) from None
    directory = users.parent
    files = sorted(p.name for p in directory.iterdir() if not p.name.startswith("."))
    if args.json:
        print_json({"directory": str(directory), "files": files})
    else:
        print(f"credentials in {directory} (mode 0700; files 0600): {', '.join(files)}")
    return 0
