"""Every service bounds what it sends as strictly as what it accepts (issue 29, finding 8): the
grounder replied to a 10,000-character instruction with one 9,980-character word with texts
longer than ``GroundReply`` allows, so the dialog failed to decode it ("The grounder failed:
DecodeError", status 1 for the user's own input). Now a reply or sample whose texts are too long
goes out with them cut to their maximum length, and one that breaks its contract otherwise goes
out as an ``internal`` error, never as bytes the peer cannot decode. A test per reply type (and
per published type) with every text past its maximum, through a real service and client; and
the grounder's case through the real grounder, dialog and ``session`` command."""

from __future__ import annotations

import queue

import msgspec
import msgspec.inspect as inspect
import pytest

from common import keys
from common.client import BusClient, RemoteError
from common.codec import DecodeError, fit_texts, reply_codec
from common.config import client_config
from common.keys import CONTRACTS
from common.messages import GroundRequest, GroundReply, MAX_TEXT_CHARS
from common.runner import Service
from common.scenes import load_scene
from services.cli import main
from services.dialog.service import build
from services.dialog.store import SessionStore
from services.dialog.tests.test_clarify import case, blue_cubes, picked
from services.dialog.tests.test_service import fake_services
from services.grounder.service import build as grounder_service
from tests.conftest import RunningService, dialog_on_fake_stack
from tests.message_examples import EXAMPLES

LONG_WORD = "x" * 9_980
HOSTILE_INSTRUCTION = f"Pick up the {LONG_WORD}"[:MAX_TEXT_CHARS]


def lengthened(value, info, grown: list):
    """``value`` with every free text (a maximum length and no pattern) past its maximum."""
    if isinstance(info, inspect.Metadata):
        return lengthened(value, info.type, grown)
    if isinstance(info, inspect.StrType) and isinstance(value, str):
        if info.max_length is not None and info.pattern is None and info.max_length < 10**5:
            grown.append(info.max_length)
            return "€" * (info.max_length + 50)
        return value
    if isinstance(info, inspect.StructType) and isinstance(value, info.cls):
        if hasattr(info.cls, "__post_init__"):  # (checks itself: cannot even be made too long)
            return value
        return msgspec.structs.replace(value, **{
            f.name: lengthened(getattr(value, f.name), f.type, grown) for f in info.fields})
    if isinstance(info, inspect.ListType) and isinstance(value, list):
        return [lengthened(v, info.item_type, grown) for v in value]
    if isinstance(info, inspect.DictType) and isinstance(value, dict):
        return {k: lengthened(v, info.value_type, grown) for k, v in value.items()}
    if isinstance(info, inspect.UnionType):
        for option in info.types:
            if isinstance(option, inspect.StructType) and isinstance(value, option.cls) or \
                    isinstance(option, (inspect.StrType, inspect.ListType, inspect.DictType)) \
                    and isinstance(value, {inspect.StrType: str, inspect.ListType: list,
                                           inspect.DictType: dict}[type(option)]):
                return lengthened(value, option, grown)
    return value


def hostile(message_type: type):
    grown: list[int] = []
    value = lengthened(EXAMPLES[message_type], inspect.type_info(message_type), grown)
    return value, grown


def texts_of(value) -> list[str]:
    if isinstance(value, str):
        return [value]
    if isinstance(value, msgspec.Struct):
        return [t for f in value.__struct_fields__ for t in texts_of(getattr(value, f))]
    if isinstance(value, (list, tuple)):
        return [t for v in value for t in texts_of(v)]
    if isinstance(value, dict):
        return [t for v in value.values() for t in texts_of(v)]
    return []


QUERY_KEYS = sorted(k for k, c in CONTRACTS.items() if c.request is not None)
PUBLISHED_KEYS = sorted(k for k, c in CONTRACTS.items()
                        if c.publish is not None and c.publish in EXAMPLES)


@pytest.mark.parametrize("key", QUERY_KEYS)
def test_a_reply_with_every_text_too_long_arrives_cut_never_undecodable(key, router):
    reply_type = CONTRACTS[key].reply
    reply, grown = hostile(reply_type)
    if not grown:
        pytest.skip(f"{reply_type.__name__} has no free text (names and numbers only)")
    with pytest.raises(DecodeError):  # as it was: the peer could not decode it
        reply_codec(key).decode(reply_codec(key).encode(reply))
    service = Service(CONTRACTS[key].owner)
    service.queryable(key)(lambda request: reply)
    with RunningService(service, router), BusClient(client_config([router])) as client:
        got = client.request(key, EXAMPLES[CONTRACTS[key].request], timeout=20)
    assert isinstance(got, reply_type)
    cut = [t for t in texts_of(got) if t.endswith("…")]
    assert cut and all(len(t) in grown for t in cut)
    assert got == fit_texts(reply)


@pytest.mark.parametrize("key", PUBLISHED_KEYS)
def test_a_sample_with_every_text_too_long_arrives_cut(key, router):
    message_type = CONTRACTS[key].publish
    message, grown = hostile(message_type)
    if not grown:
        pytest.skip(f"{message_type.__name__} has no free text")
    service = Service(CONTRACTS[key].owner)
    publish = service.publisher(key)
    received: queue.Queue = queue.Queue()
    with RunningService(service, router), BusClient(client_config([router])) as client:
        client.subscribe(key, received.put)
        for _ in range(100):
            publish(message)
            try:
                got = received.get(timeout=0.2)
                break
            except queue.Empty:
                continue
        else:
            raise AssertionError(f"no {message_type.__name__} arrived on {key}")
    assert isinstance(got, message_type) and got == fit_texts(message)


def test_a_reply_that_breaks_its_contract_otherwise_is_an_internal_error(router):
    too_many = GroundReply(task="sorting", references={"Not An Id!": "the cube"})
    service = Service("grounder")
    service.queryable(keys.GROUND)(lambda request: too_many)
    with RunningService(service, router), BusClient(client_config([router])) as client:
        with pytest.raises(RemoteError) as raised:
            client.request(keys.GROUND, EXAMPLES[GroundRequest], timeout=20)
    assert raised.value.error.code == "internal"
    assert "breaks its own contract" in raised.value.error.message


def test_the_grounder_answers_the_longest_instruction_within_its_contract(router):
    with RunningService(grounder_service(), router), \
            BusClient(client_config([router])) as client:
        reply = client.request(keys.GROUND, GroundRequest(
            text=HOSTILE_INSTRUCTION, world=load_scene("sorting-01")), timeout=60)
    assert reply.problems and all(len(p) <= 2_000 for p in reply.problems)
    # (the word is last in its clause, so the robot asks what it means; either way it names it)
    assert reply.problems[0].startswith(("I don't know the word 'xxxx",
                                         "I don't know what 'xxxx"))


def test_session_with_the_longest_instruction_is_not_understood_status_2(capsys, tmp_path):
    """Through the real grounder and dialog: the user's input, so 2 (it was 1, DecodeError)."""
    _, fake, _ = case([blue_cubes(2, 5)], picked((2, 5)))
    dialog = build(speech=False, store=SessionStore(tmp_path / "s.sqlite"))
    with dialog_on_fake_stack(dialog, fake_services(fake),
                              grounder=grounder_service()) as endpoint:
        status = main(["session", "--scene", "sorting-01", "--instruction", HOSTILE_INSTRUCTION,
                       "--no-execute", "--answer", "yes", "--connect", endpoint])
    err = capsys.readouterr().err
    assert status == 2, err
    assert "not understood: I don't know the word 'xxx" in err and "DecodeError" not in err
