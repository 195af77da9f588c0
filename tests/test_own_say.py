"""Each person hears only their own conversation: the dialog speaks each session on its own key
(``specrepair/dialog/v2/session/<id>/say``), a front end subscribes only its session's, and the
monitor still sees every one through a wildcard. On a router with the stack's rules, two
clients at once (the command line's and the web page's identities), speech on."""

from __future__ import annotations

import contextlib
import queue
import threading
from pathlib import Path

import pytest
import zenoh

from common import credentials, keys
from common.client import BusClient
from common.codec import sample_codec
from common.config import client_config, router_config
from common.conversation import Conversation, DialogClient, Question
from common.messages import Say
from common.stack import free_endpoint
from services.dialog.service import build
from services.dialog.tests.test_loop import sorting_case
from services.dialog.tests.test_service import fake_services
from tests.conftest import RunningService
from tests.waiting import wait_for

INSTRUCTION = "Pick up the blue block with your right hand"


class SecureStack:
    """A router with the stack's users and rules, the dialog (speaking) and the fakes, each as
    its own identity."""

    def __init__(self, directory: Path):
        self.credentials = credentials.ensure(directory)
        self.users = credentials.users_path(directory)
        self.endpoint = free_endpoint()

    def client(self, identity: str) -> BusClient:
        return BusClient(client_config([self.endpoint], {},
                                       credential=self.credentials[identity]))


@pytest.fixture(scope="module")
def secure(tmp_path_factory):
    stack = SecureStack(tmp_path_factory.mktemp("auth"))
    _, fake = sorting_case()
    services = fake_services(fake)
    dialog = build(speech=True, store=None)
    with zenoh.open(router_config([stack.endpoint], {}, users_file=stack.users)), \
            contextlib.ExitStack() as running:
        for service in (dialog, *services.values()):
            running.enter_context(RunningService(service, stack.endpoint,
                                                 credential=stack.credentials[service.name]))
        yield stack


@pytest.fixture
def heard(monkeypatch):
    """Every Say each DialogClient's subscription delivered, before any filtering, by the
    session it was for: what reached that client at all."""
    received: dict[str, list] = {}
    original = DialogClient._on_say

    def recording(self, say):
        received.setdefault(self.session_id, []).append(say)
        original(self, say)
    monkeypatch.setattr(DialogClient, "_on_say", recording)
    return received


def _converse(client: BusClient, results: queue.Queue) -> None:
    try:
        # (ended on leaving: the one robot goes to the other person, who waits in line)
        with Conversation(client, scene="sorting-01", execute=False) as talk, \
                talk.instruct(INSTRUCTION) as session:
            for event in session.events(within=120):
                if isinstance(event, Question):
                    session.answer("yes")
            results.put((session.id, session.result))
    except BaseException as exc:  # seen by the test
        results.put(("failed", exc))


def test_two_people_at_once_each_hear_only_their_own_session_and_its_speech(secure, heard):
    results: queue.Queue = queue.Queue()
    with secure.client("cli") as watcher, secure.client("cli") as first, \
            secure.client("web") as second:
        seen: queue.Queue = queue.Queue()   # as `specrepair monitor` watches: a wildcard
        monitor = watcher.session.declare_subscriber(
            "specrepair/**", lambda sample: seen.put(str(sample.key_expr)))
        people = [threading.Thread(target=_converse, args=(client, results))
                  for client in (first, second)]
        for person in people:
            person.start()
        for person in people:
            person.join(timeout=150)
        done = [results.get(timeout=1) for _ in people]
        monitor.undeclare()
    assert all(session_id != "failed" for session_id, _ in done), done
    assert len({session_id for session_id, _ in done}) == 2
    for session_id, result in done:
        assert result is not None and result.verdict == "realizable"
        says = heard[session_id]
        # what reached this client is its own session's, the spoken WAVs with it
        assert says and {say.session_id for say in says} == {session_id}
        assert any(say.kind == "prompt" for say in says)
        assert all(say.wav and say.wav[:4] == b"RIFF" for say in says)
    keys_seen = set()
    while not seen.empty():
        keys_seen.add(seen.get())
    assert {keys.session_say(session_id) for session_id, _ in done} <= keys_seen


def test_the_web_page_s_identity_may_hear_only_say_keys(secure):
    """``web`` subscribes only what a conversation needs: through a wildcard over everything
    it gets its session's say (the one subscription the router let through) and nothing of
    the robot's."""
    with secure.client("web") as web, secure.client("dialog") as dialog, \
            secure.client("robot") as robot:
        everything: queue.Queue = queue.Queue()
        web.session.declare_subscriber("specrepair/**",
                                       lambda s: everything.put(str(s.key_expr)))
        own: queue.Queue = queue.Queue()
        web.session.declare_subscriber(keys.session_say("web-1"), lambda s: own.put(s))
        probe = dialog.session.declare_publisher(keys.session_say("web-1"))
        wait_for(lambda: probe.matching_status.matching, what="the web's subscriber")
        payload = sample_codec(keys.SESSION_SAY).encode(Say(session_id="web-1", kind="info",
                                                            text="hello"))
        robot.session.put(keys.STATUS, b"{}")  # before the say, on the same router
        probe.put(payload)
        assert own.get(timeout=10).payload.to_bytes() == payload
        assert everything.get(timeout=10) == keys.session_say("web-1")
        with pytest.raises(queue.Empty):
            everything.get(timeout=0.5)
