"""The one bus configuration loader.

Where a session connects, in order of precedence:
1. ``--connect ENDPOINT`` on the command line (repeatable),
2. ``SPECREPAIR_ZENOH_CONNECT`` (comma-separated endpoints),
3. a Zenoh JSON5 config file named by ``ZENOH_CONFIG`` (used whole),
4. the default: a client of the router on ``tcp/127.0.0.1:7447``.

Multicast scouting is off unless a config file turns it on, and a client listens nowhere, so
nothing is reachable beyond 127.0.0.1 unless configured.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence

import zenoh

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
CONNECT_ENV = "SPECREPAIR_ZENOH_CONNECT"
CONFIG_ENV = "ZENOH_CONFIG"


class BusConfigError(ValueError):
    """A bus setting that cannot be used; the message names the setting and the value."""


def _check_endpoint(endpoint: str, origin: str) -> str:
    endpoint = endpoint.strip()
    if "/" not in endpoint or not endpoint.split("/", 1)[1]:
        raise BusConfigError(f"{origin}: {endpoint!r} is not a Zenoh endpoint "
                             f"(expected e.g. {DEFAULT_ENDPOINT})")
    return endpoint


def connect_endpoints(cli: Sequence[str] | None = None,
                      environ: dict[str, str] | None = None) -> list[str] | None:
    """The endpoints to connect to, or None when a ``ZENOH_CONFIG`` file decides."""
    environ = os.environ if environ is None else environ
    if cli:
        return [_check_endpoint(e, "--connect") for e in cli]
    value = environ.get(CONNECT_ENV, "").strip()
    if value:
        return [_check_endpoint(e, CONNECT_ENV) for e in value.split(",") if e.strip()]
    if environ.get(CONFIG_ENV, "").strip():
        return None
    return [DEFAULT_ENDPOINT]


def _base_config(environ: dict[str, str]) -> zenoh.Config:
    path = environ.get(CONFIG_ENV, "").strip()
    if not path:
        return zenoh.Config()
    if not os.path.isfile(path):
        raise BusConfigError(f"{CONFIG_ENV}: no such file {path!r}")
    try:
        return zenoh.Config.from_file(path)
    except Exception as exc:  # zenoh raises its own ZError with the parser's reason
        raise BusConfigError(f"{CONFIG_ENV}: {path!r} is not a usable Zenoh config: {exc}") from None


def client_config(cli: Sequence[str] | None = None,
                  environ: dict[str, str] | None = None) -> zenoh.Config:
    """The config of a service or client session."""
    environ = dict(os.environ if environ is None else environ)
    endpoints = connect_endpoints(cli, environ)
    if endpoints is None:
        return _base_config(environ)
    config = _base_config({k: v for k, v in environ.items() if k != CONFIG_ENV})
    config.insert_json5("mode", json.dumps("client"))
    config.insert_json5("connect/endpoints", json.dumps(endpoints))
    config.insert_json5("scouting/multicast/enabled", "false")
    return config


def router_config(listen: Sequence[str] = (DEFAULT_ENDPOINT,),
                  environ: dict[str, str] | None = None) -> zenoh.Config:
    """The config of the stack's router: listen on ``listen``, scouting off."""
    environ = dict(os.environ if environ is None else environ)
    endpoints = [_check_endpoint(e, "--listen") for e in listen]
    config = _base_config(environ) if environ.get(CONFIG_ENV) else zenoh.Config()
    config.insert_json5("mode", json.dumps("router"))
    config.insert_json5("listen/endpoints", json.dumps(endpoints))
    config.insert_json5("scouting/multicast/enabled", "false")
    return config


def peer_config(listen: Sequence[str] = (), connect: Sequence[str] = ()) -> zenoh.Config:
    """A peer session with explicit endpoints and scouting off (tests and benchmarks)."""
    config = zenoh.Config()
    config.insert_json5("mode", json.dumps("peer"))
    config.insert_json5("listen/endpoints", json.dumps(list(listen)))
    config.insert_json5("connect/endpoints", json.dumps(list(connect)))
    config.insert_json5("scouting/multicast/enabled", "false")
    return config
