"""Scenes: the tabletop world in its JSON format (docs/scenes.md), typed and validated.

The same format describes a built-in scene, a scene file, the world perception reports and the
final world of an execution. Decoding checks types; ``Scene.__post_init__`` checks what types
cannot (unique ids, references, stacks without cycles, positions on the table), so every path that
turns bytes into a ``Scene`` — a file, a bus message — gets the same checks. A scene to set up (a
file, a built-in, one the robot loads) must also have its objects apart (``check_layout``); a world
as observed may have cubes touching.
"""

from __future__ import annotations

import math
import re
from importlib import resources
from pathlib import Path
from typing import Annotated, Literal

import msgspec
from msgspec import Meta

from common import tasks
from common.files import InputFileError, read_bytes

ID_PATTERN = "^[a-z][a-z0-9_]*$"
# An object id anywhere on the bus; decoding checks the pattern.
ObjectId = Annotated[str, Meta(min_length=1, max_length=64, pattern=ID_PATTERN)]
# An object id inside a scene: the schema states the same pattern, but ``Scene`` checks all its
# ids in one regex call rather than msgspec calling ``re`` once per id (a scene is on every
# ground request). Objects are only ever validated as part of a scene.
_SceneId = Annotated[str, Meta(min_length=1, max_length=64,
                               extra_json_schema={"pattern": ID_PATTERN})]
_ID = re.compile(ID_PATTERN.strip("^$"))
_ID_LIST = re.compile(rf"{_ID.pattern}( {_ID.pattern})*")
# A cube's colour and a scene's task are names here; which ones a scene may use is its task's
# (common/tasks.py), checked with the rest of the scene.
Color = Annotated[str, Meta(min_length=1, max_length=32, pattern="^[a-z]+$")]
Side = Literal["left", "right"]
Task = Annotated[str, Meta(min_length=1, max_length=32, pattern="^[a-z][a-z_]*$")]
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


class SceneObject(msgspec.Struct, frozen=True, kw_only=True, omit_defaults=True, gc=False):
    """A cube or a bin. A cube has exactly one of ``position``, ``on`` (a cube), ``in`` (a bin)
    or ``held_by`` (the robot's hand holding it: only in a world as it is, never in a scene to
    set up)."""

    id: _SceneId
    type: Literal["cube", "bin"]
    color: Color | None = None
    position: tuple[Coordinate, Coordinate] | None = None
    on: _SceneId | None = None
    in_: _SceneId | None = msgspec.field(default=None, name="in")
    side: Side | None = None
    lid: bool | None = None  # True: the lid is closed
    held_by: Side | None = None


class SceneEvent(msgspec.Struct, frozen=True, kw_only=True, omit_defaults=True, gc=False):
    """An environment move at a sim time: a lid, a cube added or removed, a cube put on another."""

    at: Annotated[float, Meta(ge=0.0, le=MAX_EVENT_TIME)]
    do: EventKind
    target: _SceneId
    onto: _SceneId | None = None          # place_on: the cube that ``target`` is put on
    cube: SceneObject | None = None       # add_cube: the cube that appears (its id is ``target``)


class Scene(msgspec.Struct, frozen=True, kw_only=True, omit_defaults=True):
    """A whole scene; construction and decoding both validate it."""

    # One line of printable text: it is said to users and written into spec comments.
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
        """Where a cube stands on the table (its stack's base), None for a cube in a bin or in
        the robot's hand."""
        base = self.base_of(cube_id)
        if base.in_ is not None:
            return None
        return base.position


def _fail(scene: Scene, what: str) -> None:
    raise SceneError(f"scene {scene.name!r}: {what}")


def _object_fail(scene: Scene, object_id: str, what: str) -> None:
    _fail(scene, f"object {object_id!r}: {what}")


# A scene rides on every ground request, so this is on the grounder's hot path: one pass over
# the objects with plain comparisons, and the ``_explain_*`` functions, reached only when a check
# fails, work out which rule broke and say so. The usual, valid case builds no strings.

def _validate(scene: Scene) -> None:
    if not scene.name.isprintable():
        raise SceneError(f"the scene's name {scene.name[:40]!r} must be one line of printable "
                         f"text")
    try:
        task = tasks.get(scene.task)
    except ValueError as exc:
        raise SceneError(f"scene {scene.name!r}: {exc}") from None
    colors = task.colors
    by_id: dict[str, SceneObject] = {}
    ids: list[str] = []                # every id the scene names, checked in one regex call
    bins: list[SceneObject] = []
    on: list[SceneObject] = []         # cubes resting on a cube
    in_: list[SceneObject] = []        # cubes in a bin
    hands: dict[str, str] = {}         # hand -> the cube it holds
    for obj in scene.objects:
        if obj.id in by_id:
            _fail(scene, f"duplicate object id {obj.id!r}")
        by_id[obj.id] = obj
        ids.append(obj.id)
        position = obj.position
        if position is not None and not (TABLE_X[0] <= position[0] <= TABLE_X[1]
                                         and TABLE_Y[0] <= position[1] <= TABLE_Y[1]):
            _object_fail(scene, obj.id, f"position {list(position)} is off the table "
                         f"(x in {list(TABLE_X)}, y in {list(TABLE_Y)})")  # NaN lands here too
        if obj.type == "bin":
            if (position is None or obj.side is None or obj.on is not None
                    or obj.in_ is not None or obj.color is not None or obj.held_by is not None):
                _explain_bin(scene, obj)
            bins.append(obj)
        elif (obj.color not in colors or obj.side is not None or obj.lid is not None
              or (position is None) + (obj.on is None) + (obj.in_ is None)
              + (obj.held_by is None) != 3):
            _explain_cube(scene, obj, colors)
        elif obj.held_by is not None:
            if obj.held_by in hands:
                _fail(scene, f"cubes {hands[obj.held_by]!r} and {obj.id!r} are both in the "
                             f"{obj.held_by} hand")
            hands[obj.held_by] = obj.id
        elif obj.on is not None:  # a cube has exactly one placement from here on
            on.append(obj)
            ids.append(obj.on)
        elif obj.in_ is not None:
            in_.append(obj)
            ids.append(obj.in_)
    if scene.events:
        ids += _event_ids(scene.events)
    joined = " ".join(ids)  # the count catches an id with a space of its own
    if ids and (_ID_LIST.fullmatch(joined) is None or joined.count(" ") != len(ids) - 1):
        bad = next(i for i in ids if _ID.fullmatch(i) is None)
        _fail(scene, f"object id {bad!r} must match {ID_PATTERN} "
                     "(lower-case letters, digits and '_', starting with a letter)")
    for cube in on:
        _check_reference(scene, cube, "on", cube.on, "cube", by_id)
    for cube in in_:
        _check_reference(scene, cube, "in", cube.in_, "bin", by_id)
    if on:
        _validate_stacks(scene, on, by_id)
    if task.bins:
        if len(bins) != 2 or bins[0].side == bins[1].side:
            _fail(scene, f"a {task.name} scene needs one left and one right bin, "
                         f"got {sorted(b.side for b in bins)}")
    elif bins:
        _fail(scene, f"a {task.name} scene has no bins")
    if scene.events:
        _validate_events(scene, by_id)


def _explain_bin(scene: Scene, bin_: SceneObject) -> None:
    if bin_.position is None:
        _object_fail(scene, bin_.id, "a bin needs a 'position'")
    if bin_.side is None:
        _object_fail(scene, bin_.id, "a bin needs a 'side' (left or right)")
    _object_fail(scene, bin_.id, "a bin has no 'on', 'in', 'held_by' or 'color'")


def _explain_cube(scene: Scene, cube: SceneObject, colors: tuple[str, ...]) -> None:
    if cube.color is None:
        _object_fail(scene, cube.id, "a cube needs a color")
    if cube.side is not None or cube.lid is not None:
        _object_fail(scene, cube.id, "'side' and 'lid' are for bins, not cubes")
    if cube.color not in colors:
        _object_fail(scene, cube.id, f"a {scene.task} scene has {'/'.join(colors)} cubes, "
                     f"not {cube.color}")
    placements = [k for k, v in (("position", cube.position), ("on", cube.on), ("in", cube.in_),
                                 ("held_by", cube.held_by)) if v is not None]
    _object_fail(scene, cube.id, f"a cube needs exactly one of 'position', 'on', 'in', "
                 f"'held_by', got {placements or 'none'}")


def _event_ids(events: list[SceneEvent]) -> list[str]:
    ids = []
    for event in events:
        ids.append(event.target)
        if event.onto is not None:
            ids.append(event.onto)
        if event.cube is not None:
            ids.extend(i for i in (event.cube.id, event.cube.on, event.cube.in_) if i is not None)
    return ids


def _check_reference(scene: Scene, cube: SceneObject, field: str, target: str, wanted: str,
                     by_id: dict[str, SceneObject]) -> None:
    other = by_id.get(target)
    if other is None:
        _object_fail(scene, cube.id, f"'{field}' names unknown object {target!r}")
    if other.type != wanted:
        _object_fail(scene, cube.id, f"'{field}' must name a {wanted}, {target!r} is a {other.type}")


def _validate_stacks(scene: Scene, on: list[SceneObject], by_id: dict[str, SceneObject]) -> None:
    """No two cubes rest on one, and following ``on`` from any cube reaches the table."""
    under: dict[str, str] = {}
    for cube in on:
        if cube.on in under:
            _fail(scene, f"cubes {under[cube.on]!r} and {cube.id!r} both rest on {cube.on!r}")
        under[cube.on] = cube.id
    for cube in on:
        chain, below = [cube.id], cube
        while below.on is not None:
            if below.on in chain:
                _fail(scene, f"stack cycle {' -> '.join([*chain, below.on])}")
            chain.append(below.on)
            below = by_id[below.on]


_BIN_REACH = ((BIN_SIZE[0] + CUBE_SIZE) / 2, (BIN_SIZE[1] + CUBE_SIZE) / 2)


def check_layout(scene: Scene) -> None:
    """SceneError unless the objects stand apart: table cubes at least ``MIN_CUBE_GAP`` between
    centres, and no bin overlapping a cube or another bin.

    A scene to set up (a scene file, a built-in, a scene the robot is asked to load) must pass;
    a world as observed (perception's, ``final_world``) may have cubes touching, so this is not
    part of ``Scene``'s own validation.
    """
    for cube in scene.objects:
        if cube.held_by is not None:
            _object_fail(scene, cube.id, f"in the robot's {cube.held_by} hand: a scene to set up "
                                         f"has every cube on the table, a cube or in a bin")
    table = [c for c in scene.objects if c.type == "cube" and c.position is not None]
    bins = scene.bins
    for i, a in enumerate(table):
        for b in table[i + 1:]:
            if math.dist(a.position, b.position) < MIN_CUBE_GAP:
                _fail(scene, f"cubes {a.id!r} and {b.id!r} overlap "
                             f"({math.dist(a.position, b.position):.3f} m apart)")
    reach_x, reach_y = _BIN_REACH
    for i, bin_ in enumerate(bins):
        bx, by = bin_.position
        for cube in table:
            if abs(bx - cube.position[0]) < reach_x and abs(by - cube.position[1]) < reach_y:
                _fail(scene, f"bin {bin_.id!r} and cube {cube.id!r} overlap")
        for other in bins[i + 1:]:
            if (abs(bx - other.position[0]) < BIN_SIZE[0]
                    and abs(by - other.position[1]) < BIN_SIZE[1]):
                _fail(scene, f"bin {bin_.id!r} and bin {other.id!r} overlap")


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
    """Decode and validate a scene to set up (a file's JSON), layout included; SceneError with a
    one-line reason on any problem."""
    try:
        scene = _scene_decoder.decode(data)
    except msgspec.ValidationError as exc:
        raise SceneError(f"{origin}: {exc}") from None
    except msgspec.DecodeError as exc:
        raise SceneError(f"{origin}: not valid scene JSON ({exc})") from None
    try:
        check_layout(scene)
    except SceneError as exc:
        raise SceneError(f"{origin}: {exc}") from None
    return scene


def encode_scene(scene: Scene) -> bytes:
    """The scene as JSON in its format (docs/scenes.md)."""
    return _scene_encoder.encode(scene)


def builtin_scene_names() -> list[str]:
    """Names of the 16 built-in scenes, by task (in the order the tasks are defined), then by
    name."""
    folder = resources.files("common") / _BUILTIN
    order = {t.scene_family: i for i, t in enumerate(tasks.all_tasks())}
    found = [p.name.removesuffix(".json") for p in folder.iterdir() if p.name.endswith(".json")]
    return sorted(found, key=lambda n: (order.get(n.rsplit("-", 1)[0], len(order)), n))


MAX_SCENE_FILE_BYTES = 1_000_000


def load_scene(name_or_path: str) -> Scene:
    """A built-in scene by name, or a scene file by path."""
    folder = resources.files("common") / _BUILTIN
    builtin = folder / f"{name_or_path}.json"
    if "/" not in name_or_path and builtin.is_file():
        return decode_scene(builtin.read_bytes(), origin=name_or_path)
    path = Path(name_or_path)
    if not path.exists():
        raise SceneError(f"no built-in scene or scene file {name_or_path!r} "
                         f"(built-in: {', '.join(builtin_scene_names())})")
    try:  # a regular file of at most 1 MB (not /dev/zero, a FIFO, a directory)
        data = read_bytes(path, max_bytes=MAX_SCENE_FILE_BYTES)
    except InputFileError as exc:
        raise SceneError(str(exc)) from None
    return decode_scene(data, origin=str(path))
