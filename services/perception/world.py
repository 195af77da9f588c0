"""The perceived world in the scene format, from the tracks and the bins of one frame.

Cubes: ``in`` a bin when seen inside one (or kept there under a closed lid), ``on`` the cube
below when a stack's levels say so, otherwise ``position`` on the table. Bins keep their ids and
sides; their lids come from the frame.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

from common.scenes import (BIN_SIZE, MIN_CUBE_GAP, TABLE_X, TABLE_Y, Scene, SceneError,
                           SceneObject)
from services.perception.segmentation import BinDetection
from services.perception.tracking import Track

log = logging.getLogger(__name__)

BIN_WALL = 0.01    # the bins' wall thickness (services/robot/world_model.py)
BIN_MATCH = 0.10   # m: a detected bin this near a known one is that bin


@dataclass(frozen=True)
class KnownBin:
    """A bin whose place is known before any frame (the paper: "the location of bins are
    pre-determined")."""

    id: str
    side: str
    x: float
    y: float


class WorldError(ValueError):
    """The perceived world does not fit the scene format; the message says why."""


def known_bins(scene: Scene | None) -> list[KnownBin]:
    """The bins of a scene as known bins (none without a scene)."""
    if scene is None:
        return []
    return [KnownBin(b.id, b.side, *b.position) for b in scene.bins]


def bins_from_detections(detected: list[BinDetection]) -> list[KnownBin]:
    """Bins found in a frame, named by side as the scenes do: ``bin_left`` has y > 0."""
    bins = []
    for detection in sorted(detected, key=lambda b: -b.y):
        side = "left" if detection.y > 0 else "right"
        if any(b.side == side for b in bins):
            log.warning("a second bin on the %s at (%.2f, %.2f) is ignored", side, detection.x,
                        detection.y)
            continue
        bins.append(KnownBin(f"bin_{side}", side, round(detection.x, 3), round(detection.y, 3)))
    return bins


def bin_containing(bins: list[KnownBin], x: float, y: float) -> str | None:
    """The bin whose inside covers (x, y), or None."""
    for b in bins:
        if abs(x - b.x) < BIN_SIZE[0] / 2 - BIN_WALL and abs(y - b.y) < BIN_SIZE[1] / 2 - BIN_WALL:
            return b.id
    return None


def _on_table(x: float, y: float) -> bool:
    return TABLE_X[0] <= x <= TABLE_X[1] and TABLE_Y[0] <= y <= TABLE_Y[1]


def cube_objects(tracks: list[Track]) -> list[SceneObject]:
    """Scene objects of the tracks that the format can place (on the table, on a cube, in a bin)."""
    placeable: dict[str, Track] = {}
    for track in tracks:
        if track.in_ is not None or track.on is not None or _on_table(track.x, track.y):
            placeable[track.id] = track
        else:
            log.debug("cube %s at (%.3f, %.3f) is off the table area", track.id, track.x, track.y)
    objects = []
    for track in placeable.values():
        if track.in_ is not None:
            objects.append(SceneObject(id=track.id, type="cube", color=track.color, in_=track.in_))
        elif track.on is not None and track.on in placeable:
            objects.append(SceneObject(id=track.id, type="cube", color=track.color, on=track.on))
        elif _on_table(track.x, track.y):
            objects.append(SceneObject(id=track.id, type="cube", color=track.color,
                                       position=(round(track.x, 4), round(track.y, 4))))
    return objects


def bin_objects(bins: list[KnownBin], lids: dict[str, bool]) -> list[SceneObject]:
    return [SceneObject(id=b.id, type="bin", side=b.side, position=(b.x, b.y),
                        lid=lids.get(b.id, False)) for b in bins]


def without_stale(tracks: list[Track]) -> list[Track]:
    """The tracks less the unobserved ones on the table where an observed cube stands now: a
    cube seen where one was last seen is that place's cube, not a second one."""
    seen = [(t.x, t.y) for t in tracks if t.observed and t.in_ is None and t.on is None]
    return [t for t in tracks
            if t.observed or t.in_ is not None or t.on is not None
            or all(math.dist((t.x, t.y), place) >= MIN_CUBE_GAP for place in seen)]


def build_world(name: str, task: str, tracks: list[Track], bins: list[KnownBin],
                lids: dict[str, bool]) -> Scene:
    """The world as a validated Scene. Kept (unobserved) cubes are left out where an observed
    cube stands now, or when they make the world invalid; WorldError if it is still invalid."""
    bin_list = bin_objects(bins, lids)
    tracks = without_stale(tracks)
    try:
        return Scene(name=name, task=task, objects=cube_objects(tracks) + bin_list)
    except SceneError as first:
        seen = [t for t in tracks if t.observed or t.in_ is not None]
        try:
            world = Scene(name=name, task=task, objects=cube_objects(seen) + bin_list)
        except SceneError as exc:
            raise WorldError(f"perceived world does not fit the scene format: {exc}") from None
        log.info("left unobserved cubes out of the world: %s", first)
        return world
