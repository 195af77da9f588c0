"""Scenes: the tabletop world in DESIGN.md's JSON format, typed and validated.

The same format describes a built-in scene, a scene file, the world perception reports and the
final world of an execution. Decoding checks types; ``Scene.__post_init__`` checks what types
cannot (unique ids, references, stacks without cycles, positions on the table, objects apart), so
every path that turns bytes into a ``Scene`` — a file, a bus message — gets the same checks.
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path
from typing import Annotated, Literal

import msgspec
from msgspec import Meta

ObjectId = Annotated[str, Meta(min_length=1, max_length=64, pattern=r"^[a-z][a-z0-9_]*$")]
Color = Literal["red", "green", "blue"]
Side = Literal["left", "right"]
Task = Literal["sorting", "stacking"]
EventKind = Literal["open_lid", "close_lid", "add_cube", "remove_cube", "place_on"]
Coordinate = Annotated[float, Meta(ge=-10.0, le=10.0)]

# The table top in the robot's base frame (metres): x forward, y to the robot's left. The area is
# what both of Baxter's arms reach comfortably at table height (reach ~1.04 m from the shoulder,
# Rethink's published workspace), with the bins at the sides.
TABLE_X = (0.30, 1.00)
TABLE_Y = (-0.80, 0.80)
CUBE_SIZE = 0.045          # edge length, metres (the paper's tabletop cubes)
BIN_SIZE = (0.24, 0.24)    # bin footprint x, y, metres
MIN_CUBE_GAP = 0.055       # centre distance below which two table cubes would touch
MAX_OBJECTS = 32
MAX_EVENTS = 64
MAX_EVENT_TIME = 3_600.0


class SceneError(ValueError):
    """A scene that breaks a rule of the format; the message names the scene and the object."""


class SceneObject(msgspec.Struct, frozen=True, kw_only=True, omit_defaults=True):
    """A cube or a bin. A cube has exactly one of ``position``, ``on`` (a cube) or ``in`` (a bin)."""

    id: ObjectId
    type: Literal["cube", "bin"]
    color: Color | None = None
    position: tuple[Coordinate, Coordinate] | None = None
    on: ObjectId | None = None
    in_: ObjectId | None = msgspec.field(default=None, name="in")
    side: Side | None = None
    lid: bool | None = None  # True: the lid is closed


class SceneEvent(msgspec.Struct, frozen=True, kw_only=True, omit_defaults=True):
    """An environment move at a sim time: a lid, a cube added or removed, a cube put on another."""

    at: Annotated[float, Meta(ge=0.0, le=MAX_EVENT_TIME)]
    do: EventKind
    target: ObjectId
    onto: ObjectId | None = None          # place_on: the cube that ``target`` is put on
    cube: SceneObject | None = None       # add_cube: the cube that appears (its id is ``target``)


class Scene(msgspec.Struct, frozen=True, kw_only=True, omit_defaults=True):
    """A whole scene; construction and decoding both validate it."""

    name: Annotated[str, Meta(min_length=1, max_length=128)]
    task: Task
    objects: Annotated[list[SceneObject], Meta(max_length=MAX_OBJECTS)]
    events: Annotated[list[SceneEvent], Meta(max_length=MAX_EVENTS)] = []

    def __post_init__(self) -> None:
        _validate(self)

    def get(self, object_id: str) -> SceneObject:
        """The object with this id; SceneError if there is none."""
        for obj in self.objects:
            if obj.id == object_id:
                return obj
        raise SceneError(f"scene {self.name!r}: no object {object_id!r}")

    @property
    def cubes(self) -> list[SceneObject]:
        return [o for o in self.objects if o.type == "cube"]

    @property
    def bins(self) -> list[SceneObject]:
        return [o for o in self.objects if o.type == "bin"]

    def bin_on_side(self, side: str) -> SceneObject | None:
        """The bin on the robot's ``side``, or None."""
        return next((b for b in self.bins if b.side == side), None)

    def resting_on(self, cube_id: str) -> SceneObject | None:
        """The cube that rests directly on ``cube_id``, or None."""
        return next((c for c in self.cubes if c.on == cube_id), None)

    def base_of(self, cube_id: str) -> SceneObject:
        """The cube at the bottom of the stack that ``cube_id`` is part of."""
        cube = self.get(cube_id)
        while cube.on is not None:
            cube = self.get(cube.on)
        return cube

    def stack_height(self, cube_id: str) -> int:
        """How many cubes are under ``cube_id`` (0 for a cube on the table)."""
        height, cube = 0, self.get(cube_id)
        while cube.on is not None:
            cube, height = self.get(cube.on), height + 1
        return height

    def table_position(self, cube_id: str) -> tuple[float, float] | None:
        """Where a cube stands on the table (its stack's base), None for a cube in a bin."""
        base = self.base_of(cube_id)
        if base.in_ is not None:
            return None
        return base.position


def _fail(scene: Scene, what: str) -> None:
    raise SceneError(f"scene {scene.name!r}: {what}")


def _object_fail(scene: Scene, object_id: str, what: str) -> None:
    _fail(scene, f"object {object_id!r}: {what}")


def _validate(scene: Scene) -> None:
    ids = [o.id for o in scene.objects]
    seen: set[str] = set()
    for object_id in ids:
        if object_id in seen:
            _fail(scene, f"duplicate object id {object_id!r}")
        seen.add(object_id)
    by_id = {o.id: o for o in scene.objects}
    for obj in scene.objects:
        _validate_object(scene, obj, by_id)
    _validate_stacks(scene, by_id)
    _validate_layout(scene)
    _validate_task(scene)
    _validate_events(scene, by_id)


def _validate_object(scene: Scene, obj: SceneObject, by_id: dict[str, SceneObject]) -> None:
    if obj.type == "cube":
        if obj.color is None:
            _object_fail(scene, obj.id, "a cube needs a color")
        if obj.side is not None or obj.lid is not None:
            _object_fail(scene, obj.id, "'side' and 'lid' are for bins, not cubes")
        if (obj.position is not None) + (obj.on is not None) + (obj.in_ is not None) != 1:
            placements = [k for k, v in (("position", obj.position), ("on", obj.on),
                                         ("in", obj.in_)) if v is not None]
            _object_fail(scene, obj.id, f"a cube needs exactly one of 'position', 'on', 'in', "
                         f"got {placements or 'none'}")
        for field, target, wanted in (("on", obj.on, "cube"), ("in", obj.in_, "bin")):
            if target is None:
                continue
            other = by_id.get(target)
            if other is None:
                _object_fail(scene, obj.id, f"'{field}' names unknown object {target!r}")
            if other.type != wanted:
                _object_fail(scene, obj.id,
                             f"'{field}' must name a {wanted}, {target!r} is a {other.type}")
    else:
        if obj.position is None:
            _object_fail(scene, obj.id, "a bin needs a 'position'")
        if obj.side is None:
            _object_fail(scene, obj.id, "a bin needs a 'side' (left or right)")
        if obj.on is not None or obj.in_ is not None or obj.color is not None:
            _object_fail(scene, obj.id, "a bin has no 'on', 'in' or 'color'")
    if obj.position is not None:
        x, y = obj.position
        if not (math.isfinite(x) and math.isfinite(y)
                and TABLE_X[0] <= x <= TABLE_X[1] and TABLE_Y[0] <= y <= TABLE_Y[1]):
            _object_fail(scene, obj.id, f"position {list(obj.position)} is off the table "
                         f"(x in {list(TABLE_X)}, y in {list(TABLE_Y)})")


def _validate_stacks(scene: Scene, by_id: dict[str, SceneObject]) -> None:
    under: dict[str, str] = {}
    for obj in scene.objects:
        if obj.on is not None:
            if obj.on in under:
                _fail(scene, f"cubes {under[obj.on]!r} and {obj.id!r} both rest on {obj.on!r}")
            under[obj.on] = obj.id
    for obj in scene.objects:
        chain, cube = [obj.id], obj
        while cube.on is not None:
            if cube.on in chain:
                _fail(scene, f"stack cycle {' -> '.join([*chain, cube.on])}")
            chain.append(cube.on)
            cube = by_id[cube.on]


def _validate_layout(scene: Scene) -> None:
    placed = [(o, o.position[0], o.position[1]) for o in scene.objects if o.position is not None]
    min_gap_sq = MIN_CUBE_GAP * MIN_CUBE_GAP
    for i, (a, ax, ay) in enumerate(placed):
        for b, bx, by in placed[i + 1:]:
            dx, dy = abs(ax - bx), abs(ay - by)
            if a.type == "cube" and b.type == "cube":
                if dx * dx + dy * dy < min_gap_sq:
                    _fail(scene, f"cubes {a.id!r} and {b.id!r} overlap "
                                 f"({math.hypot(dx, dy):.3f} m apart)")
            else:
                other_x, other_y = (BIN_SIZE if a.type == b.type else (CUBE_SIZE, CUBE_SIZE))
                if dx < (BIN_SIZE[0] + other_x) / 2 and dy < (BIN_SIZE[1] + other_y) / 2:
                    _fail(scene, f"{a.type} {a.id!r} and {b.type} {b.id!r} overlap")


def _validate_task(scene: Scene) -> None:
    colors = {"sorting": ("red", "blue"), "stacking": ("red", "green", "blue")}[scene.task]
    for cube in scene.cubes:
        if cube.color not in colors:
            _fail(scene, f"object {cube.id!r}: a {scene.task} scene has {'/'.join(colors)} "
                         f"cubes, not {cube.color}")
    if scene.task == "sorting":
        sides = sorted(b.side for b in scene.bins)
        if sides != ["left", "right"]:
            _fail(scene, f"a sorting scene needs one left and one right bin, got {sides}")
    elif scene.bins:
        _fail(scene, "a stacking scene has no bins")


def _validate_events(scene: Scene, by_id: dict[str, SceneObject]) -> None:
    added: set[str] = set()
    for event in scene.events:
        where = f"event {event.do} at {event.at}s"
        if event.do in ("open_lid", "close_lid"):
            if by_id.get(event.target) is None or by_id[event.target].type != "bin":
                _fail(scene, f"{where}: target {event.target!r} is not a bin of this scene")
        elif event.do == "add_cube":
            cube = event.cube
            if cube is None or cube.id != event.target or cube.type != "cube":
                _fail(scene, f"{where}: needs 'cube', a cube whose id is the target")
            if event.target in by_id or event.target in added:
                _fail(scene, f"{where}: object {event.target!r} already exists")
            if cube.position is None:
                _fail(scene, f"{where}: the added cube needs a 'position'")
            added.add(event.target)
        else:
            if event.target not in by_id and event.target not in added:
                _fail(scene, f"{where}: target {event.target!r} is not an object of this scene")
            if event.do == "place_on":
                if event.onto is None or (event.onto not in by_id and event.onto not in added):
                    _fail(scene, f"{where}: 'onto' must name a cube of this scene")
                if event.onto == event.target:
                    _fail(scene, f"{where}: a cube cannot be put on itself")


_scene_decoder = msgspec.json.Decoder(Scene)
_scene_encoder = msgspec.json.Encoder()
_BUILTIN = "scene_files"


def decode_scene(data: bytes | str, *, origin: str = "scene") -> Scene:
    """Decode and validate scene JSON; SceneError with a one-line reason on any problem."""
    try:
        return _scene_decoder.decode(data)
    except msgspec.ValidationError as exc:
        raise SceneError(f"{origin}: {exc}") from None
    except msgspec.DecodeError as exc:
        raise SceneError(f"{origin}: not valid scene JSON ({exc})") from None


def encode_scene(scene: Scene) -> bytes:
    """The scene as JSON in DESIGN.md's format."""
    return _scene_encoder.encode(scene)


def builtin_scene_names() -> list[str]:
    """Names of the 16 built-in scenes, sorting first."""
    folder = resources.files("common") / _BUILTIN
    return sorted(p.name.removesuffix(".json") for p in folder.iterdir()
                  if p.name.endswith(".json"))


def load_scene(name_or_path: str) -> Scene:
    """A built-in scene by name, or a scene file by path."""
    folder = resources.files("common") / _BUILTIN
    builtin = folder / f"{name_or_path}.json"
    if "/" not in name_or_path and builtin.is_file():
        return decode_scene(builtin.read_bytes(), origin=name_or_path)
    path = Path(name_or_path)
    if not path.is_file():
        raise SceneError(f"no built-in scene or scene file {name_or_path!r} "
                         f"(built-in: {', '.join(builtin_scene_names())})")
    if path.stat().st_size > 1_000_000:
        raise SceneError(f"{name_or_path}: scene file larger than 1 MB")
    return decode_scene(path.read_bytes(), origin=str(path))
