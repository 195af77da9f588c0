"""The one key builder, and the contract of every v1 key: kind, message types and encoding.

Shape: ``specrepair/<service>/v<N>/<noun>``; liveliness tokens are ``specrepair/alive/<service>``.
"""

from __future__ import annotations

from typing import Literal

import msgspec

from common import messages as m

PREFIX = "specrepair"
SERVICES = ("grounder", "synth", "dialog", "perception", "robot")


def key(service: str, noun: str, version: int = 1) -> str:
    """The key of ``noun`` in ``service``'s interface at ``version``."""
    if service not in SERVICES:
        raise ValueError(f"unknown service {service!r} (known: {', '.join(SERVICES)})")
    if not noun or "/" in noun or "*" in noun:
        raise ValueError(f"bad key noun {noun!r}")
    return f"{PREFIX}/{service}/v{version}/{noun}"


def alive_key(service: str) -> str:
    """The liveliness token that says ``service`` is up."""
    if service not in SERVICES:
        raise ValueError(f"unknown service {service!r}")
    return f"{PREFIX}/alive/{service}"


ALIVE_ALL = f"{PREFIX}/alive/*"


def alive_service(key_expr: str) -> str | None:
    """The service whose liveliness token ``key_expr`` is; None for anything else."""
    name = str(key_expr).removeprefix(f"{PREFIX}/alive/")
    return name if name != str(key_expr) and name in SERVICES else None

UTTERANCE = key("dialog", "utterance")
SAY = key("dialog", "say")
GROUND = key("grounder", "ground")
SYNTHESIZE = key("synth", "synthesize")
WORLD = key("perception", "world")
RGBD = key("robot", "rgbd")
EXECUTE = key("robot", "execute")
STATUS = key("robot", "status")
SCENE = key("robot", "scene")
RECORDING = key("robot", "recording")
VIEW = key("robot", "view")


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
    Contract(key=SAY, kind="pubsub", owner="dialog", publish=m.Say, encoding="msgpack"),
    Contract(key=GROUND, kind="query", owner="grounder", request=m.GroundRequest,
             reply=m.GroundReply),
    Contract(key=SYNTHESIZE, kind="query", owner="synth", request=m.SynthRequest,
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
    # The files of a recorded run, listed or read in chunks; msgpack, for the bytes.
    Contract(key=RECORDING, kind="query", owner="robot", request=m.RecordingRequest,
             reply=m.RecordingReply, encoding="msgpack"),
    # A recorded run's frames as JPEGs while it runs, published only while somebody listens.
    Contract(key=VIEW, kind="pubsub", owner="robot", publish=m.ViewFrame, encoding="msgpack",
             lossy=True),
)}


def contract(key_expr: str) -> Contract:
    """The contract of a concrete key; KeyError naming it if the key is not one of ours."""
    try:
        return CONTRACTS[key_expr]
    except KeyError:
        raise KeyError(f"{key_expr!r} is not a specrepair v1 key") from None
