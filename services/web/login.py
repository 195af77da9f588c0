"""Who may use the page beyond loopback: people with a password (``specrepair web --add-user
NAME``) and study participants with a link of their own (``specrepair web --token-link``).

Both live in ``<state dir>/web/logins.json`` (0600): a password as its scrypt hash with a salt
of its own, a link's token as its SHA-256; neither is kept in the clear. A login gives the
browser an unguessable cookie (HttpOnly, Secure, SameSite=Strict) that the server remembers for
``LOGIN_HOURS``; nothing else of the page answers without it. Pure but for the file.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import os
import re
import secrets
import time
from dataclasses import dataclass, field
from pathlib import Path

NAME = re.compile(r"^[a-z0-9][a-z0-9_.-]{0,31}$")
MIN_PASSWORD = 8
SCRYPT = {"n": 2 ** 14, "r": 8, "p": 1}   # about 50 ms a check here
LOGIN_HOURS = 12
MAX_LOGINS = 10_000


class LoginError(ValueError):
    """A user, password or file that cannot be used; one line."""


def _scrypt(password: str, salt: bytes) -> bytes:
    return hashlib.scrypt(password.encode(), salt=salt, dklen=32, **SCRYPT)


def _digest(token: str) -> str:
    return hashlib.sha256(token.encode()).hexdigest()


@dataclass
class Logins:
    """The users and links of ``path``, and the browsers logged in now (in memory)."""

    path: Path
    users: dict[str, str] = field(default_factory=dict)     # name -> "salt$hash" (hex)
    links: dict[str, str] = field(default_factory=dict)     # sha256(token) -> who it is for
    _sessions: dict[str, tuple[str, float]] = field(default_factory=dict)

    @classmethod
    def load(cls, path: Path) -> "Logins":
        """The logins of ``path`` (none when it does not exist); LoginError for a bad file."""
        logins = cls(path)
        try:
            data = json.loads(path.read_text())
        except FileNotFoundError:
            return logins
        except (OSError, ValueError) as exc:
            raise LoginError(f"cannot read {path}: {exc}") from None
        if not isinstance(data, dict):
            raise LoginError(f"{path} is not a logins file")
        logins.users = {str(k): str(v) for k, v in dict(data.get("users", {})).items()}
        logins.links = {str(k): str(v) for k, v in dict(data.get("links", {})).items()}
        return logins

    @property
    def any(self) -> bool:
        return bool(self.users or self.links)

    def save(self) -> None:
        self.path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        temporary = self.path.with_name(self.path.name + ".new")
        fd = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_NOFOLLOW, 0o600)
        with os.fdopen(fd, "w") as file:
            json.dump({"users": self.users, "links": self.links}, file, indent=1)
        os.replace(temporary, self.path)

    def add_user(self, name: str, password: str) -> None:
        if not NAME.match(name):
            raise LoginError(f"a user name is lower-case letters, digits, '_', '.', '-' (at most "
                             f"32), not {name!r}")
        if len(password) < MIN_PASSWORD:
            raise LoginError(f"the password must have at least {MIN_PASSWORD} characters")
        salt = secrets.token_bytes(16)
        self.users[name] = f"{salt.hex()}${_scrypt(password, salt).hex()}"

    def add_link(self, note: str = "participant") -> str:
        """A new link's token (shown once; only its hash is kept)."""
        token = secrets.token_urlsafe(32)
        self.links[_digest(token)] = note[:64]
        return token

    def check_password(self, name: str, password: str) -> bool:
        stored = self.users.get(name)
        salt_hex, _, hashed = (stored or "00" * 16 + "$").partition("$")
        given = _scrypt(password[:1024], bytes.fromhex(salt_hex)).hex()  # the same work for
        return stored is not None and hmac.compare_digest(given, hashed)  # a name we lack

    def check_link(self, token: str) -> str | None:
        """Who the link is for, when ``token`` is one of ours."""
        digest = _digest(token[:256])
        return next((who for known, who in self.links.items()
                     if hmac.compare_digest(known, digest)), None)

    def start(self, who: str, now: float | None = None) -> str:
        """A new login's cookie value for ``who``."""
        now = time.time() if now is None else now
        if len(self._sessions) >= MAX_LOGINS:
            self._sessions = {k: v for k, v in self._sessions.items() if v[1] > now}
        cookie = secrets.token_urlsafe(32)
        self._sessions[cookie] = (who, now + LOGIN_HOURS * 3600)
        return cookie

    def who(self, cookie: str | None, now: float | None = None) -> str | None:
        """Who the login cookie is for, while it lasts."""
        if not cookie:
            return None
        found = self._sessions.get(cookie)
        now = time.time() if now is None else now
        if found is None or found[1] < now:
            self._sessions.pop(cookie, None)
            return None
        return found[0]


def logins_path(state: Path) -> Path:
    return state / "web" / "logins.json"
