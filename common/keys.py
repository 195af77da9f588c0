"""The key builders, and the contract of every key: kind, message types and encoding.

Shapes:

- ``specrepair/<service>/v<N>/<noun>`` — a key of a service's interface (``key``);
- ``specrepair/<service>/<instance>/v<N>/<noun>`` — the same of one instance of a service that
  runs as several: a grounder or synth worker (``specrepair/synth/w2/v2/synthesize``), a robot
  cell and its perception (``instance_key``); instance ids are ``[a-z0-9][a-z0-9-]{0,31}``;
- ``specrepair/dialog/v2/session/<session id>/say`` — what the robot says in one session
  (``session_say``): each client hears only its own session;
- ``specrepair/alive/<service>`` and ``specrepair/alive/<service>/<instance>`` — liveliness.

A contract is declared once per key shape: for the shapes with an instance or a session in them,
under the key with ``*`` in that place (``template`` finds it for a concrete key).
"""

from __future__ import annotations

import os
import re
from typing import Literal

import msgspec

from common import messages as m

PREFIX = "specrepair"
SERVICES = ("grounder", "synth", "dialog", "perception", "robot")
# A cell is one robot with its perception; both serve the cell's id as their instance.
CELL_SERVICES = ("robot", "perception")
DEFAULT_CELL = "c1"  # a one-cell stack's cell
CELL_ENV = "SPECREPAIR_CELL"
INSTANCE = re.compile(r"[a-z0-9][a-z0-9-]{0,31}")
ANY = "*"  # the instance segment of an instance key's contract


def key(service: str, noun: str, version: int = 1) -> str:
    """The key of ``noun`` in ``service``'s interface at ``version``."""
    if service not in SERVICES:
        raise ValueError(f"unknown service {service!r} (known: {', '.join(SERVICES)})")
    if not noun or "/" in noun or "*" in noun:
        raise ValueError(f"bad key noun {noun!r}")
    return f"{PREFIX}/{service}/v{version}/{noun}"


INSTANCE_ID = re.compile(r"^[a-z0-9][a-z0-9-]{0,31}$")
ANY = "*"  # the instance (or session) place of a key shape's contract


def check_instance(instance: str) -> str:
    """``instance`` if it is a valid instance id (a worker's or a cell's); ValueError if not."""
    if not isinstance(instance, str) or not INSTANCE_ID.match(instance):
        raise ValueError(f"bad instance id {instance!r}: 1-32 of a-z, 0-9 and '-', "
                         f"not starting with '-'")
    return instance


def instance_key(service: str, instance: str, noun: str, version: int = 2) -> str:
    """The key of ``noun`` of one instance of ``service`` (a worker, a cell) at ``version``;
    ``instance`` ``*`` gives the key expression of every instance's."""
    if service not in SERVICES:
        raise ValueError(f"unknown service {service!r} (known: {', '.join(SERVICES)})")
    if instance != ANY:
        check_instance(instance)
    if not noun or "/" in noun or "*" in noun:
        raise ValueError(f"bad key noun {noun!r}")
    return f"{PREFIX}/{service}/{instance}/v{version}/{noun}"


def at(key_expr: str, instance: str) -> str:
    """The key shape ``key_expr`` (a contract's, with ``*`` for the instance) for one
    ``instance``; any other key as it is."""
    parts = key_expr.split("/")
    if len(parts) == 5 and parts[2] == ANY:
        parts[2] = check_instance(instance)
        return "/".join(parts)
    return key_expr


def alive_key(service: str, instance: str | None = None) -> str:
    """The liveliness token that says ``service`` (or one instance of it) is up."""
    if service not in SERVICES:
        raise ValueError(f"unknown service {service!r}")
    if instance is None:
        return f"{PREFIX}/alive/{service}"
    if instance != ANY:
        check_instance(instance)
    return f"{PREFIX}/alive/{service}/{instance}"


ALIVE_ALL = f"{PREFIX}/alive/**"


def alive_instance(key_expr: str) -> tuple[str, str | None] | None:
    """The service and instance (None for a service's own token) whose liveliness token
    ``key_expr`` is; None for anything else."""
    rest = str(key_expr).removeprefix(f"{PREFIX}/alive/")
    if rest == str(key_expr):
        return None
    service, _, instance = rest.partition("/")
    if service not in SERVICES:
        return None
    if not instance:
        return service, None
    return (service, instance) if INSTANCE_ID.match(instance) else None


def alive_service(key_expr: str) -> str | None:
    """The service whose liveliness token (its own or an instance's) ``key_expr`` is; None for
    anything else."""
    found = alive_instance(key_expr)
    return found[0] if found else None


def alive_name(key_expr: str) -> str | None:
    """What a liveliness token says is up: ``dialog``, or ``robot/c2`` for an instance; None
    for anything else."""
    found = alive_instance(key_expr)
    if found is None:
        return None
    return found[0] if found[1] is None else f"{found[0]}/{found[1]}"


# A cell is one robot with its perception; both serve the cell's id as their instance.
CELL_SERVICES = ("robot", "perception")
DEFAULT_CELL = "c1"  # a one-cell stack's cell
CELL_ENV = "SPECREPAIR_CELL"


def cell_from_env(environ=None) -> str:
    """The cell a robot or perception process serves: ``SPECREPAIR_CELL`` (default c1)."""
    raw = (os.environ if environ is None else environ).get(CELL_ENV, "").strip()
    try:
        return check_instance(raw or DEFAULT_CELL)
    except ValueError as exc:
        raise ValueError(f"{CELL_ENV}: {exc}") from None


_SESSION_CHUNK = re.compile(r"^[A-Za-z0-9_.-]{1,64}$")  # common.messages.SessionId


def session_say(session_id: str) -> str:
    """The key on which the robot speaks in session ``session_id`` (``*``: in every one)."""
    if session_id != ANY and not _SESSION_CHUNK.match(session_id or ""):
        raise ValueError(f"bad session id {session_id!r}")
    return f"{PREFIX}/dialog/v2/session/{session_id}/say"

UTTERANCE = key("dialog", "utterance")
CELLS = key("dialog", "cells", 2)
SESSION_SAY = session_say(ANY)  # every session's say; a client subscribes its own only
GROUND = key("grounder", "ground")
SYNTHESIZE = key("synth", "synthesize")
# The same on one worker (``worker_key``); the dialog spreads its queries over the live ones.
WORKER_GROUND = instance_key("grounder", ANY, "ground")
WORKER_SYNTHESIZE = instance_key("synth", ANY, "synthesize")
WORKERS = {"grounder": "ground", "synth": "synthesize"}  # the services that run as workers
# A cell's keys (version 2; the v1 robot and perception keys are retired: a one-cell stack is
# cell c1), each with ``*`` for the cell: ``at(key, cell)`` is one cell's.
WORLD = instance_key("perception", ANY, "world")
RGBD = instance_key("robot", ANY, "rgbd")
EXECUTE = instance_key("robot", ANY, "execute")
STATUS = instance_key("robot", ANY, "status")
SCENE = instance_key("robot", ANY, "scene")
RECORDING = instance_key("robot", ANY, "recording")
VIEW = instance_key("robot", ANY, "view")
STOP = instance_key("robot", ANY, "stop")
LEASE = instance_key("robot", ANY, "lease")


class Contract(msgspec.Struct, frozen=True, kw_only=True):
    """What travels on a key: ``publish`` is the type of its samples, ``request`` and ``reply``
    the types of its queries and their answers (None where the key has no such traffic)."""

    key: str
    kind: Literal["pubsub", "query", "pub+query"]
    owner: str
    publish: type | None = None
    request: type | None = None
    reply: type | None = None
    encoding: Literal["json", "msgpack"] = "json"
    # Samples a congested link may drop (a newer one follows); every other sample is waited
    # for: a lost Say, Utterance or RobotStatus would leave a session waiting for good.
    lossy: bool = False

    @property
    def types(self) -> list[type]:
        return [t for t in (self.publish, self.request, self.reply) if t is not None]


CONTRACTS: dict[str, Contract] = {c.key: c for c in (
    Contract(key=UTTERANCE, kind="pubsub", owner="dialog", publish=m.Utterance,
             encoding="msgpack"),
    Contract(key=SESSION_SAY, kind="pubsub", owner="dialog", publish=m.Say,
             encoding="msgpack"),
    Contract(key=CELLS, kind="query", owner="dialog", request=m.CellsRequest,
             reply=m.CellsReply),
    Contract(key=GROUND, kind="query", owner="grounder", request=m.GroundRequest,
             reply=m.GroundReply),
    Contract(key=WORKER_GROUND, kind="query", owner="grounder", request=m.GroundRequest,
             reply=m.GroundReply),
    Contract(key=SYNTHESIZE, kind="query", owner="synth", request=m.SynthRequest,
             reply=m.SynthReply),
    Contract(key=WORKER_SYNTHESIZE, kind="query", owner="synth", request=m.SynthRequest,
             reply=m.SynthReply),
    # Published on change; a query (a WorldQuery, or an empty payload) gets the latest.
    Contract(key=WORLD, kind="pub+query", owner="perception", publish=m.WorldState,
             request=m.WorldQuery, reply=m.WorldState),
    Contract(key=RGBD, kind="pubsub", owner="robot", publish=m.RgbdFrame, encoding="msgpack",
             lossy=True),
    Contract(key=EXECUTE, kind="query", owner="robot", request=m.ExecuteRequest,
             reply=m.ExecuteReply),
    Contract(key=STATUS, kind="pubsub", owner="robot", publish=m.RobotStatus),
    Contract(key=SCENE, kind="query", owner="robot", request=m.SceneRequest, reply=m.SceneReply),
    # Which conversation holds the cell now (the dialog says): the robot takes a load, reset
    # or run only with that lease.
    Contract(key=LEASE, kind="query", owner="robot", request=m.LeaseRequest,
             reply=m.LeaseReply),
    # The files of a recorded run, listed or read in chunks; msgpack, for the bytes.
    Contract(key=RECORDING, kind="query", owner="robot", request=m.RecordingRequest,
             reply=m.RecordingReply, encoding="msgpack"),
    Contract(key=STOP, kind="query", owner="robot", request=m.StopRequest, reply=m.StopReply),
    # A recorded run's frames as JPEGs while it runs, published only while somebody listens.
    Contract(key=VIEW, kind="pubsub", owner="robot", publish=m.ViewFrame, encoding="msgpack",
             lossy=True),
)}


_SESSION_SAY = re.compile(rf"^{PREFIX}/dialog/v2/session/[A-Za-z0-9_.-]{{1,64}}/say$")
_INSTANCE_KEY = re.compile(rf"^{PREFIX}/([a-z]+)/([a-z0-9][a-z0-9-]{{0,31}})/(v[0-9]+)/([^/*]+)$")


def template(key_expr: str) -> str:
    """The key a concrete key's contract is declared under: itself, or its shape with ``*`` in
    the place of the instance or the session."""
    key_expr = str(key_expr)
    if key_expr in CONTRACTS:
        return key_expr
    if _SESSION_SAY.match(key_expr):
        return SESSION_SAY
    found = _INSTANCE_KEY.match(key_expr)
    if found and found.group(2) != ANY:
        return f"{PREFIX}/{found.group(1)}/{ANY}/{found.group(3)}/{found.group(4)}"
    return key_expr


def instance_of(key_expr: str) -> str | None:
    """The instance an instance key names (``w2`` of ``specrepair/synth/w2/v2/synthesize``)."""
    found = _INSTANCE_KEY.match(str(key_expr))
    return found.group(2) if found else None


def worker_key(service: str, worker: str | None) -> str:
    """Where one worker of ``service`` (grounder or synth) answers: its instance key, or the
    v1 key for a worker started without an id."""
    noun = WORKERS[service]
    return key(service, noun) if worker is None else instance_key(service, worker, noun)


def contract(key_expr: str) -> Contract:
    """The contract of a concrete key; KeyError naming it if the key is not one of ours."""
    try:
        return CONTRACTS[template(key_expr)]
    except KeyError:
        raise KeyError(f"{key_expr!r} is not a specrepair key") from None
