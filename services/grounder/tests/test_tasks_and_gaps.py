"""The task decides which actions exist; a gapped second conjunct takes the first clause's verb;
a spec names only the scene's own sensors."""

import pytest

from common.propositions import sensor_names
from common.spec import Conjunct
from services.grounder.core import ground
from services.grounder.corpus import corpus_scene, load_corpus
from services.grounder.parsing import parse_text
from services.grounder.plan import Step
from services.grounder.symbols import World, symbol_space
from services.grounder.templates import build_spec, foreign_propositions

CORPUS = load_corpus()


def _scopes(reply):
    return [(s.action, s.gripper, s.object) for s in reply.scopes]


@pytest.mark.parametrize("text", [
    "Put the red cube in the left bin and the blue cube in the right bin",
    "Put the red cube in the left bin and the blue one in the right.",
    "put the red block into the left bin, then the blue block into the box on your right",
    "Drop the red cube in the left basket and the blue cube into the right one.",
])
def test_a_gapped_conjunct_takes_the_first_clauses_verb(model, scenes, text):
    reply = ground(text, scenes("sorting-02"), model)
    assert _scopes(reply) == [("pickup", "left", "cube_red_1"), ("drop", "left", "bin_left"),
                              ("pickup", "right", "cube_blue_1"), ("drop", "right", "bin_right")]
    assert reply.problems == []


def test_the_gapped_conjunct_is_a_verb_phrase_sharing_the_verb():
    tree = parse_text("Put the red cube in the left bin and the blue cube in the right bin").trees[0]
    gaps = [n for n in tree.walk() if n.gapped]
    assert len(gaps) == 1 and gaps[0].label == "VP"
    assert gaps[0].words() == "the blue cube in the right bin".split()
    assert [leaf.token.word for leaf in gaps[0].verb_leaves()] == ["put"]
    # with no putting clause before it, a noun phrase and a place is a clause of its own that
    # puts ("then a green block on top of the red one"): its verb is an implied "put"
    alone = parse_text("then the blue cube in the right bin").trees[0]
    gaps = [n for n in alone.walk() if n.gapped]
    assert [leaf.token.how for leaf in gaps[0].verb_leaves()] == ["implied"]
    assert [leaf.token.word for leaf in gaps[0].verb_leaves()] == ["put"]
    after_a_pickup = parse_text("pick up the red cube and the blue cube in the right bin").trees[0]
    gaps = [n for n in after_a_pickup.walk() if n.gapped]
    assert not gaps or [leaf.token.how for leaf in gaps[0].verb_leaves()] == ["implied"]


def test_the_symbol_space_has_only_the_tasks_actions(scenes):
    for name, absent in (("sorting-02", "stack"), ("stacking-02", "drop")):
        space = symbol_space(World(scenes(name)))
        assert not [s for s in space if s[0] in ("action", "scope") and s[1] == absent]
        assert ("action", "pickup") in space


@pytest.mark.parametrize("text", ["Put the red cube on the blue cube",
                                  "stack the blue block on top of the red one",
                                  "Pick up the blue cube and put it on top of the red cube"])
def test_a_stack_in_the_sorting_task_is_a_problem_and_no_spec(model, scenes, text):
    reply = ground(text, scenes("sorting-02"), model)
    assert reply.scopes == [] and not reply.spec.conjuncts and reply.spec_text == ""
    assert "I can't stack cubes in the sorting task: there are only bins to drop them in" \
        in reply.problems


def test_no_grounded_stack_in_sorting_nor_drop_in_stacking(model):
    for entry in CORPUS:
        reply = ground(entry.text, corpus_scene(entry.scene), model)
        actions = {s.action for s in reply.scopes}
        assert actions <= ({"pickup", "drop"} if entry.task == "sorting"
                           else {"pickup", "stack"}), entry.id


def test_every_corpus_spec_names_only_the_scenes_sensors(model):
    for entry in CORPUS:
        scene = corpus_scene(entry.scene)
        reply = ground(entry.text, scene, model)
        if not reply.scopes:
            continue
        assert [v.name for v in reply.spec.inputs] == sensor_names(scene), entry.id
        assert foreign_propositions(reply.spec, scene) == [], entry.id


def test_a_foreign_proposition_is_found(scenes):
    scene = scenes("sorting-02")
    spec = build_spec([Step("pickup", "cube_red_1", arm="left", phrase="pick up the red cube")],
                      scene)
    assert foreign_propositions(spec, scene) == []
    bad = spec.with_conjuncts([Conjunct(section="sys_trans",
                                        formula="understack_cube_red' -> !pickup_left'")])
    assert foreign_propositions(bad, scene) == ["understack_cube_red"]
