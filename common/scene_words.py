"""A scene (or a world as it is) in a few words: what the robot says it sees when a chat opens
("I see a red cube on my left, two blue cubes, and two open bins.") and the one-line summary
``specrepair scenes`` lists. Left and right are the robot's own, as everywhere."""

from __future__ import annotations

from collections import Counter

from common.scenes import Scene, SceneObject

NUMBERS = ("no", "a", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten")
SIDE_Y_M = 0.1  # a cube this far from the middle (y, metres) is on the robot's left or right


def count(n: int, noun: str) -> str:
    """"a red cube", "two blue cubes", "an open bin"."""
    number = NUMBERS[n] if n < len(NUMBERS) else str(n)
    if n == 1 and noun[:1] in "aeiou":
        number = "an"
    return f"{number} {noun}{'' if n == 1 else 's'}"


def listing(parts: list[str]) -> str:
    """"a", "a and b", "a, b, and c"."""
    if len(parts) <= 2:
        return " and ".join(parts)
    return ", ".join(parts[:-1]) + ", and " + parts[-1]


def _cube_name(world: Scene, cube_id: str) -> str:
    colors = Counter(c.color for c in world.cubes)
    color = world.get(cube_id).color
    return f"the {color} cube" if colors[color] == 1 else f"a {color} cube"


def where(world: Scene, obj: SceneObject, me: str = "my") -> str:
    """Where a cube is: "on my left", "in front of me", "on the blue cube", "in the left bin",
    "in my right hand" (``me`` "the": "on the left", "in the middle")."""
    if obj.on is not None:
        return f"on {_cube_name(world, obj.on)}"
    if obj.in_ is not None:
        side = world.get(obj.in_).side
        return f"in the {side} bin" if side else "in a bin"
    if obj.held_by is not None:
        return f"in {'my' if me == 'my' else 'the robot' + chr(39) + 's'} {obj.held_by} hand"
    y = obj.position[1] if obj.position is not None else 0.0
    if abs(y) < SIDE_Y_M:
        return "in front of me" if me == "my" else "in the middle"
    return f"on {me} {'left' if y > 0 else 'right'}"


def _cubes(world: Scene, me: str) -> list[str]:
    parts = []
    colors = list(dict.fromkeys(c.color for c in world.cubes))
    for color in colors:
        cubes = [c for c in world.cubes if c.color == color]
        if len(cubes) == 1:
            parts.append(f"a {color} cube {where(world, cubes[0], me)}")
            continue
        places = {where(world, c, me) for c in cubes if c.in_ is not None or c.held_by}
        same_bin = len(places) == 1 and all(c.in_ is not None for c in cubes)
        parts.append(count(len(cubes), f"{color} cube")
                     + (f" {places.pop()}" if same_bin else ""))
    return parts


def _bins(world: Scene, me: str) -> list[str]:
    bins = world.bins
    states = {b.lid for b in bins}
    if len(bins) > 1 and len(states) == 1:
        return [count(len(bins), "closed bin" if states.pop() else "open bin")]
    return [f"{count(1, 'closed bin' if b.lid else 'open bin')} on {me} {b.side}" for b in bins]


def things(world: Scene, me: str = "my") -> str:
    """The cubes, then the bins: "a red cube on my left, two blue cubes, and two open bins"."""
    parts = _cubes(world, me) + _bins(world, me)
    return listing(parts) if parts else "nothing on the table"


def seen(world: Scene) -> str:
    """What the robot says it sees."""
    return f"I see {things(world)}."


def _event(world: Scene, event) -> str:
    def name(object_id: str) -> str:
        found = [o for o in world.objects if o.id == object_id]
        return _cube_name(world, object_id) if found and found[0].type == "cube" else "a cube"
    if event.do in ("open_lid", "close_lid"):
        found = [o for o in world.objects if o.id == event.target]
        side = found[0].side if found else event.target
        return f"the {side} lid {'opens' if event.do == 'open_lid' else 'closes'} at {event.at:g} s"
    if event.do == "add_cube":
        color = event.cube.color if event.cube is not None else ""
        return f"a {color} cube comes at {event.at:g} s".replace("a  ", "a ")
    if event.do == "remove_cube":
        return f"{name(event.target)} is taken away at {event.at:g} s"
    return f"{name(event.target)} is put on {name(event.onto or '')} at {event.at:g} s"


def summary(scene: Scene) -> str:
    """One line for a list of scenes: its task, its things and its events."""
    line = f"{scene.task}: {things(scene, me='the')}"
    if scene.events:
        line += "; " + ", ".join(_event(scene, e) for e in scene.events)
    return line
