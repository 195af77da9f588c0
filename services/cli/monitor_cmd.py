"""``specrepair monitor [KEYEXPR]``: every message on the bus, decoded, one line each.

Samples on our keys are decoded with the key's codec and summarised; liveliness tokens appearing
and disappearing are shown as ``alive``/``gone``. Queries and their replies travel point to point
and are not seen by subscribers; the services log them.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import queue
import signal
import sys
import threading
from typing import Any

import msgspec
import zenoh

from common.client import BusClient, Unreachable
from common.codec import DecodeError, sample_codec
from common.config import BusConfigError, client_config
from common.credentials import CLI
from common.keys import ALIVE_ALL, CONTRACTS, PREFIX, template
from services.cli.errors import CommandError
from services.cli.output import add_bus_arguments

MAX_LINE = 160


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("monitor", help="print every message on the bus, decoded")
    parser.add_argument("keyexpr", nargs="?", default=f"{PREFIX}/**",
                        help=f"key expression to watch (default {PREFIX}/**)")
    parser.add_argument("--count", type=int, default=0,
                        help="stop after this many lines (default: run until Ctrl-C)")
    parser.add_argument("--exclude", metavar="KEY", action="append", default=[],
                        help="leave out samples on keys this key expression matches (e.g. "
                             f"{PREFIX}/robot/*/v2/rgbd, the camera's frames); repeatable")
    add_bus_arguments(parser)
    parser.set_defaults(func=run)


def summarize(value: Any, depth: int = 0) -> str:
    """A short one-line rendering of a message: bytes as sizes, long text and lists cut."""
    if isinstance(value, msgspec.Struct):
        if depth >= 2:
            return type(value).__name__
        parts = []
        for field in value.__struct_fields__:
            item = getattr(value, field)
            if item is None or item == [] or item == {} or item == "":
                continue
            parts.append(f"{field}={summarize(item, depth + 1)}")
        return f"{type(value).__name__}(" + " ".join(parts) + ")"
    if isinstance(value, (bytes, bytearray, memoryview)):
        return f"<{len(value)} bytes>"
    if isinstance(value, str):
        return repr(value if len(value) <= 60 else value[:57] + "...")
    if isinstance(value, dict):
        if all(isinstance(v, bool) for v in value.values()):
            on = [k for k, v in value.items() if v]
            return "{" + ",".join(on[:6]) + ("..." if len(on) > 6 else "") + f" of {len(value)}" + "}"
        return f"{{{len(value)} items}}"
    if isinstance(value, (list, tuple)):
        if len(value) <= 3 and all(isinstance(v, (int, float, str)) for v in value):
            return "[" + ",".join(summarize(v, depth + 1) for v in value) + "]"
        return f"[{len(value)} items]"
    if isinstance(value, float):
        return f"{value:.3f}"
    return str(value)


def format_sample(key: str, payload: bytes, kind: str = "put") -> str:
    """The line the monitor prints for one sample on ``key``."""
    now = datetime.datetime.now().strftime("%H:%M:%S.%f")[:-3]
    if key.startswith(f"{PREFIX}/alive/"):
        body = "gone" if kind == "delete" else "alive"
    elif template(key) in CONTRACTS and CONTRACTS[template(key)].publish is not None:
        try:
            body = summarize(sample_codec(key).decode(payload))
        except DecodeError as exc:
            body = f"UNDECODABLE: {exc.reason}"
    else:
        body = f"<{len(payload)} bytes, not a specrepair key>"
    line = f"{now} {key} {body}"
    return line if len(line) <= MAX_LINE else line[: MAX_LINE - 3] + "..."


def excluded(key: str, excludes: list[zenoh.KeyExpr]) -> bool:
    """Whether ``key`` is one that an ``--exclude`` key expression matches."""
    return any(expr.includes(zenoh.KeyExpr(key)) for expr in excludes)


def run(args: argparse.Namespace) -> int:
    try:
        zconfig = client_config(args.connect, identity=CLI)
        zenoh.KeyExpr(args.keyexpr)
        excludes = [zenoh.KeyExpr(k) for k in args.exclude]
    except (BusConfigError, zenoh.ZError, ValueError) as exc:
        raise CommandError(str(exc)) from None
    lines: queue.SimpleQueue = queue.SimpleQueue()
    stop = threading.Event()
    interrupted: list[int] = []

    def on_signal(signum: int, _frame: object) -> None:
        interrupted.append(signum)
        stop.set()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, on_signal)

    def on_sample(sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        if excludes and excluded(key, excludes):
            return
        kind = "delete" if sample.kind == zenoh.SampleKind.DELETE else "put"
        lines.put(format_sample(key, sample.payload.to_bytes(), kind))

    with contextlib.ExitStack() as resources:
        try:
            client = resources.enter_context(BusClient(zconfig))
        except Unreachable as exc:
            raise CommandError(f"cannot reach the router: {exc}", 1) from None
        resources.enter_context(client.session.declare_subscriber(args.keyexpr, on_sample))
        resources.enter_context(client.session.liveliness().declare_subscriber(
            ALIVE_ALL, on_sample, history=True))
        print(f"monitoring {args.keyexpr} (Ctrl-C stops)", file=sys.stderr, flush=True)
        printed = 0
        while not stop.is_set() and (args.count <= 0 or printed < args.count):
            try:
                print(lines.get(timeout=0.2), flush=True)
                printed += 1
            except queue.Empty:
                continue
    # stopped by Ctrl-C (130) or SIGTERM (143), as every command; 0 after --count lines
    return 128 + interrupted[0] if interrupted else 0
