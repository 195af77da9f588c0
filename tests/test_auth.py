"""Trust on the bus, on a real Zenoh router with the stack's authentication and access-control
rules: credentials made private and kept, clients without them refused, every identity held to
its own keys, listening beyond loopback only over TLS, and the compose router's config the same.

"Not delivered" is shown with a barrier: after the refused message the sender sends one it may
send, on the same link, which reaches the observer (directly or through an echo); the router
handles one link's messages in order, so had the first been let through it would have arrived
before.
"""

from __future__ import annotations

import json
import os
import queue
import shutil
import stat
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import msgspec
import pytest
import zenoh

from common import access, credentials, keys
from common.client import BusClient, NoReply, Unreachable
from common.codec import reply_codec, request_codec, sample_codec
from common.config import (BusConfigError, check_listen, client_config, is_loopback,
                           router_config, tls_settings)
from common.credentials import Credential, CredentialError
from common.messages import GroundReply, RobotStatus, Say, Utterance, WorldState
from common.scenes import load_scene
from common.stack import local_endpoint
from common.stack import free_endpoint, free_port
from tests.waiting import wait_for

SCENE = load_scene("sorting-01")


# --- credentials ---------------------------------------------------------------------------------

def test_credentials_are_made_private_once_and_kept(tmp_path):
    directory = tmp_path / "state" / "auth"
    made = credentials.ensure(directory)
    assert sorted(made) == sorted(credentials.IDENTITIES)
    assert stat.S_IMODE(directory.stat().st_mode) == 0o700
    for path in directory.iterdir():
        assert stat.S_IMODE(path.stat().st_mode) == 0o600, path
    assert len({c.password for c in made.values()}) == len(made)  # each its own
    assert all(len(c.password) >= 43 for c in made.values())      # 256 bits
    users = (directory / "users.txt").read_text().splitlines()
    assert users == [f"{i}:{made[i].password}" for i in credentials.IDENTITIES]
    assert credentials.ensure(directory) == made                   # never replaced
    assert credentials.load("robot", directory) == made["robot"]
    assert "password=<hidden>" in repr(made["robot"]) and made["robot"].password not in repr(
        made["robot"])


def test_credentials_made_by_two_processes_at_once_agree(tmp_path):
    results: list[dict] = []
    threads = [threading.Thread(target=lambda: results.append(credentials.ensure(tmp_path / "a")))
               for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert len(results) == 4 and all(r == results[0] for r in results)


def test_a_missing_users_file_or_a_loose_mode_is_mended(tmp_path):
    made = credentials.ensure(tmp_path)
    (tmp_path / "users.txt").unlink()
    os.chmod(tmp_path / "cli.json", 0o644)
    os.chmod(tmp_path, 0o755)
    assert credentials.ensure(tmp_path) == made
    assert (tmp_path / "users.txt").read_text().count("\n") == len(made)
    assert stat.S_IMODE((tmp_path / "cli.json").stat().st_mode) == 0o600
    assert stat.S_IMODE(tmp_path.stat().st_mode) == 0o700


@pytest.mark.parametrize("content,reason", [
    (b"not json", "not a credential file"),
    (b'{"user": "mallory", "password": "' + b"x" * 43 + b'"}', "unknown user"),
    (b'{"user": "cli", "password": "short"}', "not one specrepair made"),
    (b'{"user": "robot", "password": "' + b"x" * 43 + b'"}', "not of 'cli'"),
])
def test_a_bad_credential_file_is_named(tmp_path, content, reason):
    (tmp_path / "cli.json").write_bytes(content)
    with pytest.raises(CredentialError, match=reason):
        credentials.load("cli", tmp_path)
    with pytest.raises(BusConfigError, match=reason):  # and a session is not opened with it
        client_config(["tcp/127.0.0.1:1"], {"SPECREPAIR_AUTH_DIR": str(tmp_path)},
                      identity="cli")


def test_a_session_presents_its_identity_s_credential(tmp_path):
    made = credentials.ensure(tmp_path / "auth")
    config = client_config(["tcp/127.0.0.1:1"], {"SPECREPAIR_HOME": str(tmp_path)},
                           identity="dialog")
    assert json.loads(config.get_json("transport/auth/usrpwd/user")) == "dialog"
    assert json.loads(config.get_json("transport/auth/usrpwd/password")) == made["dialog"].password
    none = client_config(["tcp/127.0.0.1:1"], {"SPECREPAIR_HOME": str(tmp_path / "elsewhere")},
                         identity="dialog")
    assert json.loads(none.get_json("transport/auth/usrpwd/user")) is None


# --- where a router may listen ----------------------------------------------------------------------

@pytest.mark.parametrize("endpoint,loopback", [
    ("tcp/127.0.0.1:7447", True), ("tcp/127.3.2.1:7447", True), ("tcp/[::1]:7447", True),
    ("tcp/localhost:7447", True), ("unixsock-stream//tmp/z.sock", True),
    ("tcp/0.0.0.0:7447", False), ("tcp/[::]:7447", False), ("tcp/192.168.1.4:7447", False),
    ("udp/10.0.0.1:7447", False), ("tcp/robot.example.org:7447", False),
    ("tls/0.0.0.0:7447", False),
])
def test_loopback_endpoints(endpoint, loopback):
    assert is_loopback(endpoint) is loopback


def test_listening_beyond_loopback_needs_tls(tmp_path):
    with pytest.raises(BusConfigError) as refused:
        check_listen(["tcp/127.0.0.1:7447", "tcp/0.0.0.0:7448"], None)
    assert "\n" not in str(refused.value)
    assert str(refused.value).startswith("refusing to listen on tcp/0.0.0.0:7448 without TLS")
    with pytest.raises(BusConfigError, match="needs a TLS certificate"):
        check_listen(["tls/0.0.0.0:7447"], None)
    cert, key = tmp_path / "c.pem", tmp_path / "k.pem"
    cert.write_text("x")
    key.write_text("y")
    tls = tls_settings(str(cert), str(key), {})
    check_listen(["tls/0.0.0.0:7447", "tcp/127.0.0.1:7448"], tls)
    with pytest.raises(BusConfigError, match="without TLS"):  # TLS does not cover plain tcp
        check_listen(["tcp/0.0.0.0:7447"], tls)
    with pytest.raises(BusConfigError, match="both a certificate and its private key"):
        tls_settings(str(cert), None, {})
    with pytest.raises(BusConfigError, match="no such file"):
        tls_settings(str(cert), str(tmp_path / "none.pem"), {})


def _cli(*args: str, env: dict, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "services.cli", *args], env=env, text=True,
                          capture_output=True, timeout=timeout)


def test_router_and_up_refuse_to_listen_beyond_loopback_in_plain_text(tmp_path):
    env = dict(os.environ, SPECREPAIR_HOME=str(tmp_path))
    for command in (["router"], ["up", "--detach"]):
        run = _cli(*command, "--listen", "tcp/0.0.0.0:7447", env=env)
        assert run.returncode == 2, run.stderr
        assert run.stderr.strip().splitlines() == [
            f"specrepair {command[0]}: refusing to listen on tcp/0.0.0.0:7447 without TLS: "
            f"beyond loopback listen on tls/HOST:PORT with --tls-cert and --tls-key"]
    assert not (tmp_path / "run" / "stack.json").exists()


# --- the router's rules ---------------------------------------------------------------------------

class SecureRouter:
    """A router with the stack's authentication and rules on a free loopback port."""

    def __init__(self, directory: Path):
        self.credentials = credentials.ensure(directory)
        self.users = credentials.users_path(directory)
        self.endpoint = free_endpoint()

    def client(self, identity: str | None) -> BusClient:
        credential = None if identity is None else self.credentials[identity]
        return BusClient(client_config([self.endpoint], {}, credential=credential))


@pytest.fixture(scope="module")
def secure(tmp_path_factory) -> Iterator[SecureRouter]:
    router = SecureRouter(tmp_path_factory.mktemp("auth"))
    with zenoh.open(router_config([router.endpoint], {}, users_file=router.users)):
        yield router


def test_a_client_without_credentials_or_with_wrong_ones_is_refused(secure):
    with pytest.raises(Unreachable):
        secure.client(None).__enter__()
    forged = Credential(user="robot", password=secure.credentials["cli"].password)
    with pytest.raises(Unreachable):
        BusClient(client_config([secure.endpoint], {}, credential=forged)).__enter__()
    for identity in credentials.IDENTITIES:
        with secure.client(identity) as client:
            assert client.session is not None


class Inbox:
    """What one session receives on some keys, decoded, in order."""

    def __init__(self, client: BusClient, *keys_: str):
        self.items: queue.Queue = queue.Queue()
        self.subscribers = [client.session.declare_subscriber(
            k, lambda s: self.items.put((str(s.key_expr), s.payload.to_bytes()))) for k in keys_]

    def until(self, key: str, payload: bytes, timeout: float = 10.0) -> list[tuple[str, bytes]]:
        """Everything received until (and without) ``payload`` on ``key``."""
        seen = []
        while True:
            item = self.items.get(timeout=timeout)
            if item == (key, payload):
                return seen
            seen.append(item)


def _encode(key: str, message) -> bytes:
    return sample_codec(key).encode(message)


def _wait_matched(client: BusClient, key: str) -> None:
    probe = client.session.declare_publisher(key)
    wait_for(lambda: probe.matching_status.matching, what=f"a subscriber of {key}")
    probe.undeclare()


# cell c1's keys, the users ``robot`` and ``perception``'s own (a cell key has * for the cell)
C1_STATUS, C1_WORLD, C1_RGBD = (keys.at(k, "c1") for k in (keys.STATUS, keys.WORLD, keys.RGBD))

FAKE_STATUS = RobotStatus(run_id="run-1", state="done", sim_time=1.0, final_world=SCENE)
FAKE_SAY = Say(session_id="s-victim", kind="done", text="Done: the task is complete.")
FAKE_WORLD = WorldState(world=SCENE, sensors={}, scene_epoch=1)


def test_only_the_robot_puts_status_and_nobody_else_what_is_not_theirs(secure):
    with secure.client("dialog") as dialog, secure.client("cli") as cli, \
            secure.client("robot") as robot, secure.client("perception") as perception:
        inbox = Inbox(dialog, keys.STATUS, keys.UTTERANCE)
        _wait_matched(cli, keys.UTTERANCE)
        fake = _encode(keys.STATUS, FAKE_STATUS)
        for sender in (cli, perception):
            sender.session.put(C1_STATUS, fake)
        barrier = _encode(keys.UTTERANCE, Utterance(session_id="s-1", text="barrier"))
        cli.session.put(keys.UTTERANCE, barrier)
        assert inbox.until(keys.UTTERANCE, barrier) == []
        real = _encode(keys.STATUS, msgspec.structs.replace(FAKE_STATUS, state="running"))
        robot.session.put(C1_STATUS, real)
        assert inbox.until(C1_STATUS, real) == []  # the robot's own does arrive


def test_the_command_line_sees_say_status_and_world_but_never_an_utterance(secure):
    # A stand-in dialog echoes each utterance as a Say: the barrier for a Say observer.
    with secure.client("dialog") as dialog, secure.client("cli") as attacker, \
            secure.client("cli") as observer, secure.client("perception") as perception:
        def echo(sample: zenoh.Sample) -> None:
            said = sample_codec(keys.UTTERANCE).decode(sample.payload.to_bytes())
            dialog.session.put(keys.session_say(said.session_id), _encode(keys.SESSION_SAY, Say(
                session_id=said.session_id, kind="info", text=said.text)))
        echoing = dialog.session.declare_subscriber(keys.UTTERANCE, echo)
        inbox = Inbox(observer, access.MONITOR_KEYEXPR)   # as `specrepair monitor` does
        _wait_matched(attacker, keys.UTTERANCE)
        _wait_matched(dialog, keys.session_say("s-2"))
        attacker.session.put(keys.session_say(FAKE_SAY.session_id), _encode(keys.SESSION_SAY,
                                                                            FAKE_SAY))
        attacker.session.put(C1_WORLD, _encode(keys.WORLD, FAKE_WORLD))
        attacker.session.put(C1_RGBD, b"\x00" * 64)
        attacker.session.put(keys.UTTERANCE, _encode(keys.UTTERANCE, Utterance(
            session_id="s-2", text="echo me", token="t" * 43)))
        echoed = _encode(keys.SESSION_SAY, Say(session_id="s-2", kind="info", text="echo me"))
        assert inbox.until(keys.session_say("s-2"), echoed) == []  # no fake, and no utterance (no token)
        world = _encode(keys.WORLD, msgspec.structs.replace(FAKE_WORLD, frame_seq=3))
        perception.session.put(C1_WORLD, world)
        assert inbox.until(C1_WORLD, world) == []
        echoing.undeclare()


def test_a_queryable_answers_only_for_its_owner(secure):
    ground_reply = reply_codec(keys.GROUND).encode(GroundReply(task="sorting"))
    forged = reply_codec(keys.GROUND).encode(GroundReply(task="stacking"))
    with secure.client("cli") as attacker, secure.client("dialog") as dialog, \
            secure.client("grounder") as grounder, secure.client("robot") as robot:
        inbox = Inbox(dialog, keys.UTTERANCE)
        _wait_matched(attacker, keys.UTTERANCE)
        impostors = [s.session.declare_queryable(
            keys.GROUND, lambda q: q.reply(keys.GROUND, forged)) for s in (attacker, robot)]
        barrier = _encode(keys.UTTERANCE, Utterance(session_id="s-3", text="declared"))
        attacker.session.put(keys.UTTERANCE, barrier)
        inbox.until(keys.UTTERANCE, barrier)
        payload = request_codec(keys.GROUND).encode(EXAMPLE_GROUND)
        assert list(dialog.session.get(keys.GROUND, payload=payload, timeout=1)) == []
        real = grounder.session.declare_queryable(keys.GROUND,
                                                  lambda q: q.reply(keys.GROUND, ground_reply))

        def replies() -> list[bytes]:
            return [r.ok.payload.to_bytes() for r in dialog.session.get(
                keys.GROUND, payload=payload, target=zenoh.QueryTarget.ALL, timeout=2)
                if r.ok is not None]
        assert wait_for(replies, what="the grounder's reply") == [ground_reply]
        for _ in range(5):
            assert replies() == [ground_reply]
        for impostor in impostors:
            impostor.undeclare()  # (the attacker's own would answer it locally)
        with pytest.raises(NoReply):  # nor may the command line ask the grounder
            attacker.request(keys.GROUND, EXAMPLE_GROUND, timeout=1)
        real.undeclare()


def test_each_service_declares_only_its_own_liveliness_token(secure):
    with secure.client("cli") as cli, secure.client("robot") as robot, \
            secure.client("synth") as synth, secure.client("dialog") as dialog:
        inbox = Inbox(dialog, keys.UTTERANCE)
        _wait_matched(cli, keys.UTTERANCE)
        tokens = [cli.session.liveliness().declare_token(keys.alive_key("grounder")),
                  robot.session.liveliness().declare_token(keys.alive_key("perception")),
                  synth.session.liveliness().declare_token(keys.alive_key("synth"))]
        barrier = _encode(keys.UTTERANCE, Utterance(session_id="s-4", text="tokens"))
        cli.session.put(keys.UTTERANCE, barrier)
        inbox.until(keys.UTTERANCE, barrier)
        wait_for(lambda: dialog.alive(timeout=1) == ["synth"], what="synth's token alone")
        # its own (seen locally, never let through to others) and synth's; a loaded machine
        # may answer the liveliness query before the router's copy of synth's token is in it
        wait_for(lambda: cli.alive(timeout=1) == ["grounder", "synth"],
                 what="the client's own token and synth's")
        for token in tokens:
            token.undeclare()


def test_every_service_s_interface_is_within_its_grants():
    from services.dialog import service as dialog
    from services.grounder import service as grounder
    from services.perception import service as perception
    from services.robot import service as robot
    from services.synth import service as synth

    for service in (dialog.build(speech=False), grounder.build(), perception.build(),
                    robot.build(), synth.build()):
        granted, declared = access.grants(service.name), service.declared_keys()
        assert sorted(declared["answer"]) == granted["answer"], service.name
        assert set(declared["subscribe"]) <= set(granted["subscribe"]), service.name
        assert set(declared["publish"]) <= set(granted["publish"]), service.name
    assert access.grants("cli")["answer"] == [] and access.grants("cli")["publish"] == [
        keys.UTTERANCE]
    assert access.allowed("cli", "ask", keys.RECORDING)
    assert not access.allowed("cli", "ask", keys.EXECUTE)
    assert not access.allowed("cli", "subscribe", keys.UTTERANCE)


def test_the_compose_router_config_is_the_same_router(tmp_path):
    """The file compose mounts into the official router: loaded by Zenoh's own parser (as
    zenohd does), with its users file and port moved here, it refuses and admits the same."""
    env = dict(os.environ, SPECREPAIR_HOME=str(tmp_path))
    run = _cli("credentials", "--json", env=env)
    assert run.returncode == 0, run.stderr
    listing = json.loads(run.stdout)
    directory = Path(listing["directory"])
    assert "compose-router.json5" in listing["files"] and "users.txt" in listing["files"]
    document = json.loads((directory / "compose-router.json5").read_text())
    assert document["transport"]["auth"]["usrpwd"]["dictionary_file"] == \
        "/run/secrets/specrepair-users"
    assert document["access_control"]["default_permission"] == "deny"
    endpoint = free_endpoint()
    document["listen"]["endpoints"] = [endpoint]
    document["transport"]["auth"]["usrpwd"]["dictionary_file"] = str(directory / "users.txt")
    local = tmp_path / "router.json5"
    local.write_text(json.dumps(document))
    made = credentials.ensure(directory)
    with zenoh.open(zenoh.Config.from_file(str(local))):
        with pytest.raises(Unreachable):
            BusClient(client_config([endpoint], {})).__enter__()
        with BusClient(client_config([endpoint], {}, credential=made["robot"])) as robot, \
                BusClient(client_config([endpoint], {}, credential=made["dialog"])) as dialog:
            inbox = Inbox(dialog, keys.STATUS)
            _wait_matched(robot, C1_STATUS)
            real = _encode(keys.STATUS, FAKE_STATUS)
            robot.session.put(C1_STATUS, real)
            assert inbox.until(C1_STATUS, real) == []


# --- TLS ------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def certificate(tmp_path_factory) -> tuple[Path, Path]:
    """A self-signed certificate for 127.0.0.1 made with the openssl tool (a test aid only:
    specrepair expects the user's own)."""
    if shutil.which("openssl") is None:
        pytest.skip("no openssl to make a test certificate")
    directory = tmp_path_factory.mktemp("tls")
    cert, key = directory / "cert.pem", directory / "key.pem"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "ec", "-pkeyopt",
                    "ec_paramgen_curve:prime256v1", "-nodes", "-keyout", str(key), "-out",
                    str(cert), "-days", "2", "-subj", "/CN=specrepair-test", "-addext",
                    "subjectAltName=IP:127.0.0.1,DNS:localhost", "-addext",
                    "basicConstraints=critical,CA:FALSE"], check=True, capture_output=True)
    return cert, key


def test_a_tls_router_admits_clients_that_trust_it_and_have_credentials(tmp_path, certificate):
    cert, key = certificate
    made = credentials.ensure(tmp_path)
    port = free_port()
    tls = tls_settings(str(cert), str(key), {})
    with zenoh.open(router_config([f"tls/0.0.0.0:{port}"], {}, users_file=tmp_path / "users.txt",
                                  tls=tls)):
        trusted = {"SPECREPAIR_TLS_CA": str(cert)}
        with BusClient(client_config([f"tls/127.0.0.1:{port}"], trusted,
                                     credential=made["cli"])) as client:
            assert client.alive(timeout=1) == []
        for endpoint, environ, credential in [
                (f"tls/127.0.0.1:{port}", trusted, None),          # no credentials
                (f"tls/127.0.0.1:{port}", {}, made["cli"]),        # does not trust the router
                (f"tcp/127.0.0.1:{port}", {}, made["cli"])]:       # plain text
            with pytest.raises(Unreachable):
                BusClient(client_config([endpoint], environ, credential=credential)).__enter__()


def test_up_listens_beyond_loopback_over_tls_with_a_loopback_endpoint_for_its_services(
        tmp_path, certificate):
    cert, key = certificate
    env = dict(os.environ, SPECREPAIR_HOME=str(tmp_path))
    env.pop("SPECREPAIR_ZENOH_CONNECT", None)
    local, remote = free_endpoint(), f"tls/0.0.0.0:{free_port()}"
    # The router alone (no services): what is tested is where and how it listens.
    up = _cli("up", "--detach", "--listen", remote, "--listen", local, "--services", "",
              "--tls-cert", str(cert), "--tls-key", str(key), "--timeout", "60", env=env,
              timeout=120)
    try:
        assert up.returncode == 0, up.stderr
        record = json.loads((tmp_path / "run" / "stack.json").read_text())
        assert record["endpoint"] == local and record["listen"] == [remote, local]
        made = credentials.load("cli", tmp_path / "auth")
        over_tls = remote.replace("0.0.0.0", "127.0.0.1")
        with BusClient(client_config([over_tls], {"SPECREPAIR_TLS_CA": str(cert)},
                                     credential=made)) as client:
            assert client.alive(timeout=1) == []
        with pytest.raises(Unreachable):  # the TLS port speaks no plain text
            BusClient(client_config([over_tls.replace("tls/", "tcp/")], {},
                                    credential=made)).__enter__()
    finally:
        _cli("down", env=env)


def test_the_stack_s_own_processes_connect_on_loopback():
    assert local_endpoint(["tls/0.0.0.0:7448", "tcp/127.0.0.1:7447"]) == "tcp/127.0.0.1:7447"
    assert local_endpoint(["tls/0.0.0.0:7448"]) == "tls/127.0.0.1:7448"
    assert local_endpoint(["tls/[::]:7448"]) == "tls/[::1]:7448"
    assert local_endpoint(["tls/192.168.1.4:7448"]) == "tls/192.168.1.4:7448"


EXAMPLE_GROUND = msgspec.convert({"text": "pick up the blue cube", "world": msgspec.to_builtins(
    SCENE)}, type=request_codec(keys.GROUND).type)


def test_a_cell_may_publish_only_its_own_keys(secure):
    """Cell c2's robot is a user of its own: its status on c2's key arrives, on c1's not."""
    c2_status = keys.at(keys.STATUS, "c2")
    with secure.client("dialog") as dialog, secure.client("robot-c2") as robot2, \
            secure.client("cli") as cli:
        inbox = Inbox(dialog, keys.STATUS, keys.UTTERANCE)
        _wait_matched(cli, keys.UTTERANCE)
        robot2.session.put(C1_STATUS, _encode(keys.STATUS, FAKE_STATUS))
        barrier = _encode(keys.UTTERANCE, Utterance(session_id="s-3", text="barrier"))
        cli.session.put(keys.UTTERANCE, barrier)
        assert inbox.until(keys.UTTERANCE, barrier) == []  # c1's status from c2: dropped
        own = _encode(keys.STATUS, msgspec.structs.replace(FAKE_STATUS, state="running"))
        robot2.session.put(c2_status, own)
        assert inbox.until(c2_status, own) == []
    assert access.allowed("robot-c2", "answer", keys.at(keys.EXECUTE, "c2"))
    assert not access.allowed("robot-c2", "answer", keys.at(keys.EXECUTE, "c1"))
    assert not access.allowed("robot", "publish", c2_status)


def test_a_joined_machine_publishes_its_own_cells_keys_and_no_other_cells(tmp_path):
    """On the first machine's router the user a machine was issued (``b``) may publish its own
    cells' status (``b-c1``) and not the first machine's cell c1's, nor another machine's."""
    directory = tmp_path / "auth"
    issued = credentials.issue("b", directory)
    made = credentials.ensure(directory)
    endpoint = free_endpoint()
    config = router_config([endpoint], {}, users_file=credentials.users_path(directory),
                           machines=["b"])
    own = keys.at(keys.STATUS, "b-c1")
    with zenoh.open(config), \
            BusClient(client_config([endpoint], {}, credential=made["dialog"])) as dialog, \
            BusClient(client_config([endpoint], {}, credential=issued.credential)) as machine:
        inbox = Inbox(dialog, keys.STATUS)
        _wait_matched(machine, own)
        for other in ("c1", "c2", "bb-c1", "a-c1"):
            machine.session.put(keys.at(keys.STATUS, other), _encode(keys.STATUS, FAKE_STATUS))
        mine = _encode(keys.STATUS, msgspec.structs.replace(FAKE_STATUS, state="running"))
        machine.session.put(own, mine)
        assert inbox.until(own, mine) == []  # the others' dropped, on the same link before it
