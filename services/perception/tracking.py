"""Object ids kept stable across frames, and objects kept through occlusion.

How ids are assigned and matched (one frame's cube detections against the tracks so far):

1. **Near match.** Every (track, detection) pair of the same colour — a hidden cube under a
   stack whose colour the camera cannot see matches any colour — costs its distance on the
   table plus ``LEVEL_COST`` per stack level of difference; pairs under ``GATE`` are taken
   greedily, seen detections first, then cheapest first (a cube just lifted off its place,
   whose height reads as a stack over nothing, keeps its id instead of lending it to the
   inferred cube under it).
2. **Moved cube.** A detection still unmatched takes the nearest unmatched track of its colour
   whose last place the camera now sees empty (the cube was moved, not hidden): picked up and
   put elsewhere, it keeps its id.
3. **Kept or gone.** A track still unmatched is kept with its last pose and marked unobserved
   when its last place is hidden (something stands above where its top was, or only a fragment
   of its colour shows there), out of view, or inside a bin whose lid is closed; otherwise the
   camera sees its place empty and the track ends.
4. **Carried cube.** A detection still unmatched that rests on nothing (``level`` -1: held in a
   gripper, or falling) takes the nearest unmatched track of its colour, vacated or not: it is
   a cube already known being carried, never a new one. With none, it is ignored.
5. **New cube.** A detection still unmatched starts a track named ``cube_<color>_<n>``, the
   scene's naming, with the smallest ``n`` no track of that colour uses; new detections are
   numbered nearest the robot first (smallest x), then from the robot's left (largest y).
   Cubes added this way rest on the table or a stack; an inferred cube under a stack whose
   colour no side face shows starts no track when the tracker was seeded (the scene's cubes
   are known: such a "stack" is a cube held in the air over nothing).
6. **Moved, seen late.** When a track ends, a track of its colour started in the last
   ``YOUNG_FRAMES`` frames takes over its id: it is the same cube, seen at its new place while
   the old track still stood (a cube the person carries through the air reads for a moment as a
   stack of cubes of its colour, and the one that lands is one of those).

Seeding: ``Tracker(prior=scene)`` starts with one track per cube of a known scene (the scene the
robot loaded), so that ids match the scene's. A seeded track is only a name and a colour until a
frame confirms it: the rules above apply to it unchanged, so a seeded cube that the camera sees
missing ends like any other.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np

from common.scenes import CUBE_SIZE, Scene
from services.perception.geometry import CameraModel
from services.perception.segmentation import CubeDetection, Segmentation

log = logging.getLogger(__name__)

GATE = 0.08               # m: farthest a cube may move between frames and keep its id by step 1
LEVEL_COST = 0.03         # m of cost per stack level of difference
OCCLUDER_ABOVE = 0.02     # m above a track's top at which a surface hides it
OCCLUDED_SHARE = 0.25     # share of a track's footprint that must be hidden to keep it
FRAGMENT_NEAR = 0.05      # m: a fragment of a track's colour this near means it is partly hidden
YOUNG_FRAMES = 10         # frames (2 s at 5 Hz) a new track may take over an ended one's id


@dataclass
class Track:
    """One cube as perception knows it: its id, colour and last pose, and whether it is seen.

    ``level`` is the number of cubes under it (-1: seen off any resting level, e.g. lifted);
    ``on`` the cube it rests on; ``in_`` the bin it lies in.
    """

    id: str
    color: str
    x: float
    y: float
    level: int = 0
    on: str | None = None
    in_: str | None = None
    observed: bool = False
    confirmed: bool = False
    last_seen: int = -1
    lifted: bool = False
    started: int = -1      # the frame that started the track (-1: seeded from a scene)


@dataclass
class Tracker:
    """The tracks of one camera; ``update`` folds in one frame's detections."""

    tracks: list[Track] = field(default_factory=list)
    seeded_from_prior: bool = False

    @classmethod
    def seeded(cls, prior: Scene | None) -> "Tracker":
        """Tracks for the cubes of a known scene (unconfirmed), or none."""
        tracker = cls()
        if prior is None:
            return tracker
        tracker.seeded_from_prior = True
        for cube in prior.cubes:
            base = prior.base_of(cube.id)
            x, y = base.position if base.position is not None else prior.get(base.in_).position
            tracker.tracks.append(Track(id=cube.id, color=cube.color, x=x, y=y,
                                        level=prior.stack_height(cube.id), on=cube.on,
                                        in_=base.in_))
        return tracker

    def update(self, seg: Segmentation, camera: CameraModel, seq: int,
               bins_closed: dict[str, bool], bin_of) -> None:
        """Match ``seg``'s cubes to the tracks, keep or end the unmatched tracks, start new ones.

        ``bins_closed`` maps bin id to whether its lid is closed; ``bin_of(x, y)`` is the bin
        whose inside covers (x, y), or None.
        """
        detections = seg.cubes
        matched = self._near_matches(detections)
        unmatched_tracks = [t for t in self.tracks if id(t) not in {id(v) for v in matched.values()}]
        vacated = {id(t): self._vacated(t, seg, camera) for t in unmatched_tracks}
        self._moved_matches(detections, matched, unmatched_tracks, vacated)
        self._carried_matches(detections, matched, unmatched_tracks)
        taken = {id(t) for t in matched.values()}
        for index, track in matched.items():
            self._apply(track, detections[index], seq, bin_of)
        kept: list[Track] = []
        ended: list[Track] = []
        for track in self.tracks:
            if id(track) in taken:
                kept.append(track)
                continue
            hidden_in_bin = track.in_ is not None and bins_closed.get(track.in_, False)
            if hidden_in_bin or not vacated.get(id(track), True):
                track.observed = False
                kept.append(track)
            else:
                log.debug("track %s ends: its place is seen empty", track.id)
                ended.append(track)
        self.tracks = kept
        new = [i for i in range(len(detections)) if i not in matched and self._may_start(
            detections[i])]
        new.sort(key=lambda i: (round(detections[i].x, 3), -round(detections[i].y, 3),
                                detections[i].level))
        for index in new:
            detection = detections[index]
            color = detection.color or self._stack_color(detections, detection)
            track = Track(id=self._free_id(color), color=color, x=detection.x, y=detection.y,
                          started=seq)
            self.tracks.append(track)
            matched[index] = track
            self._apply(track, detection, seq, bin_of)
        self._take_over_ids(ended, seq)
        self._link_stacks(detections, matched)

    def _take_over_ids(self, ended: list[Track], seq: int) -> None:
        """Rule 6: an ended track's id goes to the youngest recent track of its colour."""
        for old in ended:
            if any(t.id == old.id for t in self.tracks):
                continue
            young = [t for t in self.tracks if t.color == old.color and t.started >= 0
                     and seq - t.started <= YOUNG_FRAMES and _number(t.id) > _number(old.id)]
            if young:
                heir = max(young, key=lambda t: (t.started, _number(t.id)))
                log.debug("track %s takes over the id %s", heir.id, old.id)
                heir.id = old.id

    # --- matching -------------------------------------------------------------------------

    def _near_matches(self, detections: list[CubeDetection]) -> dict[int, Track]:
        pairs = []
        for i, d in enumerate(detections):
            for t in self.tracks:
                if d.color is not None and d.color != t.color:
                    continue
                level_gap = abs(max(d.level, 0) - max(t.level, 0))
                cost = math.hypot(d.x - t.x, d.y - t.y) + LEVEL_COST * level_gap
                if cost < GATE:
                    pairs.append((not d.visible, cost, i, t))
        pairs.sort(key=lambda p: (p[0], p[1]))
        matched: dict[int, Track] = {}
        used: set[int] = set()
        for _, _, i, t in pairs:
            if i not in matched and id(t) not in used:
                matched[i] = t
                used.add(id(t))
        return matched

    def _carried_matches(self, detections: list[CubeDetection], matched: dict[int, Track],
                         candidates: list[Track]) -> None:
        """Give each unmatched detection in the air the nearest unmatched track of its colour."""
        used = {id(t) for t in matched.values()}
        for i, d in enumerate(detections):
            if i in matched or d.level >= 0 or d.color is None:
                continue
            free = [t for t in candidates if t.color == d.color and id(t) not in used]
            if free:
                track = min(free, key=lambda t: math.hypot(d.x - t.x, d.y - t.y))
                matched[i] = track
                used.add(id(track))

    def _may_start(self, detection: CubeDetection) -> bool:
        """Whether an unmatched detection is evidence of a cube not known yet."""
        if detection.level < 0:
            return False   # in the air: a known cube carried (rule 4), or nothing to name
        if not detection.visible and detection.color is None and self.seeded_from_prior:
            return False
        return True

    def _moved_matches(self, detections: list[CubeDetection], matched: dict[int, Track],
                       candidates: list[Track], vacated: dict[int, bool]) -> None:
        pairs = []
        for i, d in enumerate(detections):
            if i in matched or d.color is None or not d.visible:
                continue
            for t in candidates:
                if t.color == d.color and vacated[id(t)]:
                    pairs.append((math.hypot(d.x - t.x, d.y - t.y), i, t))
        pairs.sort(key=lambda p: p[0])
        used: set[int] = set()
        for _, i, t in pairs:
            if i not in matched and id(t) not in used:
                matched[i] = t
                used.add(id(t))

    def _vacated(self, track: Track, seg: Segmentation, camera: CameraModel) -> bool:
        """Whether the camera sees the track's last place, and nothing of it there."""
        if track.in_ is not None:
            return True  # a cube in an open bin is in view from above; unseen, it is gone
        for fragment in seg.fragments:
            if (fragment.color == track.color
                    and math.hypot(fragment.x - track.x, fragment.y - track.y) < FRAGMENT_NEAR):
                return False
        top = (max(track.level, 0) + 1) * CUBE_SIZE
        plane = seg.plane
        z = plane.a * track.x + plane.b * track.y + plane.c + top
        half = CUBE_SIZE / 2
        corners = np.array([[track.x + dx, track.y + dy, z] for dx in (-half, half)
                            for dy in (-half, half)])
        pixels = camera.project(corners)
        if np.any(pixels[:, 2] <= 0):
            return False
        u0, v0 = np.floor(pixels[:, :2].min(axis=0)).astype(int)
        u1, v1 = np.ceil(pixels[:, :2].max(axis=0)).astype(int)
        heights = seg.heights
        if u0 < 0 or v0 < 0 or u1 > heights.shape[1] or v1 > heights.shape[0]:
            return False  # out of view
        window = heights[v0:v1, u0:u1]
        hidden = np.count_nonzero(window > top + OCCLUDER_ABOVE) / max(window.size, 1)
        return hidden < OCCLUDED_SHARE

    # --- bookkeeping ----------------------------------------------------------------------

    def _apply(self, track: Track, detection: CubeDetection, seq: int, bin_of) -> None:
        track.confirmed = True
        track.last_seen = seq
        bin_id = bin_of(detection.x, detection.y)
        if bin_id is not None:
            track.x, track.y, track.level, track.on, track.in_ = (
                detection.x, detection.y, 0, None, bin_id)
            track.observed, track.lifted = True, False
        elif detection.level < 0:
            # Seen but resting on nothing (in a gripper): not on the table, kept at its last pose.
            track.observed, track.lifted = False, True
        else:
            track.x, track.y, track.level, track.in_ = detection.x, detection.y, detection.level, None
            track.on = None
            track.observed, track.lifted = True, False

    def _link_stacks(self, detections: list[CubeDetection], matched: dict[int, Track]) -> None:
        """Set ``on`` from each stack's levels: level j + 1 rests on level j."""
        stacks: dict[int, dict[int, Track]] = {}
        for index, detection in enumerate(detections):
            if detection.stack >= 0 and index in matched and matched[index].in_ is None:
                stacks.setdefault(detection.stack, {})[detection.level] = matched[index]
        for levels in stacks.values():
            for level, track in levels.items():
                below = levels.get(level - 1)
                track.on = below.id if below is not None else None
        present = {t.id for t in self.tracks}
        for track in self.tracks:
            if track.on is not None and track.on not in present:
                track.on = None

    def _stack_color(self, detections: list[CubeDetection], detection: CubeDetection) -> str:
        top = detections[detection.stack]
        log.warning("the colour of the cube under %s at (%.3f, %.3f) is not visible and not "
                    "known; guessing %s", top.color, detection.x, detection.y, top.color)
        return top.color

    def _free_id(self, color: str) -> str:
        used = {t.id for t in self.tracks}
        n = 1
        while f"cube_{color}_{n}" in used:
            n += 1
        return f"cube_{color}_{n}"


def _number(track_id: str) -> int:
    """The ``n`` of ``cube_<color>_<n>`` (0 for any other id)."""
    tail = track_id.rsplit("_", 1)[-1]
    return int(tail) if tail.isdigit() else 0
