"""The stack's credentials: one Zenoh user and password per service, one for the command line
and one for the web page (``specrepair web``).

They live in ``<state dir>/auth`` (``$SPECREPAIR_AUTH_DIR`` overrides it; compose points it at
``/run/secrets``), a directory of mode 0700 whose files are all 0600:

- ``<identity>.json`` — ``{"user": ..., "password": ...}``, what that identity's sessions present
  (Zenoh's ``transport/auth/usrpwd``); the user name is the identity's name;
- ``users.txt`` — the router's ``dictionary_file``: one ``user:password`` line per identity;
- ``compose-router.json5`` — the whole config of the official ``eclipse/zenoh`` router container
  in ``compose.yaml``: the same authentication and access-control rules as ``specrepair router``;
- ``router-id`` — the Zenoh id of this stack's router (so that a machine joining it knows it);
- ``machines/<name>.json`` — the credential issued to another machine (``issue``): its router
  joins this one's as the user ``<name>``, with the grants of the services a machine may run
  there (``common.access.MACHINE_SERVICES``).

``issue`` writes the one file to copy to that machine (``<name>.join.json``: the user and
password, this router's id and, for TLS, the certificate to trust); ``read_join`` reads it there.

On a machine that joined another stack as ``<name>`` (``up --join``), its cells are
``<name>-c1`` ... and their robots and perceptions the users ``robot-<name>-c1``, ... of that
machine's own router (``machine_identities``), made there by ``ensure(directory, name)``.

``ensure`` creates what is missing on first use (passwords from the ``secrets`` module) and never
replaces a password that exists, so that two stacks started at once agree on them.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import secrets
import stat
import tempfile
from collections.abc import Mapping
from pathlib import Path

import msgspec

from common.keys import CELL_SERVICES, DEFAULT_CELL, SERVICES
from common.paths import state_dir

CLI = "cli"
WEB = "web"  # the web page's server: a front end, like the command line
# A stack's cells are c1 ... c8: cell c1's robot and perception are the users ``robot`` and
# ``perception``, another cell's ``robot-c2``, ``perception-c2``, ... (each may use only its
# own cell's keys: ``common.access``).
MAX_CELLS = 8
CELLS = tuple(f"c{k}" for k in range(1, MAX_CELLS + 1))


def cell_identity(service: str, cell: str) -> str:
    """The Zenoh user of ``cell``'s robot or perception."""
    return service if cell == DEFAULT_CELL else f"{service}-{cell}"


def cell_ids(count: int, machine: str | None = None) -> list[str]:
    """The ids of a stack's ``count`` cells: ``c1`` ... on the first machine, ``<machine>-c1``
    ... on a machine that joined it as ``machine`` (so that no two machines' cells collide)."""
    if not 1 <= count <= MAX_CELLS:
        raise ValueError(f"a stack has 1 to {MAX_CELLS} cells, not {count}")
    return [cell if machine is None else f"{machine}-{cell}" for cell in CELLS[:count]]


def machine_identities(machine: str) -> tuple[str, ...]:
    """The users of the robots and perceptions a joined machine ``machine`` may run (its cells
    ``<machine>-c1`` ... ``<machine>-c8``), on that machine's own router."""
    return tuple(cell_identity(s, c) for c in cell_ids(MAX_CELLS, machine)
                 for s in CELL_SERVICES)


_MACHINE_CELL_IDENTITY = re.compile(r"^(robot|perception)-([a-z0-9][a-z0-9-]{0,23})-c[1-8]$")


def is_identity(name: str) -> bool:
    """Whether ``name`` is a user of a stack's own: a service, a front end, a cell's robot or
    perception (a joined machine's cells' among them: ``robot-b-c1``)."""
    if name in IDENTITIES:
        return True
    found = _MACHINE_CELL_IDENTITY.match(name) if isinstance(name, str) else None
    return found is not None and _MACHINE.match(found.group(2)) is not None \
        and found.group(2) not in IDENTITIES


def identity_cell(identity: str) -> tuple[str, str | None]:
    """The service and cell of an identity (``robot-c2``: robot, c2; ``robot``: robot, c1;
    ``dialog``: dialog, None)."""
    service, _, cell = identity.partition("-")
    if service in CELL_SERVICES:
        return service, cell or DEFAULT_CELL
    return identity, None


IDENTITIES = (*SERVICES, CLI, WEB, *(cell_identity(s, c) for c in CELLS[1:]
                                    for s in CELL_SERVICES))
AUTH_DIR_ENV = "SPECREPAIR_AUTH_DIR"
USERS_FILE = "users.txt"
COMPOSE_ROUTER_FILE = "compose-router.json5"
PASSWORD_BYTES = 32  # 256 bits, 43 URL-safe characters
MAX_FILE_BYTES = 4_096

_PASSWORD = re.compile(r"^[A-Za-z0-9_-]{32,128}$")
MACHINES_DIR = "machines"
ROUTER_ID_FILE = "router-id"
_ROUTER_ID = re.compile(r"^[1-9a-f][0-9a-f]{31}$")
_MACHINE = re.compile(r"^[a-z0-9][a-z0-9-]{0,23}$")
MAX_CA_BYTES = 64 * 1024


class CredentialError(RuntimeError):
    """Credentials that cannot be created or read; the message names the file."""


class Credential(msgspec.Struct, frozen=True, kw_only=True):
    """What one identity presents to the router."""

    user: str
    password: str

    def __repr__(self) -> str:  # never print a password by accident
        return f"Credential(user={self.user!r}, password=<hidden>)"


# --- pure --------------------------------------------------------------------------------------

def check_identity(identity: str) -> str:
    if not is_identity(identity):
        raise ValueError(f"unknown identity {identity!r} (known: {', '.join(IDENTITIES)})")
    return identity


def new_credential(identity: str) -> Credential:
    """A fresh random password for ``identity``."""
    return Credential(user=check_identity(identity),
                      password=secrets.token_urlsafe(PASSWORD_BYTES))


def encode_credential(credential: Credential) -> bytes:
    return json.dumps({"user": credential.user, "password": credential.password}).encode() + b"\n"


def check_machine(name: str) -> str:
    """``name`` if it can name a machine that joins (1-24 of a-z, 0-9, '-'; not an identity's)."""
    if not isinstance(name, str) or not _MACHINE.match(name):
        raise ValueError(f"bad machine name {name!r}: 1-24 of a-z, 0-9 and '-', not starting "
                         f"with '-'")
    if name in IDENTITIES:
        raise ValueError(f"{name!r} is the name of an identity of the stack; pick another")
    return name


def decode_credential(data: bytes, origin: str, *, machine: bool = False) -> Credential:
    """Parse an ``<identity>.json`` file (with ``machine``: a ``machines/<name>.json``);
    CredentialError naming ``origin`` if it is not one."""
    try:
        credential = msgspec.json.decode(data, type=Credential)
    except (msgspec.DecodeError, msgspec.ValidationError) as exc:
        raise CredentialError(f"{origin} is not a credential file: {exc}") from None
    if machine:
        try:
            check_machine(credential.user)
        except ValueError as exc:
            raise CredentialError(f"{origin}: {exc}") from None
    elif not is_identity(credential.user):
        raise CredentialError(f"{origin}: unknown user {credential.user!r}")
    if not _PASSWORD.match(credential.password):
        raise CredentialError(f"{origin}: the password is not one specrepair made "
                              f"(32-128 URL-safe characters)")
    return credential


def dictionary_text(credentials: Mapping[str, Credential]) -> str:
    """The router's ``dictionary_file``: ``user:password`` per line, in identity order, then
    the machines' in name order."""
    names = [*(i for i in IDENTITIES if i in credentials),
             *sorted(n for n in credentials if n not in IDENTITIES)]
    return "".join(f"{credentials[n].user}:{credentials[n].password}\n" for n in names)


# --- files -------------------------------------------------------------------------------------

def auth_dir(environ: Mapping[str, str] | None = None) -> Path:
    """Where the credentials are: ``$SPECREPAIR_AUTH_DIR``, else ``<state dir>/auth``."""
    environ = os.environ if environ is None else environ
    override = environ.get(AUTH_DIR_ENV, "").strip()
    return Path(override) if override else state_dir(environ) / "auth"


def credential_path(identity: str, directory: Path) -> Path:
    return directory / f"{check_identity(identity)}.json"


def users_path(directory: Path) -> Path:
    return directory / USERS_FILE


def private_dir(directory: Path) -> None:
    """Create ``directory`` (0700), or tighten it to 0700 if it is ours and looser."""
    try:
        directory.mkdir(mode=0o700, parents=True, exist_ok=True)
        info = directory.stat()
    except OSError as exc:
        raise CredentialError(f"cannot create the credentials directory {directory}: "
                              f"{exc.strerror}") from None
    if info.st_uid != os.getuid():
        raise CredentialError(f"the credentials directory {directory} belongs to another user "
                              f"(uid {info.st_uid})")
    if stat.S_IMODE(info.st_mode) != 0o700:
        os.chmod(directory, 0o700)


def write_private(path: Path, data: bytes, *, replace: bool = True) -> bool:
    """Write ``data`` to ``path`` with mode 0600, atomically. With ``replace`` False an existing
    file wins (False is returned); the file is never seen half-written either way."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)  # mode 0600
    try:
        with os.fdopen(fd, "wb") as out:
            out.write(data)
            out.flush()
            os.fsync(out.fileno())
        if replace:
            os.replace(tmp, path)
            return True
        try:
            os.link(tmp, path)  # fails if another process made it first
        except FileExistsError:
            return False
        return True
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


def _read_private(path: Path) -> bytes:
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
    except OSError as exc:
        raise CredentialError(f"cannot read {path}: {exc.strerror}") from None
    with os.fdopen(fd, "rb") as file:
        info = os.fstat(file.fileno())
        if not stat.S_ISREG(info.st_mode):
            raise CredentialError(f"{path} is not a regular file")
        data = file.read(MAX_FILE_BYTES + 1)
    if len(data) > MAX_FILE_BYTES:
        raise CredentialError(f"{path} is larger than {MAX_FILE_BYTES} bytes")
    return data


def load(identity: str, directory: Path | None = None) -> Credential | None:
    """``identity``'s credential, or None if it has none yet; CredentialError if unreadable."""
    directory = auth_dir() if directory is None else directory
    path = credential_path(identity, directory)
    if not path.exists():
        return None
    credential = decode_credential(_read_private(path), str(path))
    if credential.user != identity:
        raise CredentialError(f"{path} holds the credential of {credential.user!r}, "
                              f"not of {identity!r}")
    return credential


SHARED_CLI_DIR = "specrepair-cli"  # beside the state directory (``share_cli``)


def shared_cli_dir(environ: Mapping[str, str] | None = None) -> Path:
    """Where ``share_cli`` puts the ``cli`` credential for a group: beside the state directory
    (which stays 0700), so that the group reaches it without entering that."""
    return state_dir(environ).parent / SHARED_CLI_DIR


def share_cli(group: str, directory: Path, target: Path) -> Path:
    """Copy the ``cli`` credential (and only it) from ``directory`` into ``target``: the folder
    0750 and the file 0640, both of ``group``, so that its members drive the robot as ``cli``
    (with ``SPECREPAIR_AUTH_DIR=target``) while every service's credential stays readable by
    this user alone. The path of the copy; CredentialError for an unknown group or a target
    that is not ours."""
    import grp
    try:
        gid = grp.getgrnam(group).gr_gid
    except KeyError:
        raise CredentialError(f"no group {group!r} on this machine") from None
    credential = load(CLI, directory)
    if credential is None:
        raise CredentialError(f"no cli credential in {directory} yet")
    try:
        target.mkdir(mode=0o750, parents=True, exist_ok=True)
        info = os.lstat(target)
    except OSError as exc:
        raise CredentialError(f"cannot create {target}: {exc.strerror}") from None
    if not stat.S_ISDIR(info.st_mode) or info.st_uid != os.getuid():
        raise CredentialError(f"{target} is not a directory of this user's")
    others = sorted(p.name for p in target.iterdir() if p.name != f"{CLI}.json")
    if others:
        raise CredentialError(f"{target} holds more than the cli credential ({others[0]}); "
                              f"share into a folder of its own")
    os.chown(target, -1, gid)
    os.chmod(target, 0o750)
    path = credential_path(CLI, target)
    write_private(path, encode_credential(credential))
    os.chown(path, -1, gid)
    os.chmod(path, 0o640)
    return path


def machines(directory: Path) -> dict[str, Credential]:
    """The credentials issued to other machines (``issue``), by name."""
    folder = directory / MACHINES_DIR
    found: dict[str, Credential] = {}
    if not folder.is_dir():
        return found
    for path in sorted(folder.glob("*.json")):
        credential = decode_credential(_read_private(path), str(path), machine=True)
        if f"{credential.user}.json" != path.name:
            raise CredentialError(f"{path} holds the credential of {credential.user!r}")
        found[credential.user] = credential
    return found


def router_id(directory: Path) -> str:
    """This stack's router's Zenoh id (made on first use, kept): what a joining machine's
    router trusts as its upstream."""
    path = directory / ROUTER_ID_FILE
    if not path.exists():
        while True:
            made = secrets.token_hex(16)
            if _ROUTER_ID.match(made):  # no leading zero: Zenoh would print it shorter
                break
        write_private(path, made.encode() + b"\n", replace=False)
    text = _read_private(path).decode(errors="replace").strip()
    if not _ROUTER_ID.match(text):
        raise CredentialError(f"{path} is not a router id (32 hex digits)")
    return text


class JoinFile(msgspec.Struct, frozen=True, kw_only=True):
    """What ``credentials --issue NAME`` writes for another machine to join this stack."""

    specrepair_join: int = 1
    name: str
    user: str
    password: str
    router_id: str       # the Zenoh id of the router it joins
    ca: str | None = None  # PEM of the certificate its TLS link must present (or its CA)

    def __repr__(self) -> str:
        return f"JoinFile(name={self.name!r}, password=<hidden>)"

    @property
    def credential(self) -> Credential:
        return Credential(user=self.user, password=self.password)


def issue(name: str, directory: Path, *, ca_pem: str | None = None) -> JoinFile:
    """A credential for machine ``name`` (made once, kept in ``machines/``; the router knows it
    from its next start), and the join file that carries it there."""
    try:
        check_machine(name)
    except ValueError as exc:
        raise CredentialError(str(exc)) from None
    private_dir(directory)
    folder = directory / MACHINES_DIR
    private_dir(folder)
    path = folder / f"{name}.json"
    if not path.exists():
        write_private(path, encode_credential(Credential(
            user=name, password=secrets.token_urlsafe(PASSWORD_BYTES))), replace=False)
    credential = decode_credential(_read_private(path), str(path), machine=True)
    ensure(directory)  # users.txt with it
    return JoinFile(name=name, user=credential.user, password=credential.password,
                    router_id=router_id(directory), ca=ca_pem)


def encode_join(join: JoinFile) -> bytes:
    return msgspec.json.encode(join) + b"\n"


def read_join(path: Path) -> JoinFile:
    """A join file as ``issue`` wrote it; CredentialError naming the file otherwise."""
    fd = None
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
        with os.fdopen(fd, "rb") as file:
            fd = None
            if not stat.S_ISREG(os.fstat(file.fileno()).st_mode):
                raise CredentialError(f"{path} is not a regular file")
            data = file.read(MAX_CA_BYTES + MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise CredentialError(f"cannot read {path}: {exc.strerror}") from None
    if len(data) > MAX_CA_BYTES + MAX_FILE_BYTES:
        raise CredentialError(f"{path} is too large for a join file")
    try:
        join = msgspec.json.decode(data, type=JoinFile)
        check_machine(join.name)
    except (msgspec.DecodeError, msgspec.ValidationError, ValueError) as exc:
        raise CredentialError(f"{path} is not a join file from 'specrepair credentials "
                              f"--issue': {exc}") from None
    if join.user != join.name or not _PASSWORD.match(join.password) \
            or not _ROUTER_ID.match(join.router_id):
        raise CredentialError(f"{path} is not a join file from 'specrepair credentials --issue'")
    if join.ca is not None and "-----BEGIN CERTIFICATE-----" not in join.ca:
        raise CredentialError(f"{path}: its certificate is not PEM")
    return join


def ensure(directory: Path | None = None, machine: str | None = None) -> dict[str, Credential]:
    """Every identity's credential, creating the missing ones, and ``users.txt`` to match
    (with the machines issued a credential); on a machine that joined a stack as ``machine``,
    its cells' robots and perceptions too (``machine_identities``)."""
    directory = auth_dir() if directory is None else directory
    private_dir(directory)
    credentials: dict[str, Credential] = {}
    for identity in (*IDENTITIES, *(machine_identities(machine) if machine else ())):
        path = credential_path(identity, directory)
        if not path.exists():
            write_private(path, encode_credential(new_credential(identity)), replace=False)
        credentials[identity] = load(identity, directory)
        if stat.S_IMODE(path.stat().st_mode) != 0o600:
            os.chmod(path, 0o600)
    dictionary = dictionary_text({**credentials, **machines(directory)}).encode()
    users = users_path(directory)
    if not users.exists() or _read_private(users) != dictionary:
        write_private(users, dictionary)
    return credentials
