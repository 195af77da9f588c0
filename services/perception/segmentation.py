"""From one validated RGB-D frame to detections: the table plane, cubes and bins.

The steps, each a small function:

1. ``fit_table_plane``: the table is the dominant surface; its height is the mode of the
   deprojected heights over a sparse grid, refined by a least-squares plane through the points
   within ``PLANE_BAND`` of it.
2. ``height_map``: every pixel's height above that plane (one multiply-add per pixel with the
   camera's cached rays).
3. ``color_masks``: HSV thresholds (OpenCV) for the cube colours, ANDed with "above the table".
4. ``find_cubes``: connected components of each colour; a cube's top face is the component's
   pixels within ``TOP_BAND`` of its highest level; its size check is the top face's metric area
   against ``CUBE_SIZE**2``; its stack level comes from the top's height; the colours of cubes
   hidden under it come from their side faces where the camera sees them.
5. ``find_bins``: pixels at bin-wall height that are no cube colour, grouped into components of
   a bin's footprint; a lid is closed when the bin's inside is at lid height.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from common.scenes import BIN_SIZE, CUBE_SIZE
from services.perception.frames import FrameError
from services.perception.geometry import CameraModel

PLANE_GRID = 8            # pixels between samples of the table-plane fit
PLANE_BAND = 0.008        # m: points this close to the table height are table
PLANE_MIN_SHARE = 0.2     # the table must cover at least this share of the image
ABOVE_TABLE = 0.015       # m: a pixel this far above the plane is on an object
TOP_BAND = 0.012          # m: pixels this close below a blob's highest level are its top face
LEVEL_TOLERANCE = 0.014   # m: a top this far from a whole number of cubes is not a resting cube
MAX_LEVEL = 4             # cubes under the top of the highest stack recognised
# Top face area against CUBE_SIZE**2: below MIN_AREA a blob is a fragment (or half hidden),
# above MAX_AREA it is not one cube.
MIN_AREA_RATIO = 0.55
MAX_AREA_RATIO = 1.6
SIDE_RING_PX = 7          # pixels around a top face searched for the side faces of cubes below
MIN_SIDE_VOTES = 3        # side-face pixels needed to name a hidden cube's colour

# Bins: walls are BIN_WALL_HEIGHT (0.09 m) high, a closed lid lies at ~0.10 m, a bin floor at
# 0.01 m (services/robot/world_model.py). The band takes walls and a closed lid; the open lid
# stands higher and is mostly outside it.
BIN_BAND = (0.06, 0.13)
LID_CLOSED_ABOVE = 0.08   # m: median height of a bin's inside above which its lid is closed
LID_HIDDEN_ABOVE = 0.14   # m: above this something (an arm) is over the bin; the lid is unknown
BIN_MIN_AREA_RATIO = 0.25  # of the bin's footprint, seen at wall height (an open bin's walls)
BIN_FOOTPRINT_TOLERANCE = 0.05  # m: a bin's measured extent may differ this much from BIN_SIZE

# HSV ranges in OpenCV's scale (H 0-180, S and V 0-255). Measured on the robot's renders: red
# tops H 0, blue H 115, green H ~62, all S > 200; the table is S ~25, lids S ~15, and the brown
# bins H 14-15 (kept out of red by the hue bound, and out of every cube by the size check).
COLOR_RANGES: dict[str, list[tuple[tuple[int, int, int], tuple[int, int, int]]]] = {
    "red": [((0, 120, 40), (8, 255, 255)), ((172, 120, 40), (180, 255, 255))],
    "green": [((40, 100, 40), (85, 255, 255))],
    "blue": [((100, 120, 40), (130, 255, 255))],
}
COLORS = tuple(COLOR_RANGES)


@dataclass(frozen=True)
class TablePlane:
    """z = a x + b y + c in the base frame; ``inlier_share`` of the sampled pixels lie on it."""

    a: float
    b: float
    c: float
    inlier_share: float

@dataclass(frozen=True)
class CubeDetection:
    """A cube seen or inferred in one frame. ``level`` is the number of cubes under it;
    ``visible`` is False for a cube hidden under a stack (its colour may then be None)."""

    color: str | None
    x: float
    y: float
    level: int
    visible: bool = True
    top_height: float = 0.0
    area_ratio: float = 1.0
    stack: int = -1          # index (in the frame's cube list) of the top of its stack


@dataclass(frozen=True)
class BinDetection:
    """A bin at (x, y); ``lid_closed`` is None when something above it hides the lid."""

    x: float
    y: float
    lid_closed: bool | None
    inside_height: float


@dataclass(frozen=True)
class Fragment:
    """A blob of cube colour too small for a cube: a cube partly hidden, or noise."""

    color: str
    x: float
    y: float
    area_ratio: float


@dataclass
class Segmentation:
    """Everything one frame yields, and the maps later steps (tracking) look at."""

    plane: TablePlane
    heights: np.ndarray          # (H, W) float32, metres above the table plane
    cubes: list[CubeDetection]
    fragments: list[Fragment]
    bins: list[BinDetection]


def fit_table_plane(camera: CameraModel, depth: np.ndarray) -> TablePlane:
    """The table plane from a sparse grid of the depth image; FrameError if there is none."""
    step = PLANE_GRID
    d = depth[step // 2::step, step // 2::step].astype(np.float64)
    rays = camera.rays[:, step // 2::step, step // 2::step]
    points = (d[None] * rays).reshape(3, -1).T + camera.origin
    z = points[:, 2]
    histogram, edges = np.histogram(z, bins=np.arange(z.min(), z.max() + 2 * PLANE_BAND,
                                                      PLANE_BAND))
    peak = int(np.argmax(histogram))
    level = 0.5 * (edges[peak] + edges[peak + 1])
    inliers = points[np.abs(z - level) < PLANE_BAND]
    share = len(inliers) / len(points)
    if share < PLANE_MIN_SHARE:
        raise FrameError(f"no table plane: the largest flat level covers {share:.0%} of the "
                         f"image (needs {PLANE_MIN_SHARE:.0%})")
    design = np.column_stack([inliers[:, 0], inliers[:, 1], np.ones(len(inliers))])
    (a, b, c), *_ = np.linalg.lstsq(design, inliers[:, 2], rcond=None)
    return TablePlane(float(a), float(b), float(c), share)


def height_map(camera: CameraModel, depth: np.ndarray, plane: TablePlane) -> np.ndarray:
    """Every pixel's height above the table plane (H, W) float32."""
    rx, ry, rz = camera.rays
    ox, oy, oz = camera.origin
    coefficient = rz - np.float32(plane.a) * rx - np.float32(plane.b) * ry
    offset = np.float32(oz - plane.a * ox - plane.b * oy - plane.c)
    return depth * coefficient + offset


def color_masks(rgb: np.ndarray, above: np.ndarray) -> dict[str, np.ndarray]:
    """uint8 masks (255 = in) of each cube colour, restricted to pixels above the table."""
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    masks = {}
    for color, ranges in COLOR_RANGES.items():
        mask = cv2.inRange(hsv, ranges[0][0], ranges[0][1])
        for low, high in ranges[1:]:
            mask |= cv2.inRange(hsv, low, high)
        masks[color] = cv2.bitwise_and(mask, above)
    return masks


def _points(camera: CameraModel, depth: np.ndarray, rows: np.ndarray,
            cols: np.ndarray) -> np.ndarray:
    d = depth[rows, cols].astype(np.float64)
    return d[:, None] * camera.rays[:, rows, cols].T.astype(np.float64) + camera.origin


def find_cubes(camera: CameraModel, depth: np.ndarray, heights: np.ndarray,
               masks: dict[str, np.ndarray]) -> tuple[list[CubeDetection], list[Fragment]]:
    """Cubes (with the ones hidden under stacks) and too-small fragments of cube colour."""
    cubes: list[CubeDetection] = []
    fragments: list[Fragment] = []
    expected_area = CUBE_SIZE * CUBE_SIZE
    for color, mask in masks.items():
        count, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        for label in range(1, count):
            x0, y0, w, h, area = stats[label]
            if area < 4:
                continue
            window = labels[y0:y0 + h, x0:x0 + w] == label
            rows, cols = np.nonzero(window)
            rows, cols = rows + y0, cols + x0
            blob_heights = heights[rows, cols]
            top = float(np.percentile(blob_heights, 95))
            on_top = blob_heights > top - TOP_BAND
            top_rows, top_cols = rows[on_top], cols[on_top]
            points = _points(camera, depth, top_rows, top_cols)
            area_m2 = float(camera.pixel_area(depth[top_rows, top_cols]).sum())
            ratio = area_m2 / expected_area
            x, y = float(points[:, 0].mean()), float(points[:, 1].mean())
            if ratio < MIN_AREA_RATIO or ratio > MAX_AREA_RATIO:
                fragments.append(Fragment(color, x, y, ratio))
                continue
            level = round(top / CUBE_SIZE) - 1
            if level < 0 or level > MAX_LEVEL or abs(top - (level + 1) * CUBE_SIZE) > LEVEL_TOLERANCE:
                # Not resting on the table or a stack (held, falling, or in a bin); the world
                # step decides what it is from where it is.
                level = -1
            stack = len(cubes) if level > 0 else -1
            cubes.append(CubeDetection(color, x, y, level, True, top, ratio, stack))
            if level > 0:
                cubes += _hidden_members(heights, masks, (top_rows, top_cols), x, y, level, stack)
    return cubes, fragments


def _hidden_members(heights: np.ndarray, masks: dict[str, np.ndarray],
                    top_pixels: tuple[np.ndarray, np.ndarray], x: float, y: float,
                    level: int, stack: int) -> list[CubeDetection]:
    """The cubes under a stack's top, coloured from the side faces the camera sees."""
    rows, cols = top_pixels
    r0, r1 = max(rows.min() - SIDE_RING_PX, 0), min(rows.max() + SIDE_RING_PX + 1, heights.shape[0])
    c0, c1 = max(cols.min() - SIDE_RING_PX, 0), min(cols.max() + SIDE_RING_PX + 1, heights.shape[1])
    ring_heights = heights[r0:r1, c0:c1]
    votes = np.zeros((level, len(COLORS)), dtype=np.int64)
    for j in range(level):
        band = (ring_heights > j * CUBE_SIZE + 0.004) & (ring_heights < (j + 1) * CUBE_SIZE - 0.004)
        for k, color in enumerate(COLORS):
            votes[j, k] = np.count_nonzero(band & (masks[color][r0:r1, c0:c1] > 0))
    members = []
    for j in range(level):
        best = int(np.argmax(votes[j]))
        color = COLORS[best] if votes[j, best] >= MIN_SIDE_VOTES else None
        members.append(CubeDetection(color, x, y, j, visible=False,
                                     top_height=(j + 1) * CUBE_SIZE, stack=stack))
    return members


def find_bins(camera: CameraModel, depth: np.ndarray, heights: np.ndarray, plane: TablePlane,
              cube_pixels: np.ndarray) -> list[BinDetection]:
    """Bins from the pixels at wall height that are no cube colour; lids from their inside."""
    band = ((heights > BIN_BAND[0]) & (heights < BIN_BAND[1])).astype(np.uint8)
    band[cube_pixels > 0] = 0
    count, labels, stats, _ = cv2.connectedComponentsWithStats(band, connectivity=8)
    footprint = BIN_SIZE[0] * BIN_SIZE[1]
    bins = []
    for label in range(1, count):
        x0, y0, w, h, area = stats[label]
        if area < 50:
            continue
        rows, cols = np.nonzero(labels[y0:y0 + h, x0:x0 + w] == label)
        points = _points(camera, depth, rows + y0, cols + x0)
        area_m2 = float(camera.pixel_area(depth[rows + y0, cols + x0]).sum())
        if area_m2 < BIN_MIN_AREA_RATIO * footprint:
            continue
        # Robust extent: the lid's hinge strip and stray pixels fall outside the percentiles.
        lo = np.percentile(points[:, :2], 1, axis=0)
        hi = np.percentile(points[:, :2], 99, axis=0)
        extent = hi - lo
        if (abs(extent[0] - BIN_SIZE[0]) > BIN_FOOTPRINT_TOLERANCE
                or abs(extent[1] - BIN_SIZE[1]) > BIN_FOOTPRINT_TOLERANCE):
            continue
        cx, cy = (lo + hi) / 2
        bins.append(detect_lid(camera, heights, plane, float(cx), float(cy)))
    return bins


def bin_inside_height(camera: CameraModel, heights: np.ndarray, plane: TablePlane,
                      x: float, y: float) -> float:
    """Median height over the middle of a bin's inside (metres above the table)."""
    half_x, half_y = BIN_SIZE[0] * 0.3, BIN_SIZE[1] * 0.3
    corners = np.array([[x - half_x, y - half_y], [x + half_x, y + half_y],
                        [x - half_x, y + half_y], [x + half_x, y - half_y]])
    z = plane.a * corners[:, 0] + plane.b * corners[:, 1] + plane.c
    pixels = camera.project(np.column_stack([corners, z]))
    u0, v0 = np.floor(pixels[:, :2].min(axis=0)).astype(int)
    u1, v1 = np.ceil(pixels[:, :2].max(axis=0)).astype(int)
    u0, v0 = max(u0, 0), max(v0, 0)
    u1, v1 = min(u1, heights.shape[1]), min(v1, heights.shape[0])
    if u1 <= u0 or v1 <= v0:
        return float("nan")
    return float(np.median(heights[v0:v1, u0:u1]))


def detect_lid(camera: CameraModel, heights: np.ndarray, plane: TablePlane,
               x: float, y: float) -> BinDetection:
    """The bin at (x, y) with its lid closed or open, from the height of its inside."""
    inside = bin_inside_height(camera, heights, plane, x, y)
    closed = None if not inside <= LID_HIDDEN_ABOVE else bool(inside > LID_CLOSED_ABOVE)
    return BinDetection(x, y, lid_closed=closed, inside_height=inside)


def segment(camera: CameraModel, rgb: np.ndarray, depth: np.ndarray, *,
            search_bins: bool = True) -> Segmentation:
    """All detections of one validated frame (bins only when ``search_bins``)."""
    plane = fit_table_plane(camera, depth)
    heights = height_map(camera, depth, plane)
    above = ((heights > ABOVE_TABLE).view(np.uint8) * 255).astype(np.uint8)
    masks = color_masks(rgb, above)
    cubes, fragments = find_cubes(camera, depth, heights, masks)
    bins = []
    if search_bins:
        any_cube = masks["red"] | masks["green"] | masks["blue"]
        bins = find_bins(camera, depth, heights, plane, any_cube)
    return Segmentation(plane, heights, cubes, fragments, bins)
