"""What one client can cost everyone else (issue 29, finding 1): a flood of instructions with
fresh session ids from one client is taken on only a few at a time and the rest turned away as
busy, or because that client has a robot or a place in line already (nothing started or stored
for them), so that the next person is told where they stand and served in turn; an
abandoned session is let go; a session speaking faster than its rate is not heard past it.
Over a real router with the real dialog service and the dialog tests' fake services (the time
it costs is measured by ``specrepair bench flood``; here: what happened)."""

from __future__ import annotations

import json
import queue
import time

import pytest

from common import keys
from common.client import SENDER, BusClient
from common.config import client_config
from common.conversation import Conversation, DialogClient, new_session_id, new_session_token
from common.messages import Say, Utterance, WorldState
from common.propositions import sensor_valuation
from services.cli import main
from services.dialog.admission import Admission, AdmissionLimits, TokenBucket
from services.dialog.lease import LeaseLimits
from services.dialog.service import build
from services.dialog.store import SessionStore
from services.web.app import tab_sender
from services.dialog.tests.test_clarify import PICK, blue_cubes, case, picked
from services.dialog.tests.test_service import fake_services
from tests.conftest import RunningService, dialog_on_fake_stack
from tests.waiting import wait_for

FLOOD = 60


@pytest.fixture
def stack(tmp_path):
    _, fake, _ = case([blue_cubes(2, 5)], picked((2, 5)))
    store = SessionStore(tmp_path / "sessions.sqlite")
    # a conversation that does nothing lets the robot go after 3 s (5 min in use)
    dialog_service = build(speech=False, store=store, lease=LeaseLimits(idle_s=3.0, warn_s=1.0))
    with dialog_on_fake_stack(dialog_service, fake_services(fake)) as endpoint:
        yield endpoint, dialog_service.core, store


def test_a_flood_from_one_client_holds_one_robot_and_the_next_person_is_told_their_place(
        stack, capsys):
    """One robot: the flood's first conversation has it (first come, first served), every
    other one of that client is turned away (one robot and one place in line per sender); the
    next person is told at once that they are second in line, and is served when the
    flooder's conversation lets the robot go (here: it idles out)."""
    endpoint, dialog, store = stack
    says: queue.SimpleQueue = queue.SimpleQueue()
    flooded: set[str] = set()
    with BusClient(client_config([endpoint])) as flooder:
        subscriber = flooder.subscribe(keys.SESSION_SAY, lambda say: says.put(say)
                                       if say.session_id in flooded else None)
        publish = flooder.publisher(keys.UTTERANCE)
        for _ in range(FLOOD):
            session_id = new_session_id("flood")
            flooded.add(session_id)
            publish(Utterance(session_id=session_id, text=PICK, scene="sorting-03",
                              execute=False, token=new_session_token()))
        wait_for(lambda: dialog.admission.turned_away + dialog.lease_refused + len(
            [s for s in flooded if s in dialog.sessions]) >= FLOOD, timeout=30,
            what="every flooded instruction handled")
        status = main(["session", "--scene", "sorting-03", "--instruction", PICK,
                       "--no-execute", "--answer", "the one on your left", "--answer", "yes",
                       "--json", "--connect", endpoint])
        out, err = capsys.readouterr()
        assert status == 0, err
        honest = json.loads(out)["session_id"]
        subscriber.undeclare()
    # told its place at once, served once the flooder's one conversation let the robot go
    assert "All robots are busy; you are second in line." in err
    first: dict[str, Say] = {}
    while not says.empty():
        say = says.get()
        first.setdefault(say.session_id, say)
    taken = [sid for sid, say in first.items() if say.kind == "prompt"]
    assert len(taken) == 1  # one robot, one conversation of the flooder's
    assert store.session(taken[0])["state"] == "abandoned"  # idled out: the next one served
    assert dialog.admission.turned_away + dialog.lease_refused == FLOOD - 1
    assert dialog.lease_refused >= 1
    told = [s for s in first.values() if s.session_id not in taken]
    # told so up to a burst, not all of a flood: each answer costs the router and every
    # listener as much as the question did
    limits = dialog.admission.limits
    assert 1 <= len(told) <= limits.busy_answers_burst + 2
    assert all(say.kind == "error" for say in told)
    assert any("already have a conversation with the robot" in say.text for say in told)
    stored = {s["id"] for s in store.sessions()}
    assert honest in stored
    assert not {s.session_id for s in told} & stored  # nothing kept of what was turned away
    assert stored & flooded == set(taken)


def _first_say(session, within: float = 20.0) -> Say:
    return session.link.next_say(timeout=within)


def test_two_tabs_over_one_client_each_have_a_conversation_and_one_tab_not_two(stack):
    """A web server is one client for every tab: each tab names itself as the sender
    (Conversation(sender=...), the page's hash of its tab id), so two tabs are two people
    to the dialog's shares: one has the robot, the other waits in line (not turned away);
    the first tab starting a second conversation while its first holds the robot is."""
    endpoint, dialog, _ = stack
    with BusClient(client_config([endpoint], identity="web")) as web:
        first = Conversation(web, scene="sorting-03", execute=False, prefix="web",
                             sender=tab_sender("tab-one"))
        second = Conversation(web, scene="sorting-03", execute=False, prefix="web",
                              sender=tab_sender("tab-two"))
        holding = first.instruct(PICK)
        assert _first_say(holding).kind == "prompt"  # tab one has the robot and is asked
        waiting = second.instruct(PICK)
        told = _first_say(waiting)
        assert told.text == "All robots are busy; you are second in line.", told
        again = Conversation(web, scene="sorting-03", execute=False, prefix="web",
                             sender=tab_sender("tab-one"))
        refused = _first_say(again.instruct(PICK))
        assert refused.kind == "error"
        assert "already have a conversation with the robot" in refused.text
        assert dialog.lease_refused == 1
        first.end()  # tab one's conversation over: tab two is served
        says = [_first_say(waiting), _first_say(waiting)]
        assert [say.kind for say in says][-1] == "prompt", says
        second.end()
    with pytest.raises(ValueError, match="bad sender"):
        Conversation(web, sender="a/b")


def test_a_tab_is_named_by_a_hash_of_its_id_never_the_cookie():
    sender = tab_sender("some-tab-id")
    assert SENDER.match(sender) and sender != tab_sender("other-tab-id")
    assert "some-tab-id" not in sender and len(sender) == 32


def test_a_client_turned_away_as_busy_sends_its_words_again_and_is_answered(stack, capsys):
    """The honest client's side: told "busy", it tries again a moment later."""
    endpoint, dialog, _ = stack
    dialog.admission.limits = AdmissionLimits(starting=0, retry_after_s=0.2)
    released = []

    def release():
        dialog.admission.limits = AdmissionLimits()
        released.append(time.monotonic())
    import threading
    threading.Timer(1.0, release).start()
    status = main(["session", "--scene", "sorting-03", "--instruction", PICK, "--no-execute",
                   "--answer", "the one on your left", "--answer", "yes",
                   "--connect", endpoint])
    err = capsys.readouterr().err
    assert status == 0, err
    assert released and dialog.admission.turned_away >= 2


def test_a_session_over_its_rate_is_not_heard_past_it():
    admission = Admission(AdmissionLimits(utterances_burst=3, utterances_per_s=1.0))
    assert [admission.may_speak("s", 0.0) for _ in range(5)] == [True, True, True, False, False]
    assert admission.may_speak("s", 1.01) and not admission.may_speak("s", 1.02)
    assert admission.dropped == 3


def test_new_sessions_are_shared_out_by_sender_and_limited_in_all():
    admission = Admission(AdmissionLimits(starting=3, starting_per_sender=2))
    for k in range(2):
        assert admission.new_session("flooder", 0, 0.0) is None
        admission.started(f"f{k}", "flooder", 0.0)
    assert "this sender's" in admission.new_session("flooder", 2, 0.0)
    assert admission.new_session("honest", 2, 0.0) is None
    admission.started("h", "honest", 0.0)
    assert "3 sessions are starting" in admission.new_session("another", 3, 0.0)
    admission.waiting("f0")  # it asked its question: started
    assert admission.new_session("another", 3, 0.0) is None
    assert "open" in Admission(AdmissionLimits(open_sessions=5)).new_session("x", 5, 0.0)


def test_a_token_bucket_gives_its_burst_then_its_rate():
    bucket = TokenBucket(2, 0.5, now=0.0)
    assert [bucket.take(0.0) for _ in range(3)] == [True, True, False]
    assert not bucket.take(1.0) and bucket.take(2.1)


def test_an_abandoned_session_is_let_go_and_stored_as_abandoned(tmp_path):
    """A session that asked its question and then heard nothing for idle_s."""
    _, fake, _ = case([blue_cubes(2, 5)], picked((2, 5)))
    store = SessionStore(tmp_path / "sessions.sqlite")
    dialog_service = build(speech=False, store=store, admission=AdmissionLimits(idle_s=1.0))
    dialog = dialog_service.core
    with dialog_on_fake_stack(dialog_service, fake_services(fake)) as endpoint, \
            BusClient(client_config([endpoint])) as client, \
            DialogClient(client, "abandoned-1") as talk:
        talk.wait_for_dialog(timeout=10)
        talk.utter(PICK, scene="sorting-03", execute=False)
        assert talk.next_say(timeout=30).kind == "prompt"
        wait_for(lambda: "abandoned-1" not in dialog.sessions, timeout=30,
                 what="the abandoned session let go")
    assert store.session("abandoned-1")["state"] == "abandoned"
    assert not dialog.admission.last_heard and not dialog.admission.starting


def test_with_two_cells_a_flood_has_one_and_the_next_person_is_asked_at_once(tmp_path, capsys):
    """Two cells: the flood's first conversation has one, nothing more of that client's is
    taken on, and the next person gets the other cell and their first question without waiting
    in line."""
    from services.dialog.tests.test_cells import Cell
    _, fake, _ = case([blue_cubes(2, 5)], picked((2, 5)))
    store = SessionStore(tmp_path / "sessions.sqlite")
    dialog_service = build(speech=False, store=store)
    c2 = Cell("c2")
    c2.scene = fake.scene
    c2.seen = WorldState(world=fake.scene, sensors=sensor_valuation(fake.scene))
    with dialog_on_fake_stack(dialog_service, fake_services(fake)) as endpoint, \
            RunningService(c2.robot, endpoint), RunningService(c2.perception, endpoint), \
            BusClient(client_config([endpoint])) as flooder:
        dialog = dialog_service.core
        wait_for(lambda: len(dialog.lease.cells) == 2, what="both cells known")
        publish = flooder.publisher(keys.UTTERANCE)
        for _ in range(FLOOD):
            publish(Utterance(session_id=new_session_id("flood"), text=PICK, scene="sorting-03",
                              execute=False, token=new_session_token()))
        wait_for(lambda: dialog.admission.turned_away + dialog.lease_refused >= FLOOD - 1,
                 timeout=30, what="every flooded instruction handled")
        status = main(["session", "--scene", "sorting-03", "--instruction", PICK,
                       "--no-execute", "--answer", "the one on your left", "--answer", "yes",
                       "--json", "--connect", endpoint])
        out, err = capsys.readouterr()
    assert status == 0, err
    assert "in line" not in err  # asked at once, on the other cell
    assert json.loads(out)["verdict"] == "realizable"
    assert sum(1 for holder in dialog.lease.cells.values() if holder) <= 1
