"""``specrepair router``, ``up``, ``down``, ``status`` and ``credentials``: the local stack
without Docker, and the credentials every part of it authenticates with."""

from __future__ import annotations

import argparse
import logging
import os
import signal
import subprocess
import sys
import threading
import time

import zenoh

from common import credentials
from common.client import BusClient, Unreachable
from common.config import (DEFAULT_ENDPOINT, TLS_CERT_ENV, TLS_KEY_ENV, BusConfigError,
                           check_listen, client_config, router_config, tls_settings)
from common import keys
from common.client import NoReply, RemoteError
from common.keys import SERVICES, WORKERS
from common.messages import CellsRequest
from common import stack
from services.cli.errors import CommandError
from services.cli.output import add_bus_arguments, print_json

log = logging.getLogger(__name__)


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    router = subparsers.add_parser("router", help="run a Zenoh router (the stack's hub)")
    router.add_argument("--listen", action="append", metavar="ENDPOINT",
                        help=f"endpoint to listen on (default {DEFAULT_ENDPOINT}; repeatable)")
    _add_tls_arguments(router)
    _add_join_arguments(router)
    router.set_defaults(func=run_router)

    up = subparsers.add_parser("up", help="start the router and every service as processes")
    up.add_argument("--detach", action="store_true", help="return once everything is alive")
    up.add_argument("--listen", action="append", metavar="ENDPOINT",
                    help=f"the router's endpoint (default {DEFAULT_ENDPOINT}; repeatable: the "
                         f"services use the first loopback one)")
    _add_tls_arguments(up)
    _add_join_arguments(up)
    up.add_argument("--services", default=None,
                    help="comma-separated services to start (default: all five; with --join: "
                         "grounder,synth, and robot,perception for cells of this machine's)")
    up.add_argument("--web", default=DEFAULT_WEB, metavar="HOST:PORT",
                    help=f"where the web page is served (default {DEFAULT_WEB}; loopback only; "
                         f"not started when the address is in use)")
    up.add_argument("--no-web", action="store_true", help="do not start the web page")
    up.add_argument("--workers", default="", metavar="SERVICE=N,...",
                    help="how many workers of the grounder and synth to start, e.g. "
                         "synth=2,grounder=2 (default 1 each; the dialog spreads its queries "
                         "over the live ones)")
    up.add_argument("--cells", type=_cells, default=1, metavar="N",
                    help=f"simulated cells (a robot with its perception each) to start: 1 to "
                         f"{credentials.MAX_CELLS} (default 1): c1 ..., or with --join NAME-c1 "
                         f"... (NAME the machine's credential's)")
    up.add_argument("--timeout", type=float, default=60.0,
                    help="seconds to wait for everything to come alive (default 60)")
    up.add_argument("--background", action="store_true", help=argparse.SUPPRESS)  # --detach's
    up.set_defaults(func=run_up)

    down = subparsers.add_parser("down", help="stop what 'specrepair up' started")
    down.add_argument("--json", action="store_true")
    down.set_defaults(func=run_down)

    status = subparsers.add_parser(
        "status", help="which services are alive (status 0 only when all five are)")
    status.add_argument("--json", action="store_true")
    add_bus_arguments(status)
    status.set_defaults(func=run_status)

    creds = subparsers.add_parser(
        "credentials", help="make the stack's credentials (if missing) and show where they are",
        description="The stack's Zenoh users and passwords and the compose router's config, "
                    "made on first use (as 'up' does); prints their directory and files.")
    creds.add_argument("--share-cli", metavar="GROUP",
                       help="copy the cli credential, and only it, into a folder of GROUP's "
                            f"(0750/0640; --to, default beside the state directory: "
                            f"{credentials.SHARED_CLI_DIR}), so that its members drive the "
                            "robot without any service's credential")
    creds.add_argument("--to", metavar="PATH",
                       help="the folder for --share-cli; the file for --issue (default "
                            "NAME.join.json here)")
    creds.add_argument("--issue", metavar="NAME",
                       help="issue a credential for another machine to join this stack "
                            "('up --join'): writes one file to copy there; the router knows "
                            "NAME from its next start")
    creds.add_argument("--tls-ca", metavar="PEM",
                       help="with --issue: the certificate (or its CA) the other machine is "
                            f"to trust this router's TLS by (default ${TLS_CERT_ENV})")
    creds.add_argument("--json", action="store_true")
    creds.set_defaults(func=run_credentials)


def _add_join_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--join", metavar="ENDPOINT",
                        help="connect this router to the stack's router at ENDPOINT (tls/HOST:"
                             "PORT beyond loopback), as the machine --credential names")
    parser.add_argument("--credential", metavar="FILE",
                        help="with --join: the file 'specrepair credentials --issue NAME' "
                             "wrote on the machine joined")


def _joining(args: argparse.Namespace) -> tuple[str, str] | None:
    if bool(args.join) != bool(args.credential):
        raise CommandError("--join and --credential go together: the router to join and the "
                           "file its machine issued")
    return (args.join, args.credential) if args.join else None


def _cells(text: str) -> int:
    if not text.isdigit() or not 1 <= int(text) <= credentials.MAX_CELLS:
        raise argparse.ArgumentTypeError(f"expected 1 to {credentials.MAX_CELLS} cells, not "
                                         f"{text!r}")
    return int(text)


def _add_tls_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--tls-cert", metavar="PEM",
                        help=f"the router's TLS certificate, for tls/ endpoints (${TLS_CERT_ENV})")
    parser.add_argument("--tls-key", metavar="PEM",
                        help=f"its private key (${TLS_KEY_ENV})")


class _Stop(threading.Event):
    """Set by SIGINT or SIGTERM; ``status`` is the command's exit status for that signal
    (130 for Ctrl-C, as docs/cli.md says; 143 for SIGTERM), 0 while none came."""

    status = 0

    def on_signal(self, signum: int, _frame: object) -> None:
        self.status = 128 + signum
        self.set()


def _stop_on_signals() -> _Stop:
    stop = _Stop()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, stop.on_signal)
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
    joining = _joining(args)
    join = machine = None
    if joining is not None:
        try:
            join, machine = stack.join_settings(*joining)
        except stack.StackError as exc:
            raise CommandError(str(exc)) from None
    try:
        settings = stack.router_settings(machine=machine)
    except stack.StackError as exc:
        raise CommandError(str(exc), status=1) from None
    users = settings["users_file"]
    try:
        zconfig = router_config(listen, tls=tls, join=join, **settings)
    except BusConfigError as exc:
        raise CommandError(str(exc)) from None
    stop = _stop_on_signals()
    try:
        with zenoh.open(zconfig) as session:
            print(f"router {session.zid()} listening on {', '.join(listen)}; users in {users}"
                  + (f"; joined {join.endpoint}" if join else ""), file=sys.stderr, flush=True)
            stop.wait()
    except zenoh.ZError as exc:
        reason = str(exc).split(" at /", 1)[0].strip()  # (without Zenoh's source location)
        raise CommandError(f"cannot start the router: {reason}", status=1) from None
    return stop.status


UP_LINE = "stack up on"
DEFAULT_WEB = "127.0.0.1:8080"   # how the line that says the stack is up begins


def _progress(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def _web_address(args: argparse.Namespace) -> tuple[str, int] | None:
    from services.web.settings import parse_listen
    if args.no_web:
        return None
    try:
        return parse_listen(args.web)
    except ValueError as exc:
        raise CommandError(str(exc).replace("--listen", "--web", 1)) from None


def run_up(args: argparse.Namespace) -> int:
    joining = _joining(args)
    if args.services is None:
        args.services = "grounder,synth" if joining else ",".join(SERVICES)
    services = [s.strip() for s in args.services.split(",") if s.strip()]
    listen, tls = _listening(args)
    web = None if joining else _web_address(args)  # (a joined machine talks to nobody)
    try:
        workers = stack.parse_workers(args.workers)
        if joining is not None:
            stack.join_settings(*joining)  # a bad file or endpoint: one line, status 2
    except stack.StackError as exc:
        raise CommandError(str(exc)) from None
    if args.detach:
        return _up_detached(args)
    try:
        local = stack.Stack(listen, services, tls=tls, web=web, workers=workers,
                            join=joining, cells=args.cells)
        stop = _stop_on_signals()
        local.start(timeout_s=args.timeout, progress=_progress)
    except stack.StackError as exc:
        raise CommandError(str(exc), status=1) from None
    _progress(f"{UP_LINE} {', '.join(listen)}: {', '.join(services)}; logs in {local.logs}")
    _progress("a process that exits is restarted; "
              + ("'specrepair down' stops the stack" if args.background
                 else "Ctrl-C or 'specrepair down' stops the stack"))
    local.supervise(stop.is_set, progress=_progress)
    stopped = local.stop()
    _progress(f"stopped {', '.join(stopped) or 'nothing'}")
    return stop.status  # 130 after Ctrl-C, as every command


def _up_detached(args: argparse.Namespace) -> int:
    """``up`` again in the background, as the stack's supervisor; its progress is shown from
    its log until everything is alive (or it failed)."""
    try:
        existing = stack.running_elsewhere()
    except stack.StackError as exc:
        raise CommandError(str(exc), status=1) from None
    if existing:
        raise CommandError(existing, status=1)
    argv = [sys.executable, "-m", "services.cli", "up", "--background", "--services", args.services,
            "--workers", args.workers, "--timeout", f"{args.timeout:g}", "--cells", str(args.cells)]
    argv += ["--no-web"] if args.no_web else ["--web", args.web]
    for endpoint in args.listen or []:
        argv += ["--listen", endpoint]
    for flag, value in (("--tls-cert", args.tls_cert), ("--tls-key", args.tls_key),
                        ("--join", args.join),
                        ("--credential", args.credential and os.path.abspath(args.credential))):
        if value:
            argv += [flag, value]
    logs = stack.log_dir()
    logs.mkdir(parents=True, exist_ok=True)
    log_path = logs / "up.log"
    with open(log_path, "ab") as log_file:
        offset = log_file.tell()
        child = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=log_file,
                                 stderr=subprocess.STDOUT, start_new_session=True)
    deadline = time.monotonic() + args.timeout + 30.0
    ready_at = None     # when the record said the stack is up
    with open(log_path, "rb") as follow:
        follow.seek(offset)
        said_up = False
        while True:
            for line in follow.read().decode(errors="replace").splitlines():
                _progress(line)
                said_up = said_up or line.startswith(UP_LINE)
            if child.poll() is not None:
                raise CommandError(f"the stack did not start (status {child.returncode}); "
                                   f"see {log_path}", status=1)
            record = _record_or_none()
            if record is not None and record.ready and record.supervisor is not None \
                    and record.supervisor.pid == child.pid:
                # the supervisor marks the record ready just before it says where its logs
                # are: that line too, unless it is slow to come
                ready_at = ready_at or time.monotonic()
                if said_up or time.monotonic() - ready_at > 5.0:
                    return 0
            if time.monotonic() > deadline:
                child.terminate()
                raise CommandError(f"the stack did not come up within {args.timeout:g} s; "
                                   f"see {log_path}", status=1)
            time.sleep(0.1)


def _record_or_none() -> stack.StackRecord | None:
    try:
        return stack.read_record()
    except stack.StackError:
        return None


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
    cells: list[dict] = []
    try:
        with BusClient(zconfig) as client:
            names = client.alive_names()
            alive = sorted({name.partition("/")[0] for name in names})
            workers = {service: ids for service, ids in client.workers().items()
                       if service in WORKERS}
            cells = _cell_states(client, names) if "dialog" in alive else [
                {"cell": name.partition("/")[2], "state": "up", "session": None, "scene": None}
                for name in names if name.startswith("robot/")]
    except Unreachable as exc:
        _progress(f"specrepair status: the router is not reachable ({exc}); nothing is alive")
        alive, workers, reachable = [], {}, False
    else:
        reachable = True
    workers = {name: ids for name, ids in workers.items() if name in WORKERS}
    if args.json:
        print_json({"alive": alive, "workers": workers, "cells": cells})
    else:
        for name in SERVICES:
            ids = workers.get(name)
            print(f"{name:<11} {'alive' if name in alive else 'down'}"
                  + (f" (workers {', '.join(ids)})" if ids else ""))
        for cell in cells:
            what = {"free": "free", "lost": "lost", "up": "up"}.get(
                cell["state"], f"in use by session {cell['session']}")
            print(f"cell {cell['cell']:<6} {what}"
                  + (f", scene {cell['scene']}" if cell["scene"] else ""))
    # 0 only when the whole stack is up: a script can wait on it.
    down = [s for s in SERVICES if s not in alive]
    if reachable and down:
        _progress(f"specrepair status: not alive: {', '.join(down)}")
    return 0 if reachable and not down else 1


def _cell_states(client: BusClient, names: list[str]) -> list[dict]:
    """The cells as the dialog leases them (free, in use by a session, lost), with their
    scenes; the robots' tokens alone when the dialog does not answer."""
    try:
        reply = client.request(keys.CELLS, CellsRequest(), timeout=5.0)
    except (NoReply, RemoteError) as exc:
        _progress(f"specrepair status: the dialog did not say how its cells are: {exc}")
        return [{"cell": n.partition("/")[2], "state": "up", "session": None, "scene": None}
                for n in names if n.startswith("robot/")]
    return [{"cell": c.cell, "state": c.state, "session": c.session, "scene": c.scene}
            for c in reply.cells]


def run_credentials(args: argparse.Namespace) -> int:
    try:
        users = stack.prepare_credentials()
    except stack.StackError as exc:
        raise CommandError(str(exc), status=1) from None
    directory = users.parent
    if args.issue:
        return _issue(args, directory)
    files = sorted(p.name for p in directory.iterdir() if not p.name.startswith("."))
    shared = None
    if args.share_cli:
        from pathlib import Path
        target = Path(args.to) if args.to else credentials.shared_cli_dir()
        try:
            shared = credentials.share_cli(args.share_cli, directory, target)
        except credentials.CredentialError as exc:
            raise CommandError(str(exc)) from None
    if args.json:
        print_json({"directory": str(directory), "files": files,
                    **({"shared_cli": str(shared)} if shared else {})})
        return 0
    print(f"credentials in {directory} (mode 0700; files 0600): {', '.join(files)}")
    if shared:
        print(f"the cli credential alone in {shared} (group {args.share_cli}, 0640): its "
              f"members run the command line with SPECREPAIR_AUTH_DIR={shared.parent}")
    return 0


def _issue(args: argparse.Namespace, directory) -> int:
    """``credentials --issue NAME``: the one file another machine joins this stack with."""
    from pathlib import Path
    ca_path = args.tls_ca or os.environ.get(TLS_CERT_ENV, "").strip() or None
    ca_pem = None
    if ca_path:
        try:
            ca_pem = Path(ca_path).read_text()
        except (OSError, UnicodeDecodeError) as exc:
            raise CommandError(f"--tls-ca: cannot read {ca_path}: {exc}") from None
        if "-----BEGIN CERTIFICATE-----" not in ca_pem:
            raise CommandError(f"--tls-ca: {ca_path} is not a PEM certificate")
    try:
        join = credentials.issue(args.issue, directory, ca_pem=ca_pem)
    except credentials.CredentialError as exc:
        raise CommandError(str(exc)) from None
    try:
        stack.prepare_credentials()  # the compose router's config with it too
    except stack.StackError as exc:
        raise CommandError(str(exc), status=1) from None
    target = Path(args.to) if args.to else Path(f"{join.name}.join.json")
    try:
        if not credentials.write_private(target, credentials.encode_join(join), replace=False):
            raise CommandError(f"{target} exists already; remove it or give --to FILE")
    except OSError as exc:
        raise CommandError(f"cannot write {target}: {exc.strerror}", status=1) from None
    if args.json:
        print_json({"directory": str(directory), "issued": join.name, "file": str(target),
                    "tls_ca": bool(ca_pem)})
        return 0
    print(f"issued {join.name}: copy {target} (0600) to that machine and run there "
          f"'specrepair up --join tls/THIS-HOST:PORT --credential {target.name}'"
          + ("" if ca_pem else " (no certificate in it: that machine needs $SPECREPAIR_TLS_CA "
                               "to join over TLS)")
          + "; this stack's router accepts it from its next start")
    return 0
