"""``specrepair monitor --exclude KEY``: the keys left out are not printed, the others are; and
Ctrl-C ends it with 130 like every command."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import zenoh

from common import credentials, keys
from common.codec import sample_codec
from common.config import client_config
from common.messages import RobotStatus
from common.stack import free_endpoint
from services.cli.monitor_cmd import excluded

ROOT = Path(__file__).resolve().parent.parent


def test_excluded_matches_key_expressions():
    rgbd = [zenoh.KeyExpr(keys.RGBD)]
    assert excluded(keys.RGBD, rgbd) and not excluded(keys.STATUS, rgbd)
    robot = [zenoh.KeyExpr("specrepair/robot/**")]
    assert excluded(keys.RGBD, robot) and excluded(keys.STATUS, robot)
    assert not excluded(keys.WORLD, robot)


@pytest.fixture
def router(tmp_path):
    env = dict(os.environ, SPECREPAIR_HOME=str(tmp_path))
    endpoint = free_endpoint()
    process = subprocess.Popen([sys.executable, "-m", "services.cli", "router", "--listen",
                                endpoint], env=env, cwd=ROOT, text=True,
                               stderr=subprocess.PIPE, stdout=subprocess.DEVNULL)
    try:
        assert "listening on" in process.stderr.readline()
        yield endpoint, env, tmp_path / "auth"
    finally:
        process.send_signal(signal.SIGINT)
        assert process.wait(timeout=30) == 130   # Ctrl-C on the router (docs/cli.md)


def _monitor(endpoint: str, env: dict, *args: str) -> subprocess.Popen:
    monitor = subprocess.Popen([sys.executable, "-m", "services.cli", "monitor", "--connect",
                                endpoint, *args], env=env, cwd=ROOT, text=True,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert "monitoring" in monitor.stderr.readline()
    return monitor


# cell c1's (the robot user's own cell); the monitor is given the keys with * for the cell
RGBD, STATUS = keys.at(keys.RGBD, "c1"), keys.at(keys.STATUS, "c1")


def _publish_until_done(endpoint: str, auth: Path, monitor: subprocess.Popen) -> str:
    """As the robot: camera bytes and a status, again and again, until the monitor stops."""
    robot = credentials.load("robot", auth)
    status = sample_codec(keys.STATUS).encode(RobotStatus(run_id="r1", state="running",
                                                          sim_time=1.0))
    with zenoh.open(client_config([endpoint], credential=robot)) as session:
        deadline = time.monotonic() + 60
        while monitor.poll() is None and time.monotonic() < deadline:
            for _ in range(3):
                session.put(RGBD, b"not a frame")
            session.put(STATUS, status)
            time.sleep(0.1)
    out, _ = monitor.communicate(timeout=30)
    return out


def test_exclude_leaves_out_the_camera_and_keeps_the_status(router):
    endpoint, env, auth = router
    everything = _monitor(endpoint, env, "--count", "4")
    lines = _publish_until_done(endpoint, auth, everything).splitlines()
    assert everything.returncode == 0
    assert any(RGBD in line for line in lines), lines
    quiet = _monitor(endpoint, env, "--count", "3", "--exclude", keys.RGBD,
                     "--exclude", "specrepair/alive/**")
    lines = _publish_until_done(endpoint, auth, quiet).splitlines()
    assert quiet.returncode == 0
    assert len(lines) == 3 and all(STATUS in line for line in lines), lines


def test_ctrl_c_ends_the_monitor_with_130(router):
    endpoint, env, _ = router
    monitor = _monitor(endpoint, env)
    monitor.send_signal(signal.SIGINT)
    assert monitor.wait(timeout=30) == 130


def test_a_bad_exclude_is_one_line_and_status_2(router):
    endpoint, env, _ = router
    run = subprocess.run([sys.executable, "-m", "services.cli", "monitor", "--connect", endpoint,
                          "--exclude", "a//b"], env=env, cwd=ROOT, text=True,
                         capture_output=True, timeout=60)
    assert run.returncode == 2 and run.stderr.startswith("specrepair monitor: "), run.stderr
