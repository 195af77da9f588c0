"""Perception's one entry: RGB-D frames in, the world and its sensor valuation out.

``Perceiver`` keeps what one camera has seen (tracks, bins, lids) across frames;
``perceive(frame, prior)`` is the one-shot form. Everything comes from the frames; a ``prior``
scene only names things: the bins' places (known beforehand, as in the paper), and the ids and
colours of the scene's cubes, which a frame must confirm (see ``tracking``).
"""

from __future__ import annotations

import logging

from common import tasks
from common.messages import RgbdFrame, WorldState
from common.propositions import object_token, sensor_names
from common.scenes import Scene
from services.perception import segmentation, tracking, world as world_mod
from services.perception.frames import FrameError, frame_arrays_checked
from services.perception.geometry import CameraCache
from services.perception.sensors import sensors, with_former_names

log = logging.getLogger(__name__)

__all__ = ["FrameError", "Perceiver", "perceive"]


class Perceiver:
    """Perception of one camera's frame stream.

    ``prior``: a scene known beforehand (the scene the robot loaded, or a previous world): its
    bins' places and, with ``seed_cubes``, its cubes' ids and colours. ``task``: the world's
    task; by default the prior's, else the first task whose tables have bins when bins are seen,
    or none (``common.tasks.for_table``).
    """

    def __init__(self, prior: Scene | None = None, *, task: str | None = None,
                 seed_cubes: bool = True) -> None:
        self.name = prior.name if prior is not None else "perceived"
        self.task = task or (prior.task if prior is not None else None)
        self.bins = world_mod.known_bins(prior)
        self.bins_known = bool(self.bins)
        self.lids: dict[str, bool] = {b.id: bool(b.lid) for b in (prior.bins if prior else [])}
        self.tracker = tracking.Tracker.seeded(prior if seed_cubes else None)
        self.cameras = CameraCache()
        self.prior = prior
        # Every sensor proposition this camera has had a value for (and the prior's): one whose
        # object is no longer in the world stays, false, so that a cube carried away or gone
        # reads "not observed" rather than "unknown".
        self.sensor_names: set[str] = set(sensor_names(prior)) if prior is not None else set()
        # The name each cube has gone by (token -> cube id; the latest cube wins a name).
        self.former_names: dict[str, str] = {
            object_token(prior, c.id): c.id for c in prior.cubes} if prior is not None else {}
        self.frames_rejected = 0
        self.last_rejection = ""
        self.latest: WorldState | None = None

    def perceive(self, frame: RgbdFrame) -> WorldState:
        """The world seen in ``frame``; FrameError (counted in ``frames_rejected``) if the
        frame cannot be used, and then the tracks stay as they were."""
        try:
            state = self._perceive(frame)
        except (FrameError, world_mod.WorldError) as exc:
            self.frames_rejected += 1
            self.last_rejection = str(exc)
            raise FrameError(str(exc)) from None
        self.latest = state
        return state

    def _perceive(self, frame: RgbdFrame) -> WorldState:
        rgb, depth, extrinsics = frame_arrays_checked(frame)
        camera = self.cameras.model(frame.width, frame.height, frame.fx, frame.fy, frame.cx,
                                    frame.cy, extrinsics)
        seg = segmentation.segment(camera, rgb, depth, search_bins=not self.bins_known)
        if not self.bins_known and seg.bins:
            self._learn_bins(seg.bins)
        for b in self.bins:
            lid = segmentation.detect_lid(camera, seg.heights, seg.plane, b.x, b.y).lid_closed
            if lid is not None:   # None: something above the bin hides its lid
                self.lids[b.id] = lid
        self.tracker.update(seg, camera, frame.seq, bins_closed=dict(self.lids),
                            bin_of=lambda x, y: world_mod.bin_containing(self.bins, x, y))
        task = self.task or tasks.for_table(bool(self.bins)).name
        world = world_mod.build_world(self.name, task, self.tracker.tracks, self.bins, self.lids)
        present = {o.id for o in world.objects}
        unobserved = sorted(t.id for t in self.tracker.tracks
                            if not t.observed and t.id in present)
        values = sensors(world, unobserved)
        values = with_former_names(world, values, self.former_names)
        self.former_names.update({object_token(world, c.id): c.id for c in world.cubes})
        self.sensor_names |= set(values)
        values |= {name: False for name in self.sensor_names - set(values)}
        return WorldState(world=world, sensors=dict(sorted(values.items())),
                          sim_time=frame.sim_time, frame_seq=frame.seq, unobserved=unobserved,
                          frames_rejected=self.frames_rejected, scene_epoch=frame.scene_epoch)

    def _learn_bins(self, detected: list[segmentation.BinDetection]) -> None:
        found = world_mod.bins_from_detections(detected)
        sides = {b.side for b in self.bins}
        self.bins += [b for b in found if b.side not in sides]
        # Both bins of a sorting table found: they do not move, stop searching for them.
        self.bins_known = {b.side for b in self.bins} == {"left", "right"}


def perceive(frame: RgbdFrame, prior: Scene | None = None, *, task: str | None = None,
             seed_cubes: bool = True) -> WorldState:
    """One frame's world with a fresh Perceiver (see ``Perceiver`` for the arguments)."""
    return Perceiver(prior, task=task, seed_cubes=seed_cubes).perceive(frame)
