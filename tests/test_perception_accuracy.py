"""The accuracy sweep: every built-in scene and seeded random scenes, rendered by the robot's
MuJoCo camera, perceived, and compared with the scene they were built from.

Cross-service (robot renders, perception sees), so it lives here and not beside perception.
``render`` and ``random_scene`` serve the other rendered-frame perception tests too.
"""

from __future__ import annotations

import math
import random

import pytest

from common.messages import RgbdFrame
from common.propositions import sensor_valuation
from common.scenes import Scene, SceneObject, builtin_scene_names, encode_scene, load_scene
from services.perception.core import perceive
from services.robot.world_model import scene_frame

_RENDERED: dict[bytes, RgbdFrame] = {}


def render(scene: Scene) -> RgbdFrame:
    """The robot's settled overhead frame of ``scene``, rendered once per test process."""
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


POSITION_TOLERANCE = 0.01   # m, issue 6
RANDOM_SEEDS = range(24)


def _scenes() -> list[Scene]:
    return [load_scene(n) for n in builtin_scene_names()] + [random_scene(s) for s in RANDOM_SEEDS]


SCENES = _scenes()
IDS = [s.name for s in SCENES]


def _assert_same_world(truth: Scene, seen: Scene) -> None:
    """Same objects with the same ids, placements, stacks, bins and lids; positions to 1 cm."""
    truth_by_id = {o.id: o for o in truth.objects}
    seen_by_id = {o.id: o for o in seen.objects}
    assert sorted(seen_by_id) == sorted(truth_by_id), "missed or phantom objects"
    for object_id, want in truth_by_id.items():
        got = seen_by_id[object_id]
        assert (got.type, got.color, got.on, got.in_, got.side, got.lid) == (
            want.type, want.color, want.on, want.in_, want.side, want.lid), object_id
        if want.position is not None:
            assert got.position is not None, object_id
            error = math.dist(got.position, want.position)
            assert error < POSITION_TOLERANCE, (object_id, got.position, want.position)


@pytest.mark.parametrize("scene", SCENES, ids=IDS)
def test_world_with_the_scene_as_prior(scene, rendered):
    """Seeded with the loaded scene's names, the world and sensors are the scene's."""
    state = perceive(rendered(scene), scene)
    _assert_same_world(scene, state.world)
    assert state.sensors == sensor_valuation(scene)
    assert state.unobserved == []


def _signature(world: Scene) -> list[tuple]:
    """The world up to renaming: per stack, its base position and its colours bottom up."""
    stacks = []
    for cube in world.cubes:
        if world.resting_on(cube.id) is None:          # a top: walk down to the base
            colors, c = [], cube
            while True:
                colors.append(c.color)
                if c.on is None:
                    break
                c = world.get(c.on)
            stacks.append((c.position, c.in_, tuple(reversed(colors))))
    return stacks


@pytest.mark.parametrize("scene", SCENES, ids=IDS)
def test_world_from_frames_only(scene, rendered):
    """No prior: the same cubes at the same places, the same stack heights, the visible
    colours, the bins and lids; hidden colours are checked only where the camera sees them."""
    state = perceive(rendered(scene), None, task=scene.task)
    seen, truth = _signature(state.world), _signature(scene)
    assert len(seen) == len(truth), (seen, truth)
    for position, in_bin, colors in truth:
        if in_bin is not None:
            match = [s for s in seen if s[1] == in_bin and s[2][-1] == colors[-1]]
        else:
            match = [s for s in seen if s[0] is not None and
                     math.dist(s[0], position) < POSITION_TOLERANCE]
        assert match, (position, in_bin, colors, seen)
        got = match[0][2]
        assert len(got) == len(colors) and got[-1] == colors[-1], (got, colors)
    assert [(b.id, b.side, b.lid) for b in state.world.bins] == [
        (b.id, b.side, b.lid) for b in sorted(scene.bins, key=lambda b: b.side)]
    for b in state.world.bins:
        assert math.dist(b.position, scene.get(b.id).position) < POSITION_TOLERANCE


def test_hidden_colours_seen_on_side_faces(rendered):
    """stacking-03's red cube lies wholly under the blue one; its side faces name its colour."""
    scene = load_scene("stacking-03")
    world = perceive(rendered(scene)).world
    top = next(c for c in world.cubes if c.color == "blue")
    assert world.get(top.on).color == "red"


def test_prior_cannot_put_what_is_not_there(rendered):
    """Seeded with one scene and shown another, the world follows the frame: a cube of the
    prior that is not on the table is dropped, one not in the prior gets a new id."""
    shown = load_scene("sorting-02")            # red at (0.62, 0.12), blue at (0.60, -0.14)
    prior = load_scene("sorting-04")            # two red, two blue, elsewhere
    state = perceive(rendered(shown), prior)
    cubes = {c.color: c for c in state.world.cubes}
    assert len(state.world.cubes) == 2
    assert math.dist(cubes["red"].position, (0.62, 0.12)) < POSITION_TOLERANCE
    assert math.dist(cubes["blue"].position, (0.60, -0.14)) < POSITION_TOLERANCE
