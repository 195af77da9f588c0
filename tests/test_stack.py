"""The local stack as a user runs it: `specrepair up --detach`, junk on every key, `down`."""

from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
from pathlib import Path

import pytest

from common import access, credentials, keys
from common.client import BusClient, RemoteError, Unreachable
from common.config import client_config
from common.keys import CONTRACTS, SERVICES
from common.stack import ProcessRecord, StackRecord, free_port, is_running
from tests.conftest import stack_client
from tests.stacks import detached_stack, specrepair
from tests.message_examples import EXAMPLES
from tests.waiting import wait_for

import msgspec

# what up starts: the grounder and synth as one worker each, with ids of their own; the page
PROCESSES = ["dialog", "grounder-w1", "perception", "robot", "router", "synth-w1", "web"]
JUNK = [b"", b"\x00", b"null", b"[1,2]", b"{\"x\": 1", b"\xff" * 64, "€".encode(), b"{}" * 10]


WEB = f"127.0.0.1:{free_port()}"


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    home = tmp_path_factory.mktemp("specrepair-home")
    with detached_stack(home, timeout_s=90, speech=True, web=WEB) as up:
        record = msgspec.json.decode((home / "run" / "stack.json").read_bytes(), type=StackRecord)
        yield up.endpoint, up.env, record, up.up


def test_up_brings_all_five_alive_and_says_where_logs_are(stack):
    endpoint, env, record, up = stack
    assert f"logs in {env['SPECREPAIR_HOME']}/logs" in up.stderr
    # the grounder and synth as one worker each, with ids of their own
    assert sorted(p.name for p in record.processes) == PROCESSES
    status = specrepair("status", "--json", "--connect", endpoint, env=env)
    assert status.returncode == 0
    assert json.loads(status.stdout) == {"alive": sorted(SERVICES),
                                         "workers": {"grounder": ["w1"], "synth": ["w1"]},
                                         "cells": [{"cell": "c1", "state": "free",
                                                    "session": None, "scene": "sorting-01"}]}
    assert all(Path(p.log).is_file() for p in record.processes)
    shown = specrepair("status", "--connect", endpoint, env=env)
    assert "cell c1     free, scene sorting-01" in shown.stdout, shown.stdout


def test_up_serves_the_web_page_on_the_stack(stack):
    import urllib.request
    endpoint, env, record, up = stack
    assert f"the web page is at http://{WEB}" in up.stderr
    with urllib.request.urlopen(f"http://{WEB}/", timeout=30) as page:
        assert page.status == 200 and b"Talk to the robot" in page.read()
    with urllib.request.urlopen(f"http://{WEB}/api/scenes", timeout=30) as scenes:
        assert len(json.loads(scenes.read())["scenes"]) == 16


def test_up_made_the_credentials_private_and_the_router_wants_them(stack):
    endpoint, env, _, _ = stack
    home = Path(env["SPECREPAIR_HOME"])
    assert stat.S_IMODE(home.stat().st_mode) == 0o700
    assert stat.S_IMODE((home / "auth").stat().st_mode) == 0o700
    assert sorted(p.name for p in (home / "auth").iterdir()) == sorted(
        [f"{i}.json" for i in credentials.IDENTITIES]
        + ["users.txt", "compose-router.json5", "router-id"])
    assert all(stat.S_IMODE(p.stat().st_mode) == 0o600 for p in (home / "auth").iterdir())
    with pytest.raises(Unreachable):
        BusClient(client_config([endpoint], {})).__enter__()
    elsewhere = dict(env, SPECREPAIR_HOME=str(home / "not-the-stack"))
    status = specrepair("status", "--json", "--connect", endpoint, env=elsewhere)
    assert json.loads(status.stdout) == {"alive": [], "workers": {}, "cells": []}
    assert "not reachable" in status.stderr
    assert status.returncode == 1


def test_a_second_up_is_refused(stack):
    endpoint, env, _, _ = stack
    again = specrepair("up", "--detach", "--listen", endpoint, env=env)
    assert again.returncode != 0 and "already running" in again.stderr


def test_junk_on_every_key_leaves_every_service_answering(stack):
    # Junk from the identities that may send on each key (the router lets nobody else).
    endpoint, env, *_ = stack
    home = env["SPECREPAIR_HOME"]
    # a cell's keys as cell c1's (the key with * for the cell reaches no cell's own rules)
    def c1(contract_key: str) -> str:
        return keys.at(contract_key, "c1") if contract_key.split("/")[1] in keys.CELL_SERVICES \
            else contract_key
    queries = [c.key for c in CONTRACTS.values() if c.request is not None]
    streams = [c.key for c in CONTRACTS.values() if c.publish is not None]
    for contract_key in queries:
        key = c1(contract_key)
        with stack_client(endpoint, home, access.ASKERS[contract_key][0]) as client:
            for i in range(40):
                payload = JUNK[i % len(JUNK)] + bytes([i])
                replies = list(client.session.get(key, payload=payload, timeout=10))
                assert len(replies) == 1 and replies[0].err is not None, key
                assert b"bad_request" in replies[0].err.payload.to_bytes(), key
    for contract_key in streams:
        key = c1(contract_key)
        with stack_client(endpoint, home, access.PUBLISHERS[contract_key][0]) as client:
            for i in range(200):
                client.session.put(key, JUNK[i % len(JUNK)] + bytes([i % 256]))
    with stack_client(endpoint, home, "cli") as client:
        assert client.alive() == sorted(SERVICES)
    for contract_key in queries:
        with stack_client(endpoint, home, access.ASKERS[contract_key][0]) as client:
            request = EXAMPLES[CONTRACTS[contract_key].request]
            try:
                client.request(c1(contract_key), request, timeout=30)
            except RemoteError as exc:  # a typed answer, e.g. "refused" or "not implemented yet"
                assert exc.error.code != "bad_request", (contract_key, exc)


def _record(env: dict) -> StackRecord:
    return msgspec.json.decode((Path(env["SPECREPAIR_HOME"]) / "run" / "stack.json").read_bytes(),
                               type=StackRecord)


@pytest.mark.parametrize("victim", ["grounder-w1", "router"])
def test_a_process_killed_hard_is_restarted_and_everything_comes_alive_again(stack, victim):
    endpoint, env, _, _ = stack
    (before,) = [p for p in _record(env).processes if p.name == victim]
    os.kill(before.pid, signal.SIGKILL)
    wait_for(lambda: not is_running(before), what=f"{victim} to die")

    def restarted():
        (now,) = [p for p in _record(env).processes if p.name == victim]
        return now.pid != before.pid and is_running(now)
    wait_for(restarted, timeout=60, what=f"{victim} to be restarted")

    def all_alive():  # the services find a restarted router by themselves
        run = specrepair("status", "--json", "--connect", endpoint, env=env)
        return run.returncode == 0 and json.loads(run.stdout)["alive"] == sorted(SERVICES)
    wait_for(all_alive, timeout=90, what="every service to be alive again")
    log = (Path(env["SPECREPAIR_HOME"]) / "logs" / "up.log").read_text()
    assert f"{victim} exited with status -9" in log and "restarting it" in log


def test_down_stops_every_process_it_started_and_no_stack_of_one_command(stack):
    from common.stack import local_stack

    endpoint, env, _, _ = stack
    record = _record(env)  # restarted processes have new pids
    with local_stack(["grounder"], environ=env) as own:  # session --local's
        down = specrepair("down", "--json", env=env)
        assert all(is_running(r) for r, _ in own.processes)  # not the detached stack's
    assert down.returncode == 0
    assert sorted(json.loads(down.stdout)["stopped"]) == PROCESSES
    wait_for(lambda: not any(is_running(p) for p in record.processes), what="every process to exit")
    assert not (Path(env["SPECREPAIR_HOME"]) / "run" / "stack.json").exists()
    status = specrepair("status", "--json", "--connect", endpoint, env=env)
    assert json.loads(status.stdout) == {"alive": [], "workers": {}, "cells": []} \
        and status.returncode == 1
    assert json.loads(specrepair("down", "--json", env=env).stdout) == {"stopped": []}


def test_down_never_kills_a_process_that_reused_a_pid(tmp_path):
    sleeper = subprocess.Popen(["sleep", "30"])
    try:
        stale = ProcessRecord(name="synth", pid=sleeper.pid, argv=["python"], start_ticks=1, log="")
        home = tmp_path / "run"
        home.mkdir()
        (home / "stack.json").write_bytes(msgspec.json.encode(
            StackRecord(endpoint="tcp/127.0.0.1:1", started_at=0.0, processes=[stale])))
        env = dict(os.environ, SPECREPAIR_HOME=str(tmp_path))
        assert json.loads(specrepair("down", "--json", env=env).stdout) == {"stopped": []}
        assert sleeper.poll() is None
    finally:
        sleeper.kill()
        sleeper.wait()
