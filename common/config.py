"""The one bus configuration loader.

Where a session connects, in order of precedence:
1. ``--connect ENDPOINT`` on the command line (repeatable),
2. ``SPECREPAIR_ZENOH_CONNECT`` (comma-separated endpoints),
3. a Zenoh JSON5 config file named by ``ZENOH_CONFIG`` (used whole),
4. the default: a client of the router on ``tcp/127.0.0.1:7447``.

Multicast scouting is off unless a config file turns it on, and a client listens nowhere, so
nothing is reachable beyond 127.0.0.1 unless configured.

Trust (``common.credentials``, ``common.access``): a session opened for an identity presents that
identity's Zenoh user and password when its credential file exists; the stack's router
(``router_config`` with ``users_file``) refuses sessions without valid ones and enforces the
access-control rules. A router listens beyond loopback only on TLS endpoints (``tls/``, ``quic/``)
with a certificate and key (``$SPECREPAIR_TLS_CERT``, ``$SPECREPAIR_TLS_KEY``); a client checks
a TLS router against ``$SPECREPAIR_TLS_CA`` (default: ``$SPECREPAIR_TLS_CERT``, for a self-signed
certificate on the same machine).
"""

from __future__ import annotations

import ipaddress
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import msgspec
import zenoh

from common import access, credentials
from common.credentials import Credential, CredentialError

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
CONNECT_ENV = "SPECREPAIR_ZENOH_CONNECT"
CONFIG_ENV = "ZENOH_CONFIG"
TLS_CERT_ENV = "SPECREPAIR_TLS_CERT"
TLS_KEY_ENV = "SPECREPAIR_TLS_KEY"
TLS_CA_ENV = "SPECREPAIR_TLS_CA"
# Endpoints whose links are TLS; every other protocol is plain text.
TLS_PROTOCOLS = ("tls", "quic")
# Endpoints that cannot be reached from another machine whatever their address.
LOCAL_PROTOCOLS = ("unixsock-stream",)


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


class Tls(msgspec.Struct, frozen=True, kw_only=True):
    """The router's TLS certificate and private key (PEM files)."""

    certificate: str
    private_key: str


def protocol(endpoint: str) -> str:
    return endpoint.split("/", 1)[0].strip().lower()


def is_loopback(endpoint: str) -> bool:
    """True if nothing beyond this machine can reach ``endpoint`` (127.0.0.0/8, ::1,
    localhost, a Unix socket); any other address or host name counts as beyond."""
    if protocol(endpoint) in LOCAL_PROTOCOLS:
        return True
    address = endpoint.split("/", 1)[-1].split("#", 1)[0].split("?", 1)[0]
    host = address.rpartition(":")[0].strip("[]")
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def tls_settings(certificate: str | None = None, private_key: str | None = None,
                 environ: Mapping[str, str] | None = None) -> Tls | None:
    """The router's TLS files from the options, else the environment; None when neither."""
    environ = os.environ if environ is None else environ
    certificate = certificate or environ.get(TLS_CERT_ENV, "").strip() or None
    private_key = private_key or environ.get(TLS_KEY_ENV, "").strip() or None
    if certificate is None and private_key is None:
        return None
    if certificate is None or private_key is None:
        raise BusConfigError("TLS needs both a certificate and its private key "
                             f"(--tls-cert and --tls-key, or ${TLS_CERT_ENV} and ${TLS_KEY_ENV})")
    for path, what in ((certificate, "certificate"), (private_key, "private key")):
        if not os.path.isfile(path):
            raise BusConfigError(f"TLS {what}: no such file {path!r}")
    return Tls(certificate=os.path.abspath(certificate), private_key=os.path.abspath(private_key))


def check_listen(endpoints: Sequence[str], tls: Tls | None) -> None:
    """Refuse, with one line, to listen beyond loopback in plain text, or on TLS without a
    certificate."""
    for endpoint in endpoints:
        secure = protocol(endpoint) in TLS_PROTOCOLS
        if secure and tls is None:
            raise BusConfigError(f"{endpoint} needs a TLS certificate and key (--tls-cert and "
                                 f"--tls-key, or ${TLS_CERT_ENV} and ${TLS_KEY_ENV})")
        if not secure and not is_loopback(endpoint):
            raise BusConfigError(f"refusing to listen on {endpoint} without TLS: beyond "
                                 f"loopback listen on tls/HOST:PORT with --tls-cert and --tls-key")


def _insert(config: zenoh.Config, path: str, value: object) -> None:
    config.insert_json5(path, json.dumps(value))


def client_config(cli: Sequence[str] | None = None,
                  environ: dict[str, str] | None = None, *,
                  identity: str | None = None,
                  credential: Credential | None = None) -> zenoh.Config:
    """The config of a service or client session; it presents ``credential``, or the
    credential of ``identity`` when that identity has one (``common.credentials``)."""
    environ = dict(os.environ if environ is None else environ)
    endpoints = connect_endpoints(cli, environ)
    if endpoints is None:
        config = _base_config(environ)
    else:
        config = _base_config({k: v for k, v in environ.items() if k != CONFIG_ENV})
        _insert(config, "mode", "client")
        _insert(config, "connect/endpoints", endpoints)
        config.insert_json5("scouting/multicast/enabled", "false")
    if credential is None and identity is not None:
        try:
            credential = credentials.load(identity, credentials.auth_dir(environ))
        except CredentialError as exc:
            raise BusConfigError(str(exc)) from None
    if credential is not None and json.loads(config.get_json("transport/auth/usrpwd/user")) is None:
        _insert(config, "transport/auth/usrpwd/user", credential.user)
        _insert(config, "transport/auth/usrpwd/password", credential.password)
    if any(protocol(e) in TLS_PROTOCOLS for e in endpoints or []):
        ca = environ.get(TLS_CA_ENV, "").strip() or environ.get(TLS_CERT_ENV, "").strip()
        if ca:
            if not os.path.isfile(ca):
                raise BusConfigError(f"{TLS_CA_ENV}: no such file {ca!r}")
            _insert(config, "transport/link/tls/root_ca_certificate", os.path.abspath(ca))
    return config


class Join(msgspec.Struct, frozen=True, kw_only=True):
    """Where a joined machine's router connects (another stack's router, ``up --join``), as
    whom, which router it expects there, and the certificate its TLS link must present."""

    endpoint: str
    credential: Credential
    upstream: str          # the Zenoh id of that router
    ca: str | None = None  # a PEM file


def check_join(endpoint: str) -> str:
    """A router to join: TLS beyond loopback (plain TCP only on this machine)."""
    endpoint = _check_endpoint(endpoint, "--join")
    if protocol(endpoint) not in TLS_PROTOCOLS and not is_loopback(endpoint):
        raise BusConfigError(f"refusing to join {endpoint} without TLS: beyond loopback join "
                             f"tls/HOST:PORT")
    return endpoint


JOIN_TIMEOUT_MS = 15_000  # a joining router that reaches nobody by then exits, saying so


def router_document(listen: Sequence[str], *, users_file: str | None = None,
                    tls: Tls | None = None, machines: Sequence[str] = (),
                    zid: str | None = None, join: Join | None = None) -> dict:
    """The router's settings as a Zenoh config document: listening on ``listen``, scouting
    off, and with ``users_file`` user/password authentication and the stack's access-control
    rules (``common.access``), ``machines`` (issued credentials) among the users; its Zenoh id
    ``zid``; with ``join``, connected to another stack's router as a machine of it."""
    document: dict = {"mode": "router", "listen": {"endpoints": list(listen)},
                      "scouting": {"multicast": {"enabled": False}}}
    if zid is not None:
        document["id"] = zid
    if users_file is not None:
        document["transport"] = {"auth": {"usrpwd": {"dictionary_file": users_file}}}
        # a joined machine's router knows its own cells' robots and perceptions too
        own_cells = () if join is None else credentials.machine_identities(join.credential.user)
        document["access_control"] = access.access_control(
            (*credentials.IDENTITIES, *own_cells, *machines),
            upstream=None if join is None else join.upstream)
    if tls is not None:
        link = {"tls": {"listen_certificate": tls.certificate,
                        "listen_private_key": tls.private_key}}
        document.setdefault("transport", {})["link"] = link
    if join is not None:
        document["connect"] = {"endpoints": [join.endpoint], "exit_on_failure": True,
                               "timeout_ms": JOIN_TIMEOUT_MS}
        auth = document.setdefault("transport", {}).setdefault("auth", {})
        auth.setdefault("usrpwd", {}).update(user=join.credential.user,
                                             password=join.credential.password)
        if join.ca is not None:
            document["transport"].setdefault("link", {}).setdefault("tls", {})[
                "root_ca_certificate"] = join.ca
    return document


def router_config(listen: Sequence[str] = (DEFAULT_ENDPOINT,),
                  environ: dict[str, str] | None = None, *,
                  users_file: str | Path | None = None, tls: Tls | None = None,
                  machines: Sequence[str] = (), zid: str | None = None,
                  join: Join | None = None) -> zenoh.Config:
    """The config of a router: listen on ``listen``, scouting off; with ``users_file`` (the
    stack's router) it authenticates every session and enforces the access-control rules;
    ``machines``, ``zid`` and ``join`` as ``router_document`` says."""
    environ = dict(os.environ if environ is None else environ)
    endpoints = [_check_endpoint(e, "--listen") for e in listen]
    config = _base_config(environ) if environ.get(CONFIG_ENV) else zenoh.Config()
    _insert(config, "mode", "router")
    _insert(config, "listen/endpoints", endpoints)
    config.insert_json5("scouting/multicast/enabled", "false")
    document = router_document(endpoints, users_file=None if users_file is None
                               else str(users_file), tls=tls, machines=machines, zid=zid,
                               join=join)
    for path in ("id", "connect"):
        if path in document:
            _insert(config, path, document[path])
    if "auth" in document.get("transport", {}):
        _insert(config, "transport/auth/usrpwd", document["transport"]["auth"]["usrpwd"])
    if users_file is not None:
        _insert(config, "access_control", document["access_control"])
    for name, value in document.get("transport", {}).get("link", {}).get("tls", {}).items():
        _insert(config, f"transport/link/tls/{name}", value)
    return config
