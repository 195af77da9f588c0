"""The symbol space of a world, and the geometry its spatial relations are computed from.

A symbol is a small tuple, the same in the model, the corpus and the features:

- ``("type", t)``            ObjectType, t in cube, bin, gripper
- ``("color", c)``           ObjectColor, c a colour of a task (``common.tasks``)
- ``("rel", r)``             SpatialRelation (``common.grounding.SpatialRelation``)
- ``("obj", id)``            Object(id, type, color) of the world; the hands are objects too
- ``("region", r, id)``      Region: a preposition r (into, on, with, from, at) tied to an object
- ``("action", a)``          Action type, a in pickup, drop, stack
- ``("scope", a, id)``       Scope: an action on an object (the cube picked, the bin dropped
                             into, the cube stacked onto)

Relations are computed from object positions in the robot's frame (x forward, y to the robot's
left): ``left`` holds of a thing left of the midline (``y > 0``; a bin by its side), ``center``
of the middle cube of a row of three or more, else of one on the midline, ``leftmost``
of the one with the largest ``y`` among the things it is compared with, ``innermost`` and
``closest_to_middle`` of the one nearest the midline (smallest ``|y|``), ``outermost`` the
farthest from it, ``front`` / ``back`` the nearest / farthest from the robot (``x``), ``top`` a
cube resting on another with nothing on it, ``bottom`` a cube with something on it resting on the
table, ``above`` a cube resting on another.
"""

from __future__ import annotations

from common import tasks
from common.scenes import Scene, SceneObject

Symbol = tuple

TYPES = ("cube", "bin", "gripper")
RELATIONS = ("left", "right", "center", "above", "leftmost", "rightmost", "innermost",
             "outermost", "closest_to_middle", "top", "bottom", "front", "back")
REGIONS = ("into", "on", "with", "from", "at")
ACTIONS = ("pickup", "drop", "stack")
GRIPPERS = ("gripper_left", "gripper_right")
KINDS = ("type", "color", "rel", "obj", "region", "action", "scope")

# A cube counts as left or right of the midline beyond this distance (metres); nearer, it is
# in the center. Half a cube's width plus a little: the scenes put a "middle" cube at |y| <= 0.05.
CENTER_BAND = 0.06


class World:
    """A scene seen by the grounder: objects by id with the attributes features read."""

    def __init__(self, scene: Scene):
        self.scene = scene
        self.task = scene.task
        self.objects: dict[str, SceneObject] = {o.id: o for o in scene.objects}
        self.ids = [o.id for o in scene.objects] + list(GRIPPERS)
        self._position: dict[str, tuple[float, float] | None] = {}
        for obj in scene.objects:
            if obj.type == "bin":
                self._position[obj.id] = obj.position
            else:
                self._position[obj.id] = scene.table_position(obj.id)
        self._position["gripper_left"] = (0.3, 0.3)
        self._position["gripper_right"] = (0.3, -0.3)
        self.cubes = [o.id for o in scene.cubes]
        self.bins = [o.id for o in scene.bins]

    def type_of(self, object_id: str) -> str:
        if object_id in GRIPPERS:
            return "gripper"
        return self.objects[object_id].type

    def color_of(self, object_id: str) -> str | None:
        obj = self.objects.get(object_id)
        return obj.color if obj is not None else None

    def side_of(self, object_id: str) -> str | None:
        """The robot's side an object is on: a bin's or hand's own side, a cube's by its y."""
        if object_id in GRIPPERS:
            return object_id.split("_")[1]
        obj = self.objects[object_id]
        if obj.type == "bin":
            return obj.side
        position = self._position[object_id]
        if position is None:
            return None
        if position[1] > CENTER_BAND:
            return "left"
        if position[1] < -CENTER_BAND:
            return "right"
        return "center"

    def position(self, object_id: str) -> tuple[float, float] | None:
        return self._position.get(object_id)

    def of_type(self, object_type: str) -> list[str]:
        return [i for i in self.ids if self.type_of(i) == object_type]

    def rests_on(self, object_id: str) -> str | None:
        obj = self.objects.get(object_id)
        return obj.on if obj is not None else None

    def has_on_top(self, object_id: str) -> bool:
        return object_id in self.objects and self.scene.resting_on(object_id) is not None


def holds(world: World, relation: str, object_id: str, pool: list[str]) -> bool:
    """Whether ``relation`` holds of ``object_id`` compared with the objects in ``pool``.

    Absolute relations (left, right, center, above, top, bottom) need no pool; superlatives pick
    the extreme of the pool (which should contain ``object_id``).
    """
    if relation == "center":
        rows = world.__dict__.setdefault("_row_cache", {})
        if tuple(pool) not in rows:
            rows[tuple(pool)] = middle_of_row(world, pool)
        row = rows[tuple(pool)]
        return object_id == row if row is not None else world.side_of(object_id) == "center"
    if relation in ("left", "right"):
        return world.side_of(object_id) == relation
    if relation == "above":
        return world.rests_on(object_id) is not None
    if relation == "top":
        return (world.type_of(object_id) == "cube" and world.rests_on(object_id) is not None
                and not world.has_on_top(object_id))
    if relation == "bottom":
        return world.has_on_top(object_id) and world.rests_on(object_id) is None
    if relation not in _SUPERLATIVE:
        return False
    placed = [i for i in pool if world.position(i) is not None]
    if object_id not in placed or len(placed) < 2:
        return False
    cache = world.__dict__.setdefault("_extremes_cache", {})
    key = (relation, tuple(placed))
    if key not in cache:
        cache[key] = extremes(world, relation, placed)
    return cache[key] == [object_id]


def extremes(world: World, relation: str, pool: list[str]) -> list[str]:
    """The objects of ``pool`` a superlative picks, all of them when several tie ("the nearest"
    of a row at one distance); [] for a relation that is no superlative."""
    key = _SUPERLATIVE.get(relation)
    placed = [i for i in pool if world.position(i) is not None]
    if key is None or not placed:
        return []
    values = {i: key(world.position(i)) for i in placed}
    best = min(values.values())
    return [i for i in placed if abs(values[i] - best) < 1e-6]


# Cubes this close to one line (metres, across it) are a row, whose middle one is "the middle".
ROW_WIDTH = 0.05


def middle_of_row(world: World, pool: list[str]) -> str | None:
    """The middle cube of ``pool`` when its cubes stand in one row, odd in number and three or
    more ("the middle blue cube" of three in a line); otherwise None."""
    placed = [i for i in pool if world.position(i) is not None and world.type_of(i) == "cube"]
    if len(placed) < 3 or len(placed) % 2 == 0:
        return None
    points = [world.position(i) for i in placed]
    spread = [max(p[a] for p in points) - min(p[a] for p in points) for a in (0, 1)]
    along = 0 if spread[0] >= spread[1] else 1
    if spread[1 - along] > ROW_WIDTH:
        return None
    ranked = sorted(placed, key=lambda i: world.position(i)[along])
    middle = ranked[len(ranked) // 2]
    value = world.position(middle)[along]
    if any(abs(world.position(i)[along] - value) < 1e-6 for i in ranked if i != middle):
        return None
    return middle


_SUPERLATIVE = {
    "leftmost": lambda p: -p[1],
    "rightmost": lambda p: p[1],
    "innermost": lambda p: abs(p[1]),
    "closest_to_middle": lambda p: abs(p[1]),
    "outermost": lambda p: -abs(p[1]),
    "front": lambda p: p[0],
    "back": lambda p: -p[0],
}


def object_symbol_space(world: World) -> list[Symbol]:
    return [("obj", i) for i in world.ids]


def property_symbol_space() -> list[Symbol]:
    return ([("type", t) for t in TYPES] + [("color", c) for c in tasks.all_colors()]
            + [("rel", r) for r in RELATIONS])


def task_actions(world: World) -> tuple[str, ...]:
    """The actions of the world's task (``common.tasks``): the symbol space of a world offers
    only its task's, so the model cannot choose another."""
    return tasks.get(world.task).actions


def symbol_space(world: World) -> list[Symbol]:
    """Every symbol the model can express in this world (actions: only its task's)."""
    actions = task_actions(world)
    return (property_symbol_space() + object_symbol_space(world)
            + [("region", r, i) for r in REGIONS for i in world.ids]
            + [("action", a) for a in actions]
            + [("scope", a, i) for a in actions for i in world.ids])


def signature(world: World, symbol: Symbol) -> tuple:
    """What a symbol is without its object's identity: the unit the learned constraints use."""
    kind = symbol[0]
    if kind == "obj":
        return ("obj", world.type_of(symbol[1]))
    if kind in ("region", "scope"):
        return (kind, symbol[1], world.type_of(symbol[2]))
    return symbol
