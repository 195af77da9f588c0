"""Contract tests for every message type of every v1 key: round trip, schema snapshot, garbage."""

from __future__ import annotations

import json
import os
from pathlib import Path

import msgspec
import pytest

from common import messages
from common.codec import Codec, DecodeError, reply_codec, request_codec, sample_codec
from common import keys
from common.keys import CELL_SERVICES, CONTRACTS, SERVICES, alive_key, alive_name, at, \
    contract, instance_key, key
from tests.message_examples import EXAMPLES

SNAPSHOT = Path(__file__).parent / "snapshots" / "message_schemas.json"
MESSAGE_TYPES = sorted({t for c in CONTRACTS.values() for t in c.types} | {messages.ErrorReply},
                       key=lambda t: t.__name__)
CODECS = [(c.key, role, getattr(c, role)) for c in CONTRACTS.values()
          for role in ("publish", "request", "reply") if getattr(c, role) is not None]
CODEC_OF = {"publish": sample_codec, "request": request_codec, "reply": reply_codec}

GARBAGE = [b"", b"\x00\xff\xfe", b"null", b"[]", b"{}", b'{"session_id": 5}', b"\x81\xa1a\x01",
           b"{" * 50_000, b'"' + b"x" * 100 + b'"', "ünïcödé ✓".encode(), bytes(range(256))]


def test_every_key_has_the_design_shape():
    for k, c in CONTRACTS.items():
        parts = k.split("/")
        if parts[1:3] == ["dialog", "v2"] and k != keys.CELLS:  # a session's own say
            assert k == keys.session_say("*") and c.owner == "dialog"
            continue
        if len(parts) == 5:  # one instance's: specrepair/<service>/*/v2/<noun>
            prefix, service, instance, version, noun = parts
            assert (prefix, instance, version) == ("specrepair", "*", "v2")
            assert keys.instance_key(service, "*", noun) == k and c.owner == service
            assert at(k, "c2") == f"specrepair/{service}/c2/v2/{noun}"
            assert contract(at(k, "c2")) is c
            continue
        prefix, service, version, noun = parts
        assert prefix == "specrepair" and version in ("v1", "v2")
        assert service in SERVICES and c.owner == service
        assert key(service, noun, int(version[1:])) == k
    assert alive_key("synth") == "specrepair/alive/synth"
    assert alive_key("synth", "w2") == "specrepair/alive/synth/w2"
    assert alive_key("robot", "c2") == "specrepair/alive/robot/c2"
    assert alive_name("specrepair/alive/robot/c2") == "robot/c2"
    assert alive_name("specrepair/alive/robot/C2") is None
    assert {s for s in CELL_SERVICES} == {"robot", "perception"}
    with pytest.raises(KeyError, match="not a specrepair key"):
        contract("specrepair/synth/v1/nope")
    with pytest.raises(ValueError, match="unknown service"):
        key("planner", "plan")


@pytest.mark.parametrize("message_type", MESSAGE_TYPES, ids=lambda t: t.__name__)
def test_every_message_is_frozen_and_keyword_only(message_type):
    example = EXAMPLES[message_type]
    assert message_type.__struct_config__.frozen
    with pytest.raises(TypeError):
        message_type(*[getattr(example, f) for f in message_type.__struct_fields__][:1] or [None])
    if message_type.__struct_fields__:
        with pytest.raises(AttributeError):
            setattr(example, message_type.__struct_fields__[0], None)


@pytest.mark.parametrize("key_name,role,message_type", CODECS,
                         ids=[f"{k.split('/')[1]}.{k.split('/')[-1]}.{r}" for k, r, _ in CODECS])
def test_round_trip(key_name, role, message_type):
    codec: Codec = CODEC_OF[role](key_name)
    example = EXAMPLES[message_type]
    assert codec.decode(codec.encode(example)) == example
    assert str(codec.encoding).endswith(message_type.__name__)


@pytest.mark.parametrize("key_name,role,message_type", CODECS,
                         ids=[f"{k.split('/')[1]}.{k.split('/')[-1]}.{r}" for k, r, _ in CODECS])
def test_garbage_is_a_one_line_decode_error(key_name, role, message_type):
    codec = CODEC_OF[role](key_name)
    valid = codec.encode(EXAMPLES[message_type])
    for payload in [*GARBAGE, valid[: len(valid) // 2], valid + b"\x00"]:
        if message_type in (messages.WorldQuery, messages.CellsRequest) and payload in (
                b"{}", b'{"session_id": 5}'):
            continue  # any JSON object is a valid one of these: unknown fields are ignored
        with pytest.raises(DecodeError) as error:
            codec.decode(payload)
        reason = str(error.value)
        assert "\n" not in reason and message_type.__name__ in reason and len(reason) < 500


def test_wrong_type_is_refused_on_encode():
    with pytest.raises(TypeError, match="carries SynthRequest"):
        request_codec("specrepair/synth/v1/synthesize").encode(EXAMPLES[messages.GroundRequest])


def test_constraints_are_enforced_at_the_boundary():
    codec = sample_codec("specrepair/dialog/v1/utterance")
    too_long = msgspec.msgpack.encode({"session_id": "s", "text": "x" * 10_001})
    with pytest.raises(DecodeError, match="length <= 10000"):
        codec.decode(too_long)
    bad_id = msgspec.msgpack.encode({"session_id": "a b/c"})
    with pytest.raises(DecodeError, match="session_id"):
        codec.decode(bad_id)
    frame = EXAMPLES[messages.RgbdFrame]
    fields = msgspec.structs.asdict(frame)
    short = msgspec.msgpack.encode({**fields, "rgb": b"\x00" * 3})
    with pytest.raises(DecodeError, match="rgb has 3 bytes"):
        sample_codec("specrepair/robot/c1/v2/rgbd").decode(short)


def _schemas() -> dict:
    return {t.__name__: msgspec.json.schema(t) for t in MESSAGE_TYPES}


def test_schema_snapshot():
    """Any change to a message's shape shows in review as a change of this snapshot."""
    current = _schemas()
    if os.environ.get("SPECREPAIR_UPDATE_SNAPSHOTS"):
        SNAPSHOT.write_text(json.dumps(current, indent=1, sort_keys=True) + "\n")
    committed = json.loads(SNAPSHOT.read_text())
    assert current == committed, (
        "message schemas changed; review, then run "
        "SPECREPAIR_UPDATE_SNAPSHOTS=1 pytest tests/test_contracts.py -k snapshot")


@pytest.mark.parametrize("name,key_name,role", [
    ("reply", "specrepair/grounder/v1/ground", "reply"),
    ("request", "specrepair/grounder/v1/ground", "request"),
    ("say", "specrepair/dialog/v2/session/cli-1/say", "publish"),
])
def test_clarification_messages_round_trip(name, key_name, role):
    """A grounding that asks which object, the answer sent back, and the robot's question."""
    from tests.message_examples import CLARIFYING
    codec: Codec = CODEC_OF[role](key_name)
    example = CLARIFYING[name]
    assert codec.decode(codec.encode(example)) == example


def test_a_choice_needs_candidates_to_ground_the_answer_against():
    codec = request_codec("specrepair/grounder/v1/ground")
    from tests.message_examples import CHOICE, WORLD
    bad = msgspec.structs.replace(CHOICE, candidates=[])
    with pytest.raises(DecodeError):
        codec.decode(msgspec.json.encode(messages.GroundRequest(text="x", world=WORLD,
                                                                choices=[bad])))


def test_only_camera_and_live_view_frames_may_be_dropped_on_a_congested_link():
    import zenoh

    from common.codec import publisher_options
    from common.keys import CONTRACTS, RGBD, VIEW
    published = [key for key, c in CONTRACTS.items() if c.publish is not None]
    dropped = [k for k in published
               if publisher_options(k)["congestion_control"] == zenoh.CongestionControl.DROP]
    assert sorted(dropped) == sorted([RGBD, VIEW])


def test_instance_and_session_keys_find_their_contracts():
    assert keys.instance_key("synth", "w2", "synthesize") == "specrepair/synth/w2/v2/synthesize"
    assert contract("specrepair/synth/w2/v2/synthesize").request is messages.SynthRequest
    assert contract("specrepair/dialog/v2/session/cli-abc_9/say").publish is messages.Say
    assert keys.template("specrepair/grounder/b-1/v2/ground") == keys.WORKER_GROUND
    assert keys.instance_of("specrepair/synth/w2/v2/synthesize") == "w2"
    assert keys.alive_instance("specrepair/alive/synth/w2") == ("synth", "w2")
    assert keys.alive_instance("specrepair/alive/dialog") == ("dialog", None)
    assert keys.alive_service("specrepair/alive/grounder/w1") == "grounder"
    assert keys.worker_key("synth", None) == keys.SYNTHESIZE
    for bad in ("W1", "-w", "a" * 33, "w/1", "*", ""):
        with pytest.raises(ValueError, match="bad instance id"):
            keys.check_instance(bad)
    with pytest.raises(ValueError, match="bad session id"):
        keys.session_say("a/b")
    with pytest.raises(KeyError):
        contract("specrepair/synth/W2/v2/synthesize")
