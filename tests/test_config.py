"""Bus configuration: --connect, then SPECREPAIR_ZENOH_CONNECT, then ZENOH_CONFIG, then default."""

from __future__ import annotations

import json

import pytest

from common.config import (DEFAULT_ENDPOINT, BusConfigError, client_config, connect_endpoints,
                           router_config)


def test_precedence():
    env = {"SPECREPAIR_ZENOH_CONNECT": "tcp/10.0.0.2:7447,tcp/10.0.0.3:7447"}
    assert connect_endpoints(["tcp/127.0.0.1:9"], env) == ["tcp/127.0.0.1:9"]
    assert connect_endpoints(None, env) == ["tcp/10.0.0.2:7447", "tcp/10.0.0.3:7447"]
    assert connect_endpoints(None, {"ZENOH_CONFIG": "/x.json5"}) is None
    assert connect_endpoints(None, {}) == [DEFAULT_ENDPOINT]


def test_client_config_is_a_client_without_scouting():
    config = client_config(["tcp/127.0.0.1:7448"], environ={})
    assert json.loads(config.get_json("mode")) == "client"
    assert json.loads(config.get_json("connect/endpoints")) == ["tcp/127.0.0.1:7448"]
    assert json.loads(config.get_json("scouting/multicast/enabled")) is False


def test_zenoh_config_file_is_used_whole(tmp_path):
    path = tmp_path / "z.json5"
    path.write_text('{mode: "peer", connect: {endpoints: ["tcp/127.0.0.1:7999"]}}')
    config = client_config(None, environ={"ZENOH_CONFIG": str(path)})
    assert json.loads(config.get_json("mode")) == "peer"
    assert json.loads(config.get_json("connect/endpoints")) == ["tcp/127.0.0.1:7999"]


@pytest.mark.parametrize("environ,reason", [
    ({"ZENOH_CONFIG": "/nonexistent.json5"}, "no such file"),
    ({"SPECREPAIR_ZENOH_CONNECT": "localhost"}, "not a Zenoh endpoint"),
])
def test_bad_settings_are_named(environ, reason):
    with pytest.raises(BusConfigError, match=reason):
        client_config(None, environ=environ)


def test_broken_config_file(tmp_path):
    path = tmp_path / "bad.json5"
    path.write_text("{mode: ")
    with pytest.raises(BusConfigError, match="not a usable Zenoh config"):
        client_config(None, environ={"ZENOH_CONFIG": str(path)})


def test_router_listens_on_loopback_by_default():
    config = router_config(environ={})
    assert json.loads(config.get_json("listen/endpoints")) == [DEFAULT_ENDPOINT]
    assert json.loads(config.get_json("mode")) == "router"
