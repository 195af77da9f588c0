"""The robot's own names for cubes (when the user gave none) mean those cubes to the grounder:
a question about "the leftmost blue cube" is about the cube the user would get by saying so."""

from __future__ import annotations

import pytest

from common.scenes import builtin_scene_names, load_scene
from services.dialog.prompts import default_phrase
from services.grounder.core import ground


@pytest.mark.parametrize("name", builtin_scene_names())
def test_every_cube_named_by_the_robot_grounds_back_to_itself(name):
    scene = load_scene(name)
    for cube in scene.cubes:
        phrase = default_phrase(cube.id, scene)
        reply = ground(f"pick up {phrase}", scene)
        assert [s.object for s in reply.scopes if s.action == "pickup"] == [cube.id], phrase


@pytest.mark.parametrize("name", builtin_scene_names())
def test_the_grounders_words_for_every_cube_tell_it_apart_and_ground_back(name):
    from services.grounder.references import describe
    from services.grounder.symbols import World

    scene = load_scene(name)
    world = World(scene)
    phrases = {cube.id: describe(world, cube.id) for cube in scene.cubes}
    assert len(set(phrases.values())) == len(phrases), phrases
    for cube_id, phrase in phrases.items():
        reply = ground(f"pick up {phrase}", scene)
        assert [s.object for s in reply.scopes if s.action == "pickup"] == [cube_id], phrase
