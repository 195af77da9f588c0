"""Shared fixtures: synthetic frames of scenes, made once per test session.

Perception's own tests need no other service: their frames come from ``synthetic``; the frames
the robot renders are tested in the repository's ``tests/test_perception_*.py``.
"""

from __future__ import annotations

import pytest

from common.messages import RgbdFrame
from common.scenes import Scene, encode_scene
from services.perception.tests.synthetic import frame_of

_FRAMES: dict[bytes, RgbdFrame] = {}


def synthetic_frame(scene: Scene) -> RgbdFrame:
    """The synthetic overhead frame of ``scene`` (seq 0, epoch 0), made once per session."""
    key = encode_scene(scene)
    if key not in _FRAMES:
        _FRAMES[key] = frame_of(scene)
    return _FRAMES[key]


@pytest.fixture(scope="session")
def synthetic():
    return synthetic_frame
