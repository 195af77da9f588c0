"""Who may do what on the bus: the stack's access-control rules, as Zenoh's router enforces them.

Every identity (a service, ``cli`` for the command line, ``web`` for the web page's server) is
a Zenoh user; the router's rules allow each one only its own part of the key table, and deny
everything else (``default_permission: deny``). A grant is one of:

- ``publish`` — put samples on a key;
- ``subscribe`` — receive a key's samples;
- ``answer`` — declare the queryable of a key and reply to its queries;
- ``ask`` — send queries to a key and get the replies;
- its own liveliness token ``specrepair/alive/<identity>``, and watching everybody's.

Zenoh's rules speak of messages (``put``, ``declare_subscriber``, ``query``,
``declare_queryable``, ``reply``, ``liveliness_token``, ...) in two flows: *ingress* is what the
router receives from that identity's session, *egress* what it sends to it.
``access_control()`` turns the grants below into that vocabulary.

Decisions: the command line may put utterances, hear what the robot says, watch status, the
world and the camera (``specrepair monitor``), fetch recordings, and see who is alive — never
receive an utterance (so a session's token goes only to the dialog), never answer a query.
The web page's server may only put utterances, hear what the robot says, watch a recorded run's
frames as it runs (``robot/<cell>/v2/view``) and fetch recordings (and see who is alive): what a
conversation and its live view need, no more. A recording is still served only with the token
of the session it was made for.
"""

from __future__ import annotations

from collections import defaultdict
from typing import Literal

from common import keys
from common.credentials import identity_cell, is_identity, machine_identities
from common.keys import ALIVE_ALL, PREFIX, SERVICES, alive_key

Grant = Literal["publish", "subscribe", "answer", "ask"]

# key -> identities, per grant. ``answer`` follows each key's contract owner.
PUBLISHERS: dict[str, tuple[str, ...]] = {
    keys.UTTERANCE: ("cli", "web"),
    keys.SESSION_SAY: ("dialog",),
    keys.WORLD: ("perception",),
    keys.RGBD: ("robot",),
    keys.STATUS: ("robot",),
    keys.VIEW: ("robot",),
}
SUBSCRIBERS: dict[str, tuple[str, ...]] = {
    keys.UTTERANCE: ("dialog",),
    # every session's say, since a front end's sessions are many and their ids its own (the
    # conversation API subscribes each session's key alone)
    keys.SESSION_SAY: ("cli", "web"),
    keys.WORLD: ("robot", "cli"),
    keys.RGBD: ("perception", "cli"),
    keys.STATUS: ("dialog", "cli"),
    keys.VIEW: ("cli", "web"),
}
ASKERS: dict[str, tuple[str, ...]] = {
    keys.GROUND: ("dialog",),
    keys.SYNTHESIZE: ("dialog",),
    keys.WORKER_GROUND: ("dialog",),       # each worker's own key (the dialog spreads its
    keys.WORKER_SYNTHESIZE: ("dialog",),   # queries over the live ones)
    keys.WORLD: ("dialog",),
    keys.EXECUTE: ("dialog",),
    keys.STOP: ("dialog",),     # only the dialog stops a run, for the session whose run it is
    keys.SCENE: ("dialog", "perception"),
    keys.LEASE: ("dialog",),
    keys.RECORDING: ("cli", "web"),
    keys.CELLS: ("cli",),
}
# ``specrepair monitor [KEYEXPR]`` declares one subscriber on a key expression under this; what
# it receives is still only what ``SUBSCRIBERS`` lets the command line receive.
MONITOR_KEYEXPR = f"{PREFIX}/**"

INGRESS = {"publish": ("put",), "subscribe": ("declare_subscriber",),
           "answer": ("declare_queryable", "reply"), "ask": ("query",)}
EGRESS = {"publish": (), "subscribe": ("put",), "answer": ("query",), "ask": ("reply",)}
# Who subscribes and who answers is told to everybody: a client's publisher sends nothing until it
# knows of a matching subscriber, and a subscriber on a wildcard (the monitor's) matches no
# single key. It says only that somebody listens; what flows is still the grants'.
ANNOUNCED = ("declare_subscriber", "declare_queryable")


def answerers() -> dict[str, tuple[str, ...]]:
    """Query key -> the one identity that answers it (the key's owner)."""
    return {c.key: (c.owner,) for c in keys.CONTRACTS.values() if c.request is not None}


def grants(identity: str) -> dict[Grant, list[str]]:
    """The keys ``identity`` may use, per grant: a cell's robot and perception (``robot``,
    ``robot-c2``, ...) their own cell's keys only (the ``*`` of each cell key made theirs);
    everyone else a cell key for every cell."""
    tables: dict[Grant, dict[str, tuple[str, ...]]] = {
        "publish": PUBLISHERS, "subscribe": SUBSCRIBERS, "answer": answerers(), "ask": ASKERS}
    service, cell = identity_cell(identity)
    return {grant: sorted(k if cell is None else keys.at(k, cell)
                          for k, who in table.items() if service in who)
            for grant, table in tables.items()}


def allowed(identity: str, grant: Grant, key: str) -> bool:
    return key in grants(identity)[grant]


# What another machine's router may do on this one's, as the user it was issued
# (``specrepair credentials --issue NAME``): what the workers a joined machine runs may do, and
# what its own cells' robots and perceptions may (cells ``NAME-c1`` ... ``NAME-c8``: never a
# cell of this machine's or of another's), and nothing of the dialog's or a front end's.
MACHINE_SERVICES = ("grounder", "synth")
# Every message Zenoh's rules name: what a joined machine's router lets its upstream do (the
# upstream's own router already holds that machine to its grants).
MESSAGES = ("put", "delete", "declare_subscriber", "query", "declare_queryable", "reply",
            "liveliness_token", "liveliness_query", "declare_liveliness_subscriber")


def permissions(identity: str) -> dict[tuple[str, str], set[str]]:
    """(flow, message) -> key expressions that ``identity`` may use; a name that is no
    identity of the stack is a machine's (``MACHINE_SERVICES``' grants and its own cells'
    together)."""
    if not is_identity(identity):  # (services, cli, web, every cell's robot and perception)
        allow: dict[tuple[str, str], set[str]] = defaultdict(set)
        for part in (*MACHINE_SERVICES, *machine_identities(identity)):
            for rule, key_exprs in permissions(part).items():
                allow[rule] |= key_exprs
        return allow
    allow = defaultdict(set)
    for grant, granted in grants(identity).items():
        for key in granted:
            for message in INGRESS[grant]:
                allow["ingress", message].add(key)
            for message in EGRESS[grant]:
                allow["egress", message].add(key)
    service, cell = identity_cell(identity)
    if service in SERVICES:  # (the front ends declare none)
        allow["ingress", "liveliness_token"].add(alive_key(service, cell))
        if service in keys.WORKERS:  # a worker's own: specrepair/alive/<service>/<worker>
            allow["ingress", "liveliness_token"].add(alive_key(service, keys.ANY))
    if identity == "cli":
        allow["ingress", "declare_subscriber"].add(MONITOR_KEYEXPR)
    for message in ANNOUNCED:
        allow["egress", message].add(MONITOR_KEYEXPR)
    for message in ("liveliness_query", "declare_liveliness_subscriber"):
        allow["ingress", message].add(ALIVE_ALL)
    allow["egress", "liveliness_token"].add(ALIVE_ALL)
    return allow


def access_control(identities: tuple[str, ...], *, upstream: str | None = None) -> dict:
    """Zenoh's ``access_control`` section: deny by default, allow each identity (and each
    machine issued a credential) its grants; with ``upstream`` (a joined machine's router),
    the router of that Zenoh id everything under ``specrepair/``."""
    rules, subjects, policies = [], [], []
    if upstream is not None:
        rules.append({"id": "upstream", "permission": "allow", "flows": ["ingress", "egress"],
                      "messages": list(MESSAGES), "key_exprs": [f"{PREFIX}/**"]})
        subjects.append({"id": "upstream", "zids": [upstream]})
        policies.append({"id": "upstream", "rules": ["upstream"], "subjects": ["upstream"]})
    for identity in identities:
        ids = []
        for (flow, message), key_exprs in sorted(permissions(identity).items()):
            rule_id = f"{identity} {flow} {message}"
            rules.append({"id": rule_id, "permission": "allow", "flows": [flow],
                          "messages": [message], "key_exprs": sorted(key_exprs)})
            ids.append(rule_id)
        subjects.append({"id": identity, "usernames": [identity]})
        policies.append({"id": identity, "rules": ids, "subjects": [identity]})
    return {"enabled": True, "default_permission": "deny", "rules": rules,
            "subjects": subjects, "policies": policies}
