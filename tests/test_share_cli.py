"""Least privilege on one machine (issue 29, finding 2, first part): the command line's
credential can be given to a group on its own — ``specrepair credentials --share-cli GROUP`` —
so that other local users drive the robot as ``cli`` without being able to read any service's
credential (the robot's among them, with which a forged "done" ended a real run)."""

from __future__ import annotations

import grp
import json
import os
import stat
import subprocess
import sys

from common import credentials


def specrepair(*args, env):
    return subprocess.run([sys.executable, "-m", "services.cli", *args], env=env,
                          capture_output=True, text=True, timeout=60)


def test_share_cli_gives_a_group_the_cli_credential_and_nothing_else(tmp_path):
    home = tmp_path / "state" / "specrepair"
    env = {**os.environ, "SPECREPAIR_HOME": str(home)}
    env.pop(credentials.AUTH_DIR_ENV, None)
    group = grp.getgrgid(os.getgid()).gr_name
    done = specrepair("credentials", "--share-cli", group, "--json", env=env)
    assert done.returncode == 0, done.stderr
    shared = tmp_path / "state" / credentials.SHARED_CLI_DIR
    assert json.loads(done.stdout)["shared_cli"] == str(shared / "cli.json")
    assert os.listdir(shared) == ["cli.json"]
    assert stat.S_IMODE(shared.stat().st_mode) == 0o750 and shared.stat().st_gid == os.getgid()
    info = (shared / "cli.json").stat()
    assert stat.S_IMODE(info.st_mode) == 0o640 and info.st_gid == os.getgid()
    auth = home / "auth"
    assert stat.S_IMODE(auth.stat().st_mode) == 0o700 == stat.S_IMODE(home.stat().st_mode)
    for identity in credentials.SERVICES:
        assert stat.S_IMODE(credentials.credential_path(identity, auth).stat().st_mode) == 0o600
        assert credentials.load(identity, shared) is None
    assert credentials.load("cli", shared) == credentials.load("cli", auth)
    again = specrepair("credentials", "--share-cli", group, env=env)  # the same copy again
    assert again.returncode == 0 and f"SPECREPAIR_AUTH_DIR={shared}" in again.stdout


def test_share_cli_refuses_an_unknown_group_or_a_folder_with_more_in_it(tmp_path):
    env = {**os.environ, "SPECREPAIR_HOME": str(tmp_path / "home")}
    env.pop(credentials.AUTH_DIR_ENV, None)
    done = specrepair("credentials", "--share-cli", "no-such-group-here", env=env)
    assert done.returncode == 2 and "no group 'no-such-group-here'" in done.stderr
    crowded = tmp_path / "crowded"
    crowded.mkdir()
    (crowded / "robot.json").write_text("{}")
    group = grp.getgrgid(os.getgid()).gr_name
    done = specrepair("credentials", "--share-cli", group, "--to", str(crowded), env=env)
    assert done.returncode == 2 and "more than the cli credential" in done.stderr
