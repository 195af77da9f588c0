"""compose.yaml is valid and keeps to the design: one container per service (a robot and a
perception per cell), one image, the official Zenoh router, and only the router's and the web page's ports published, on 127.0.0.1; every container gets
its own credential as a Docker secret and its own volume, none another's, and the router the
config `specrepair credentials` made."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

from common import credentials
from common.keys import CELL_SERVICES, SERVICES, WORKERS

ROOT = Path(__file__).resolve().parents[1]


def _compose_binary() -> str:
    local = Path(sys.executable).parent / "docker-compose"
    return str(local) if local.exists() else shutil.which("docker-compose")


def test_compose_config_is_valid_and_as_designed(tmp_path):
    env = dict(os.environ, SPECREPAIR_HOME=str(tmp_path))
    env.pop("SPECREPAIR_AUTH_DIR", None)
    made = subprocess.run([sys.executable, "-m", "services.cli", "credentials"], env=env,
                          capture_output=True, text=True, timeout=60)
    assert made.returncode == 0, made.stderr
    result = subprocess.run([_compose_binary(), "-f", str(ROOT / "compose.yaml"), "config",
                             "--format", "json"], capture_output=True, text=True, timeout=60,
                            env=env)
    assert result.returncode == 0, result.stderr
    config = json.loads(result.stdout)
    auth = tmp_path / "auth"
    secrets = {name: Path(secret["file"]) for name, secret in config["secrets"].items()}
    # the web page's certificate and key are the user's own, beside the credentials
    tls = {"specrepair-web-cert": "web-cert.pem", "specrepair-web-key": "web-key.pem"}
    assert {name: secrets[name].name for name in tls} == tls
    assert all(path.parent == auth and (name in tls or path.is_file())
               for name, path in secrets.items()), secrets
    router = config["services"]["router"]
    mounted = {s["source"]: s["target"] for s in router["secrets"]}
    assert secrets["specrepair-router"].name == "compose-router.json5"
    assert router["command"] == ["--config", f"/run/secrets/{mounted['specrepair-router']}"]
    assert mounted["specrepair-users"].endswith("/specrepair-users")  # the users file it names
    services = config["services"]
    # one container per service, and one robot and one perception per cell (c1, c2), each
    # with the cell's id and the cell's own Zenoh user, as ``up --cells 2`` starts them
    cells = {f"{service}-{cell}": (service, cell) for cell in ("c1", "c2")
             for service in CELL_SERVICES}
    ours = [name for name in SERVICES if name not in CELL_SERVICES] + list(cells)
    assert set(services) == {*ours, "router", "web"}
    assert services["router"]["image"].startswith("eclipse/zenoh:")
    images = {services[name]["image"] for name in ours}
    assert len(images) == 1
    for name in ours:
        service = services[name]
        program, cell = cells.get(name, (name, None))
        identity = program if cell is None else credentials.cell_identity(program, cell)
        worker = ["--worker", "auto"] if name in WORKERS else []  # ids of their own: --scale
        assert service["command"] == ["python", "-m", f"services.{program}", *worker]
        assert service["environment"]["SPECREPAIR_ZENOH_CONNECT"] == "tcp/router:7447"
        assert service["environment"]["SPECREPAIR_AUTH_DIR"] == "/run/secrets"
        assert service["environment"].get("SPECREPAIR_CELL") == cell
        (secret,) = service["secrets"]  # its own credential, and nobody else's
        assert secret["target"] == f"{identity}.json"
        assert secrets[secret["source"]] == auth / f"{identity}.json"
        assert service["build"]["dockerfile"] == "Dockerfile"
        assert not service.get("ports")
    # No credential and no volume is mounted in two containers (the router alone holds the
    # users file it authenticates everyone with).
    mounts = [(name, s["source"]) for name, service in services.items()
              for s in service.get("secrets", [])]
    assert len({source for _, source in mounts}) == len(mounts), mounts
    volumes = [(name, v["source"]) for name, service in services.items()
               for v in service.get("volumes", [])]
    assert len({source for _, source in volumes}) == len(volumes), volumes
    assert all(v["target"] == "/data" for name in ours for v in services[name]["volumes"])
    ports = services["router"]["ports"]
    assert [(p["host_ip"], p["target"]) for p in ports] == [("127.0.0.1", 7447)]
    # The web page: the image's CLI as the web identity, beyond the container's loopback only
    # with HTTPS (and a login: ``specrepair web`` refuses to start without one), published on
    # 127.0.0.1 only.
    web = services["web"]
    assert web["image"] in images and web["command"][:6] == [
        "python", "-m", "services.cli", "web", "--listen", "0.0.0.0:8080"]
    mounted = {s["source"]: s["target"] for s in web["secrets"]}
    assert mounted == {"specrepair-web": "web.json", **tls}
    assert secrets["specrepair-web"] == auth / "web.json"
    assert web["command"][6:] == ["--tls-cert", "/run/secrets/web-cert.pem",
                                  "--tls-key", "/run/secrets/web-key.pem"]
    assert web["environment"]["SPECREPAIR_AUTH_DIR"] == "/run/secrets"
    assert [v["target"] for v in web["volumes"]] == ["/data"]
    assert [(p["host_ip"], p["target"]) for p in web["ports"]] == [("127.0.0.1", 8080)]


def test_dockerfile_installs_what_ci_installs():
    dockerfile = (ROOT / "Dockerfile").read_text()
    assert ".ci/apt-packages.txt" in dockerfile and "pip install" in dockerfile
    assert "apt-packages.txt" in (ROOT / "scripts" / "setup").read_text()
