"""docs/deploy.md's two machines, on loopback: machine A's stack (the dialog and grounder) and
machine B's (a synth worker and a cell: a robot with its perception) in homes of their own, B's
router joined to A's over TLS with the file A issued, each command as the page gives it (its host
and ports made this machine's). The person's client talks to A; its session leases B's cell, the
only one there is, is planned by B's synth, the only one there is, and completes. Then what the
page promises for files and endpoints that are wrong, and what A's router lets B do."""

from __future__ import annotations

import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from common.config import CONNECT_ENV
from common.stack import free_port
from tests.stacks import specrepair
from tests.waiting import wait_for

ROOT = Path(__file__).resolve().parents[1]
DEPLOY = ROOT / "docs" / "deploy.md"


def _two_machine_commands() -> list[list[str]]:
    """The command blocks of the page's 'Two machines' section, in order: A's, B's, A's."""
    text = DEPLOY.read_text()
    section = text.split("## Two machines", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```\n(.*?)```", section, re.S)
    return [[line for line in block.splitlines() if line.startswith("specrepair ")]
            for block in blocks]


def _certificate(directory: Path) -> None:
    subprocess.run(["openssl", "req", "-x509", "-newkey", "ec", "-pkeyopt",
                    "ec_paramgen_curve:prime256v1", "-nodes", "-keyout",
                    str(directory / "key.pem"), "-out", str(directory / "cert.pem"), "-days", "2",
                    "-subj", "/CN=a.example.org", "-addext",
                    "subjectAltName=IP:127.0.0.1,DNS:localhost", "-addext",
                    "basicConstraints=critical,CA:FALSE"], check=True, capture_output=True)


def _run(line: str, *, cwd: Path, env: dict, ports: dict, timeout: float = 300):
    """One line of the page as this machine runs it."""
    line = (line.replace("a.example.org:7448", f"127.0.0.1:{ports['tls']}")
            .replace("0.0.0.0:7448", f"127.0.0.1:{ports['tls']}")
            .replace("127.0.0.1:7447", f"127.0.0.1:{ports['a']}"))
    argv = shlex.split(line)[1:]
    if argv[0] == "up":
        argv += ["--timeout", "120", "--no-web"]
        if "--join" in argv:  # machine B's own router, beside A's on this one machine
            argv += ["--listen", f"tcp/127.0.0.1:{ports['b']}"]
    if argv[0] in ("status", "session"):
        argv += ["--json"]
    return subprocess.run([sys.executable, "-m", "services.cli", *argv], cwd=cwd, env=env,
                          text=True, capture_output=True, timeout=timeout)


@pytest.mark.skipif(shutil.which("openssl") is None, reason="no openssl for a test certificate")
def test_the_two_machine_steps_of_deploy_md_on_loopback(tmp_path):
    first, then_b, back_on_a = _two_machine_commands()
    assert [line.split()[1] for line in first] == ["credentials", "up"]
    assert [line.split()[1] for line in then_b] == ["up"]
    assert [line.split()[1] for line in back_on_a] == ["status", "session"]
    ports = {"a": free_port(), "tls": free_port(), "b": free_port()}
    a_dir, b_dir = tmp_path / "a", tmp_path / "b"
    a_dir.mkdir()
    b_dir.mkdir()
    _certificate(a_dir)
    env_a = dict(os.environ, SPECREPAIR_HOME=str(a_dir / "state"), SPECREPAIR_DIALOG_SPEECH="0")
    env_b = dict(os.environ, SPECREPAIR_HOME=str(b_dir / "state"))
    for env in (env_a, env_b):
        env.pop(CONNECT_ENV, None)
        env.pop("SPECREPAIR_AUTH_DIR", None)
    try:
        for line in first:
            done = _run(line, cwd=a_dir, env=env_a, ports=ports)
            assert done.returncode == 0, (line, done.stderr)
        join_file = a_dir / "b.join.json"
        assert join_file.stat().st_mode & 0o777 == 0o600
        shutil.copy2(join_file, b_dir / "b.join.json")  # "copy the file to B"
        (line,) = then_b
        joined = _run(line, cwd=b_dir, env=env_b, ports=ports)
        assert joined.returncode == 0, joined.stderr
        assert "synth-b-w1 is alive" in joined.stderr
        assert "robot-b-c1 is alive" in joined.stderr  # B's cell, named by its credential
        status_line, session_line = back_on_a
        env_a[CONNECT_ENV] = f"tcp/127.0.0.1:{ports['a']}"
        status = _run(status_line, cwd=a_dir, env=env_a, ports=ports)
        assert status.returncode == 0, status.stderr
        # B's synth and B's cell are the only ones A's dialog has: whatever plans this
        # session runs on B, and it runs on B's robot
        seen = json.loads(status.stdout)
        assert seen["workers"] == {"grounder": ["w1"], "synth": ["b-w1"]}
        assert [(c["cell"], c["state"]) for c in seen["cells"]] == [("b-c1", "free")]
        session = _run(session_line, cwd=a_dir, env=env_a, ports=ports)
        assert session.returncode == 0, session.stderr
        result = json.loads(session.stdout)
        assert result["verdict"] == "realizable" and result["task_complete"] is True
        assert result["cell"] == "b-c1" and result["scene"] == "sorting-01"
        assert result["prompts"]  # it asked, was answered, and planned again on B
        # B going away takes its worker off A's list at once, and its cell is lost
        assert specrepair("down", env=env_b).returncode == 0

        def b_gone() -> bool:
            seen = json.loads(_run(status_line, cwd=a_dir, env=env_a, ports=ports).stdout)
            return seen["workers"].get("synth") is None and \
                [(c["cell"], c["state"]) for c in seen["cells"]] == [("b-c1", "lost")]
        wait_for(b_gone, timeout=30, what="B's worker to leave A's status, its cell lost")
    finally:
        specrepair("down", env=env_b)
        specrepair("down", env=env_a)


def test_joining_is_refused_in_one_line_for_a_bad_file_an_endpoint_in_plain_text_or_a_bad_name(
        tmp_path):
    env = dict(os.environ, SPECREPAIR_HOME=str(tmp_path / "state"))
    env.pop(CONNECT_ENV, None)
    (tmp_path / "b.join.json").write_text('{"user": "b"}')
    bad_file = specrepair("up", "--join", "tls/127.0.0.1:7448", "--credential",
                          str(tmp_path / "b.join.json"), env=env)
    assert bad_file.returncode == 2
    assert "is not a join file from 'specrepair credentials --issue'" in bad_file.stderr
    assert len(bad_file.stderr.strip().splitlines()) == 1
    issued = specrepair("credentials", "--issue", "b", "--to", str(tmp_path / "good.json"),
                        env=env)
    assert issued.returncode == 0, issued.stderr
    plain = specrepair("up", "--join", "tcp/192.0.2.1:7447", "--credential",
                       str(tmp_path / "good.json"), env=env)
    assert plain.returncode == 2 and plain.stderr.strip() == (
        "specrepair up: refusing to join tcp/192.0.2.1:7447 without TLS: beyond loopback join "
        "tls/HOST:PORT")
    no_ca = specrepair("up", "--join", "tls/192.0.2.1:7448", "--credential",
                       str(tmp_path / "good.json"), env=env)
    assert no_ca.returncode == 2 and "brings no certificate" in no_ca.stderr
    dialog = specrepair("up", "--join", "tcp/127.0.0.1:7447", "--credential",
                        str(tmp_path / "good.json"), "--services", "dialog", env=env)
    assert dialog.returncode == 1 and "a machine that joins runs only" in dialog.stderr
    assert dialog.stderr.strip().endswith(
        "a machine that joins runs only grounder, synth, robot, perception, not dialog")
    for name in ("cli", "B", "-x"):
        bad = specrepair("credentials", f"--issue={name}", "--to", str(tmp_path / "x.json"),
                         env=env)
        assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1, bad.stderr
    again = specrepair("credentials", "--issue", "b", "--to", str(tmp_path / "good.json"),
                       env=env)
    assert again.returncode == 2 and "exists already" in again.stderr
    users = (tmp_path / "state" / "auth" / "users.txt").read_text()
    assert users.splitlines()[-1].startswith("b:")  # the router knows b from its next start


def test_a_machine_may_do_what_its_workers_and_its_own_cells_may_and_trusts_one_upstream(
        tmp_path):
    from common import access, credentials, keys
    from common.config import Join, router_document
    machine = access.permissions("b")
    assert keys.WORKER_SYNTHESIZE in machine["ingress", "declare_queryable"]
    assert keys.alive_key("synth", "*") in machine["ingress", "liveliness_token"]
    assert keys.SESSION_SAY not in machine.get(("ingress", "put"), set())
    assert keys.UTTERANCE not in machine.get(("ingress", "put"), set())
    assert keys.SESSION_SAY not in machine.get(("egress", "put"), set())  # hears nobody
    # its own cells' (b-c1 ... b-c8) and no other's: it could not speak as the first machine's
    # robot c1 (nor its perception), nor as another machine's cells
    cells = {keys.instance_of(key) for rule in machine.values() for key in rule
             if key.split("/")[1] in ("robot", "perception")}
    cells |= {key.rsplit("/", 1)[1] for key in machine["ingress", "liveliness_token"]
              if "/robot/" in key or "/perception/" in key}
    assert cells == {f"b-c{n}" for n in range(1, 9)}
    assert keys.at(keys.STATUS, "b-c2") in machine["ingress", "put"]
    assert keys.at(keys.EXECUTE, "b-c1") in machine["ingress", "declare_queryable"]
    assert keys.at(keys.STATUS, "c1") not in machine["ingress", "put"]
    join_file = credentials.issue("b", tmp_path / "a")
    assert credentials.machines(tmp_path / "a")["b"].password == join_file.password
    assert credentials.issue("b", tmp_path / "a").password == join_file.password  # kept
    (tmp_path / "b.join.json").write_bytes(credentials.encode_join(join_file))
    read = credentials.read_join(tmp_path / "b.join.json")
    assert read == join_file and "password=<hidden>" in repr(read)
    document = router_document(["tcp/127.0.0.1:7447"], users_file="users.txt", join=Join(
        endpoint="tls/a:7448", credential=read.credential, upstream=read.router_id, ca="ca.pem"))
    (upstream,) = [s for s in document["access_control"]["subjects"] if s["id"] == "upstream"]
    assert upstream == {"id": "upstream", "zids": [join_file.router_id]}
    assert document["connect"]["endpoints"] == ["tls/a:7448"]
    assert document["transport"]["auth"]["usrpwd"]["user"] == "b"
    assert document["transport"]["link"]["tls"]["root_ca_certificate"] == "ca.pem"
    a_side = router_document(["tcp/127.0.0.1:7447"], users_file="users.txt", machines=["b"])
    assert {"id": "b", "usernames": ["b"]} in a_side["access_control"]["subjects"]
