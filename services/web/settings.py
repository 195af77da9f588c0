"""What ``specrepair web`` is told: where it listens and which stack it talks to, checked at the
boundary (a one-line ValueError)."""

from __future__ import annotations

import ipaddress
from collections.abc import Mapping
from dataclasses import dataclass, field

DEFAULT_LISTEN = "127.0.0.1:8080"


@dataclass(frozen=True)
class WebSettings:
    """``host``/``port``: where the page is served (beyond loopback only with ``tls`` and
    ``login``: ``check_beyond_loopback``); ``tls``: the certificate and key files (PEM) to serve
    HTTPS with; ``login``: nothing answers without a login (``services.web.login``);
    ``local``: a stack of its own for the duration (else the running one, at ``connect`` or
    where the settings say), of ``cells`` robots; ``environ``: what a local stack's processes
    start from."""

    host: str = "127.0.0.1"
    port: int = 8080
    local: bool = False
    connect: tuple[str, ...] | None = None
    environ: Mapping[str, str] | None = field(default=None, repr=False)
    tls: tuple[str, str] | None = None
    login: bool = False
    cells: int = 1

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"{'https' if self.tls else 'http'}://{host}:{self.port}"


def is_loopback(host: str) -> bool:
    return ipaddress.ip_address(host).is_loopback


def check_beyond_loopback(host: str, tls: tuple[str, str] | None, logins: bool) -> None:
    """ValueError unless the page may listen on ``host``: loopback, or with TLS and at least
    one login (a user or a link)."""
    if is_loopback(host):
        return
    if tls is None:
        raise ValueError(f"--listen {host}: beyond loopback only with TLS (--tls-cert PEM "
                         f"--tls-key PEM) and a login")
    if not logins:
        raise ValueError(f"--listen {host}: beyond loopback only with a login: add one with "
                         f"'specrepair web --add-user NAME' or '--token-link'")


def parse_listen(text: str, *, beyond: bool = False) -> tuple[str, int]:
    """``HOST:PORT`` (``[::1]:PORT`` for IPv6) on a loopback address (any address with
    ``beyond``: then ``check_beyond_loopback``); ValueError otherwise."""
    host, sep, port_text = text.strip().rpartition(":")
    if not sep or not host or not port_text.isdigit():
        raise ValueError(f"--listen {text!r}: expected HOST:PORT, e.g. {DEFAULT_LISTEN}")
    port = int(port_text)
    if not 0 < port < 65536:
        raise ValueError(f"--listen {text!r}: the port must be 1-65535")
    host = host[1:-1] if host.startswith("[") and host.endswith("]") else host
    if host == "localhost":
        host = "127.0.0.1"
    try:
        loopback = ipaddress.ip_address(host).is_loopback
    except ValueError:
        raise ValueError(f"--listen {text!r}: the host must be an IP address "
                         f"(127.0.0.1 or ::1)") from None
    if not loopback and not beyond:
        raise ValueError(f"--listen {text!r}: only a loopback address here")
    return host, port
