"""Bad frames are rejected with a reason, counted, and the next good frame is perceived."""

from __future__ import annotations

import msgspec
import numpy as np
import pytest

from common import keys
from common.codec import DecodeError, sample_codec
from common.scenes import load_scene
from services.perception.core import Perceiver
from services.perception.frames import FrameError, frame_arrays_checked


def _with(frame, *, rgb=None, depth=None, **fields):
    good_rgb, good_depth, _ = frame_arrays_checked(frame)
    rgb = good_rgb if rgb is None else rgb
    depth = good_depth if depth is None else depth
    return msgspec.structs.replace(frame, rgb=np.ascontiguousarray(rgb).tobytes(),
                                   depth=np.ascontiguousarray(depth, dtype=np.float32).tobytes(),
                                   **fields)


def _bad_frames(frame):
    rgb, depth, _ = frame_arrays_checked(frame)
    nan = depth.copy()
    nan[100:110, 200:210] = np.nan
    inf = depth.copy()
    inf[0, 0] = np.inf
    negative = depth.copy()
    negative[5, 5] = -1.0
    skewed = list(frame.extrinsics)
    skewed[1] *= 2.0   # a rotation entry of -1 becomes -2
    return {
        "nan depth": (_with(frame, depth=nan), "NaN/inf"),
        "inf depth": (_with(frame, depth=inf), "NaN/inf"),
        "negative depth": (_with(frame, depth=negative), "<= 0"),
        "constant depth": (_with(frame, depth=np.full_like(depth, 1.1)), "constant"),
        "black rgb": (_with(frame, rgb=np.zeros_like(rgb)), "all zero"),
        "tiny": (_with(frame, rgb=rgb[:16, :16], depth=depth[:16, :16], width=16, height=16),
                 "smaller than"),
        "not rigid": (msgspec.structs.replace(frame, extrinsics=skewed), "not a rigid"),
        "no table": (_with(frame, depth=np.random.default_rng(1).uniform(
            0.5, 2.0, depth.shape)), "no table plane"),
    }


@pytest.fixture(scope="module")
def frame(synthetic):
    return synthetic(load_scene("sorting-05"))


@pytest.mark.parametrize("case", ["nan depth", "inf depth", "negative depth", "constant depth",
                                  "black rgb", "tiny", "not rigid", "no table"])
def test_a_bad_frame_is_rejected_with_its_reason(frame, case):
    bad, reason = _bad_frames(frame)[case]
    with pytest.raises(FrameError, match=reason):
        Perceiver().perceive(bad)


def test_rejections_are_counted_and_the_next_frame_is_used(frame):
    perceiver = Perceiver(load_scene("sorting-05"))
    good = perceiver.perceive(frame)
    for bad, _ in _bad_frames(frame).values():
        with pytest.raises(FrameError):
            perceiver.perceive(bad)
    after = perceiver.perceive(msgspec.structs.replace(frame, seq=9))
    assert perceiver.frames_rejected == 8 and after.frames_rejected == 8
    assert after.world == good.world and after.frame_seq == 9


def test_wrong_byte_counts_never_reach_perception(frame):
    # The boundary is the message type: a frame whose buffers do not match its size cannot be
    # built or decoded, so frame_arrays_checked never sees one.
    with pytest.raises(ValueError, match="depth has"):
        msgspec.structs.replace(frame, depth=frame.depth[:-4])
    with pytest.raises(DecodeError, match="depth has"):
        sample_codec(keys.RGBD).decode(msgspec.msgpack.encode(
            {**msgspec.structs.asdict(frame), "depth": frame.depth[:-4]}))
