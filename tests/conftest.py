"""Shared fixtures: a Zenoh router on a free loopback port, and sessions with scouting off."""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest
import zenoh

from common import credentials
from common.client import BusClient
from common.config import client_config, router_config
from common.runner import Service
from common.stack import free_endpoint
from tests.waiting import wait_for


def stack_client(endpoint: str, home: str | Path, identity: str) -> BusClient:
    """A client of a stack started with ``SPECREPAIR_HOME=home``, authenticated as
    ``identity`` with that stack's credentials."""
    credential = credentials.load(identity, Path(home) / "auth")
    assert credential is not None, f"the stack made no credential for {identity}"
    return BusClient(client_config([endpoint], {}, credential=credential))


@pytest.fixture
def router() -> Iterator[str]:
    """A router session listening on a free port; yields its endpoint."""
    endpoint = free_endpoint()
    with zenoh.open(router_config([endpoint])):
        yield endpoint


@pytest.fixture
def client(router: str) -> Iterator[BusClient]:
    with BusClient(client_config([router])) as bus:
        yield bus


class RunningService:
    """A Service served in a thread of the test process, stopped at the end."""

    def __init__(self, service: Service, endpoint: str, credential=None):
        self.service = service
        self.zconfig = client_config([endpoint], {}, credential=credential)
        self.thread = threading.Thread(target=service.serve, args=(self.zconfig,), daemon=True)

    def __enter__(self) -> Service:
        self.thread.start()
        wait_for(self.service.ready.is_set, what=f"{self.service.name} to be ready")
        # Ready here once the router has its token (declared after everything else, on the
        # same link): a request sent now finds its queryables.
        name = self.service.name if self.service.instance is None \
            else f"{self.service.name}/{self.service.instance}"
        with BusClient(self.zconfig) as probe:
            wait_for(lambda: name in probe.alive_names(timeout=1.0),
                     what=f"the router to know {name}")
        return self.service

    def __exit__(self, *exc: object) -> None:
        self.service.stop()
        self.thread.join(timeout=10)
        assert not self.thread.is_alive(), f"{self.service.name} did not stop"


@pytest.fixture
def serve(router: str):
    """``with serve(service):`` runs a Service on the test router."""
    return lambda service: RunningService(service, router)


@contextlib.contextmanager
def dialog_on_fake_stack(dialog: Service, services: dict[str, Service],
                         **replaced: Service) -> Iterator[str]:
    """A router on a free port with ``dialog`` and the fake ``services`` (the dialog tests'
    ``fake_services``; any of them ``replaced``) running on it; yields its endpoint."""
    from common.stack import free_endpoint
    endpoint = free_endpoint()
    services = {**services, **replaced}
    with zenoh.open(router_config([endpoint])), contextlib.ExitStack() as running:
        for service in (dialog, *(services[n] for n in ("grounder", "synth", "perception",
                                                        "robot"))):
            running.enter_context(RunningService(service, endpoint))
        yield endpoint
