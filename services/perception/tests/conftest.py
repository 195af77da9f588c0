"""Shared fixtures: scenes rendered once per test session (rendering is the slow part)."""

from __future__ import annotations

import random

import pytest

from common.messages import RgbdFrame
from common.scenes import Scene, SceneObject, encode_scene

_RENDERED: dict[bytes, RgbdFrame] = {}


def render(scene: Scene) -> RgbdFrame:
    """The robot's settled overhead frame of ``scene``, rendered once per session."""
    from services.robot.camera import scene_frame

    key = encode_scene(scene)
    if key not in _RENDERED:
        _RENDERED[key] = scene_frame(scene)
    return _RENDERED[key]


@pytest.fixture(scope="session")
def rendered():
    return render


def random_scene(seed: int) -> Scene:
    """A valid random scene: cubes at random places on the table, random stacks, random lids,
    and in sorting scenes sometimes a cube in an open bin. The same seed gives the same scene."""
    rng = random.Random(seed)
    task = rng.choice(["sorting", "stacking"])
    colors = ["red", "blue"] if task == "sorting" else ["red", "green", "blue"]
    count = rng.randint(1, 6)
    counters = {c: 0 for c in colors}
    objects: list[SceneObject] = []
    bases: list[tuple[float, float]] = []
    cubes: list[SceneObject] = []
    lids = {"left": rng.random() < 0.5, "right": rng.random() < 0.5}
    open_bins = [side for side, closed in lids.items() if not closed]
    for _ in range(count):
        color = rng.choice(colors)
        counters[color] += 1
        cube_id = f"cube_{color}_{counters[color]}"
        clear = [c for c in cubes if c.in_ is None and not any(o.on == c.id for o in cubes)]
        roll = rng.random()
        if cubes and clear and roll < 0.3:
            cube = SceneObject(id=cube_id, type="cube", color=color, on=rng.choice(clear).id)
        elif task == "sorting" and open_bins and roll < 0.4 and not any(c.in_ for c in cubes):
            cube = SceneObject(id=cube_id, type="cube", color=color,
                               in_=f"bin_{rng.choice(open_bins)}")
        else:
            for _ in range(200):
                x, y = rng.uniform(0.42, 0.88), rng.uniform(-0.36, 0.36)
                if all((x - bx) ** 2 + (y - by) ** 2 > 0.08 ** 2 for bx, by in bases):
                    break
            else:
                continue
            bases.append((x, y))
            cube = SceneObject(id=cube_id, type="cube", color=color,
                               position=(round(x, 3), round(y, 3)))
        cubes.append(cube)
    objects += cubes
    if task == "sorting":
        objects += [SceneObject(id="bin_left", type="bin", side="left", position=(0.45, 0.55),
                                lid=lids["left"]),
                    SceneObject(id="bin_right", type="bin", side="right", position=(0.45, -0.55),
                                lid=lids["right"])]
    return Scene(name=f"random-{seed}", task=task, objects=objects)
