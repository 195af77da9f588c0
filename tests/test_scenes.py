"""Scenes: every built-in scene obeys the format's rules; every rule gets a clear error."""

from __future__ import annotations

import json

import msgspec
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from common.propositions import initial_state_formula, object_token, sensor_names, sensor_valuation
from common.scenes import (TABLE_X, TABLE_Y, Scene, SceneError, SceneObject, builtin_scene_names,
                           check_layout, decode_scene, encode_scene, load_scene)

NAMES = builtin_scene_names()


def test_sixteen_builtin_scenes_as_in_the_paper():
    assert len(NAMES) == 16
    tasks = [load_scene(n).task for n in NAMES]
    assert tasks.count("sorting") == 8 and tasks.count("stacking") == 8


@pytest.mark.parametrize("name", NAMES)
def test_builtin_scene_invariants(name):
    scene = load_scene(name)
    assert scene.name == name
    assert decode_scene(encode_scene(scene)) == scene
    for cube in scene.cubes:
        x, y = scene.table_position(cube.id)
        assert TABLE_X[0] <= x <= TABLE_X[1] and TABLE_Y[0] <= y <= TABLE_Y[1]
    valuation = sensor_valuation(scene)
    assert list(valuation) == sensor_names(scene)
    assert all(valuation[f"observed_{object_token(scene, c.id)}"] for c in scene.cubes)
    if scene.task == "sorting":
        assert 1 <= len(scene.cubes) <= 4
        assert {c.color for c in scene.cubes} <= {"red", "blue"}
        assert valuation["left_bin_clear"] == (not scene.bin_on_side("left").lid)
    else:
        assert 2 <= len(scene.cubes) <= 4 and not scene.bins
        for cube in scene.cubes:
            token = object_token(scene, cube.id)
            assert valuation[f"understack_{token}"] == (scene.resting_on(cube.id) is not None)


def test_the_evaluation_covers_the_papers_variations():
    scenes = [load_scene(n) for n in NAMES]
    sorting = [s for s in scenes if s.task == "sorting"]
    stacking = [s for s in scenes if s.task == "stacking"]
    assert {len(s.cubes) for s in sorting} == {1, 2, 3, 4}
    assert any(not any(b.lid for b in s.bins) for s in sorting)
    assert any(sum(bool(b.lid) for b in s.bins) == 1 for s in sorting)
    assert any(all(b.lid for b in s.bins) for s in sorting)
    lid_events = {e.do for s in sorting for e in s.events}
    assert {"open_lid", "close_lid"} <= lid_events
    assert {len(s.cubes) for s in stacking} == {2, 3, 4}
    assert any(max(s.stack_height(c.id) for c in s.cubes) == 1 for s in stacking)
    assert any(max(s.stack_height(c.id) for c in s.cubes) == 2 for s in stacking)
    assert any(e.do == "place_on" for s in stacking for e in s.events)


def test_proposition_names_follow_the_design():
    scene = load_scene("sorting-03")  # one red cube, two blue ones
    assert object_token(scene, "cube_red_1") == "cube_red"
    assert object_token(scene, "cube_blue_2") == "cube_blue_2"
    assert "observed_cube_red" in sensor_names(scene)
    assert "observed_cube_blue_1" in sensor_names(scene)
    stacked = load_scene("stacking-03")  # blue on red
    values = sensor_valuation(stacked)
    assert values["understack_cube_red"] and not values["understack_cube_blue"]
    assert sensor_valuation(stacked, unobserved=frozenset({"cube_green_1"}))["observed_cube_green"] is False
    assert initial_state_formula({"b": False, "a": True}) == "a & !b"


def _scene(objects, task="sorting", events=()):
    bins = [{"id": "bin_left", "type": "bin", "side": "left", "position": [0.45, 0.55]},
            {"id": "bin_right", "type": "bin", "side": "right", "position": [0.45, -0.55]}]
    return json.dumps({"name": "t", "task": task, "objects": objects + (bins if task == "sorting" else []),
                       "events": list(events)})


RED = {"id": "cube_red_1", "type": "cube", "color": "red", "position": [0.6, 0.1]}
BLUE = {"id": "cube_blue_1", "type": "cube", "color": "blue", "position": [0.6, -0.1]}


@pytest.mark.parametrize("text,reason", [
    (_scene([RED, dict(RED)]), "duplicate object id 'cube_red_1'"),
    (_scene([RED, {**BLUE, "position": None, "on": "cube_nope"}]), "'on' names unknown object 'cube_nope'"),
    (_scene([RED, {**BLUE, "position": None, "in": "cube_red_1"}]), "'in' must name a bin"),
    (_scene([RED, {**BLUE, "on": "cube_red_1"}]), "exactly one of 'position', 'on', 'in'"),
    (_scene([{**RED, "position": [2.5, 0.0]}]), "off the table"),
    (_scene([{**RED, "position": None, "on": "cube_blue_1"}, {**BLUE, "position": None, "on": "cube_red_1"}]),
     "stack cycle"),
    (_scene([RED, {**BLUE, "position": [0.61, 0.11]}]), "overlap"),
    (_scene([{**RED, "color": "green"}]), "not green"),
    (_scene([RED], task="stacking").replace('"objects": [', '"objects": [{"id": "bin_left", "type": "bin", "side": "left", "position": [0.45, 0.55]}, '),
     "a stacking scene has no bins"),
    (_scene([RED], events=[{"at": 1.0, "do": "open_lid", "target": "cube_red_1"}]), "is not a bin"),
    (_scene([RED], events=[{"at": 1.0, "do": "place_on", "target": "cube_red_1"}]), "'onto' must name"),
    (_scene([RED], events=[{"at": -1.0, "do": "open_lid", "target": "bin_left"}]), ">= 0.0"),
    ('{"name": "t", "task": "juggling", "objects": []}', "juggling"),
    (_scene([{**RED, "id": "Cube_red"}]), "object id 'Cube_red' must match"),
    (_scene([RED, {**BLUE, "position": None, "on": "9lives"}]), "object id '9lives' must match"),
    (_scene([RED], events=[{"at": 1.0, "do": "remove_cube", "target": "cube red"}]),
     "object id 'cube red' must match"),
    (_scene([RED, {**BLUE, "position": [0.45, 0.55]}]), "bin 'bin_left' and cube 'cube_blue_1' overlap"),
    ("not json", "not valid scene JSON"),
])
def test_bad_scenes_get_one_line_reasons(text, reason):
    with pytest.raises(SceneError) as error:
        decode_scene(text.replace(', "position": null', ""), origin="t.json")
    assert reason in str(error.value) and "\n" not in str(error.value)


def test_constructing_a_scene_validates_it_too():
    with pytest.raises(SceneError, match="a cube needs a color"):
        Scene(name="x", task="stacking",
              objects=[SceneObject(id="c", type="cube", position=(0.6, 0.0))])
    with pytest.raises(SceneError, match="object id 'c-1' must match"):
        Scene(name="x", task="stacking",
              objects=[SceneObject(id="c-1", type="cube", color="red", position=(0.6, 0.0))])


def test_an_empty_stacking_table_is_a_scene():
    # what perception reports once every cube is gone
    assert decode_scene('{"name": "t", "task": "stacking", "objects": []}').objects == []


def test_an_observed_world_may_have_cubes_touching_but_a_scene_to_set_up_may_not():
    # Perception and final_world report what is there: a cube dropped against another.
    touching = [{**RED, "position": [0.6, 0.1]}, {**BLUE, "position": [0.6, 0.145]}]
    world = msgspec.json.decode(_scene(touching), type=Scene)
    assert len(world.cubes) == 2
    with pytest.raises(SceneError, match="cubes 'cube_red_1' and 'cube_blue_1' overlap"):
        check_layout(world)
    with pytest.raises(SceneError, match="t.json: .*overlap"):
        decode_scene(_scene(touching), origin="t.json")


def test_load_scene_by_path_and_unknown_name(tmp_path):
    path = tmp_path / "mine.json"
    path.write_text(_scene([RED, BLUE]))
    assert load_scene(str(path)).get("cube_blue_1").color == "blue"
    with pytest.raises(SceneError, match="no built-in scene or scene file 'nope'"):
        load_scene("nope")


_IDS = st.sampled_from(["cube_red_1", "cube_blue_1", "cube_green_1", "bin_left", "bin_right",
                        "Cube", "9x", "a b", "", "x" * 70, "cube_red_1 "])
_OBJECT = st.fixed_dictionaries({"id": _IDS, "type": st.sampled_from(["cube", "bin", "ball"])},
                                 optional={
    "color": st.sampled_from(["red", "green", "blue", "pink", None]),
    "position": st.one_of(st.none(), st.tuples(st.floats(allow_nan=True), st.floats(-1, 1))),
    "on": _IDS, "in": _IDS, "side": st.sampled_from(["left", "right", "up"]),
    "lid": st.booleans()})
_EVENT = st.fixed_dictionaries({"at": st.floats(-1, 10), "do": st.sampled_from(
    ["open_lid", "close_lid", "add_cube", "remove_cube", "place_on", "explode"]),
    "target": _IDS}, optional={"onto": _IDS, "cube": _OBJECT})


@settings(max_examples=300, deadline=None)
@given(task=st.sampled_from(["sorting", "stacking"]), objects=st.lists(_OBJECT, max_size=6),
       events=st.lists(_EVENT, max_size=3))
def test_any_scene_json_decodes_or_gets_a_scene_error(task, objects, events):
    text = json.dumps({"name": "h", "task": task, "objects": objects, "events": events})
    try:
        scene = decode_scene(text)
    except SceneError as error:
        assert "\n" not in str(error)
    else:  # what decodes keeps the rules a consumer relies on
        ids = [o.id for o in scene.objects]
        assert len(ids) == len(set(ids))
        assert all(scene.get(c.on).type == "cube" for c in scene.cubes if c.on)
        assert all(scene.get(c.in_).type == "bin" for c in scene.cubes if c.in_)


def test_a_scene_name_that_would_break_a_spec_file_is_refused_and_comments_stay_one_line():
    from pathlib import Path

    from common.slugs_files import parse_structuredslugs
    from common.slugs_format import write_structuredslugs
    from common.spec import Conjunct, Spec, Variable

    document = json.loads((Path(__file__).parents[1] / "common" / "scene_files"
                           / "sorting-01.json").read_text())
    document["name"] = "evil\n[INPUT]\nx"
    with pytest.raises(SceneError, match="must be one line of printable text"):
        decode_scene(json.dumps(document).encode())
    spec = Spec(name="evil\n[INPUT]\nx\x00", inputs=[Variable(name="a", role="sensor")],
                outputs=[Variable(name="b", role="action")],
                conjuncts=[Conjunct(section="sys_liveness", formula="b",
                                    source="\"drop it\"\r\n[OUTPUT]\nc")])
    text = write_structuredslugs(spec)
    assert "[INPUT]\nx" not in text and "\x00" not in text
    again = parse_structuredslugs(text)
    assert [v.name for v in again.inputs] == ["a"] and [v.name for v in again.outputs] == ["b"]


def test_a_cube_in_the_robots_hand_is_held_by_it_in_a_world_but_never_in_a_scene_to_set_up():
    from common.scenes import SceneObject

    bins = [SceneObject(id="bin_left", type="bin", side="left", position=(0.6, 0.5)),
            SceneObject(id="bin_right", type="bin", side="right", position=(0.6, -0.5))]
    held = SceneObject(id="cube_red_1", type="cube", color="red", held_by="right")
    world = Scene(name="after", task="sorting", objects=[held, *bins])
    assert msgspec.json.decode(encode_scene(world), type=Scene) == world  # as messages carry it
    assert b'"held_by":"right"' in encode_scene(world)
    with pytest.raises(SceneError, match="in the robot's right hand"):  # not as a scene file
        decode_scene(encode_scene(world))
    assert world.table_position("cube_red_1") is None
    assert sensor_valuation(world)["observed_cube_red"] is False
    with pytest.raises(SceneError, match="in the robot's right hand: a scene to set up"):
        check_layout(world)
    two = SceneObject(id="cube_blue_1", type="cube", color="blue", held_by="right")
    with pytest.raises(SceneError, match="both in the right hand"):
        Scene(name="after", task="sorting", objects=[held, two, *bins])
    placed_and_held = SceneObject(id="cube_blue_1", type="cube", color="blue",
                                  position=(0.6, 0.0), held_by="left")
    with pytest.raises(SceneError, match="exactly one of 'position', 'on', 'in', 'held_by'"):
        Scene(name="after", task="sorting", objects=[placed_and_held, *bins])
