"""The grounder service over a real Zenoh peer: the reply on the bus is ``core.ground``'s, bad
requests get typed errors, and the service keeps answering after them."""

from __future__ import annotations

import msgspec
import pytest

from common import keys
from common.client import NoReply, RemoteError
from common.messages import ErrorReply, GroundReply, GroundRequest
from common.scenes import load_scene
from services.grounder.core import ground
from services.grounder.service import build
from tests.waiting import wait_for

TEXT = "Pick up the blue cube and drop it in the right bin."
# Generous: under load (CI runs the suite on two workers) a first grounding can take seconds.
TIMEOUT = 30.0


def _reachable(client, scene) -> None:
    """Wait until the queryable answers a valid request: the service's routes are up."""
    def answers() -> bool:
        try:
            client.request(keys.GROUND, GroundRequest(text=TEXT, world=scene), timeout=5)
        except NoReply:   # no route yet, or too slow: ask again until the deadline
            return False
        return True
    wait_for(answers, timeout=60, what="the grounder queryable to answer")


def _raw_error(client, payload: bytes) -> ErrorReply:
    replies = list(client.session.get(keys.GROUND, payload=payload, timeout=TIMEOUT))
    assert len(replies) == 1 and replies[0].err is not None, replies
    return msgspec.json.decode(replies[0].err.payload.to_bytes(), type=ErrorReply)


def test_reply_is_core_ground(serve, client):
    scene = load_scene("sorting-02")
    with serve(build()):
        _reachable(client, scene)  # the first grounding loads the model: seconds under load
        reply = client.request(keys.GROUND, GroundRequest(text=TEXT, world=scene),
                               timeout=TIMEOUT)
        assert isinstance(reply, GroundReply)
        assert reply == ground(TEXT, scene)
        assert [(s.action, s.gripper, s.object) for s in reply.scopes] == [
            ("pickup", "right", "cube_blue_1"), ("drop", "right", "bin_right")]
        # A stacking scene, and an instruction with a mistake in it: the problem comes back in
        # the reply, not as an error.
        stacking = load_scene("stacking-03")
        text = "Take the red cube"
        assert client.request(keys.GROUND, GroundRequest(text=text, world=stacking)) == \
            ground(text, stacking)
        mistaken = client.request(keys.GROUND, GroundRequest(
            text="Put the yellow cube in the left bin", world=scene))
        assert mistaken.scopes == [] and any("yellow" in p for p in mistaken.problems)


def test_garbage_and_empty_text_get_errors_and_the_service_keeps_answering(serve, client):
    scene = load_scene("sorting-02")
    service = build()
    with serve(service):
        _reachable(client, scene)
        for payload in (b"", b"junk", b"\xff\xfe", b"{}", b'{"text": 3}',
                        b'{"text": "pick up the cube", "world": {"name": "x"}}'):
            error = _raw_error(client, payload)
            assert error.code == "bad_request" and error.service == "grounder", error
        for text in ("", "   \n\t "):
            with pytest.raises(RemoteError) as raised:
                client.request(keys.GROUND, GroundRequest(text=text, world=scene),
                               timeout=TIMEOUT)
            assert raised.value.error.code == "bad_request"
            assert "empty instruction" in raised.value.error.message
        assert service.bad_input_counts()[keys.GROUND] == 8
        # Text it cannot understand is an answer with problems, not an error.
        nonsense = client.request(keys.GROUND, GroundRequest(text="zorp blick", world=scene),
                                  timeout=TIMEOUT)
        assert nonsense.scopes == [] and nonsense.problems
        reply = client.request(keys.GROUND, GroundRequest(text=TEXT, world=scene),
                               timeout=TIMEOUT)
        assert reply == ground(TEXT, scene)
