"""The corpus: its size, every annotation checked against its scene, every spec satisfiable."""

import pytest

from services.grounder.corpus import corpus_scene, corpus_scene_names, load_corpus
from services.grounder.corpus_build import check_entry
from services.grounder.plan import Step
from services.grounder.templates import build_spec
from services.grounder.tests.satcheck import satisfiable

CORPUS = load_corpus()


def test_at_least_the_papers_size():
    tasks = [e.task for e in CORPUS]
    assert tasks.count("sorting") >= 39 and tasks.count("stacking") >= 21
    assert len(CORPUS) >= 200
    from common.scenes import builtin_scene_names
    # every built-in scene, and otherwise only the corpus's own scenes (data/scenes/)
    scenes = {e.scene for e in CORPUS}
    assert set(builtin_scene_names()) <= scenes
    assert scenes <= set(builtin_scene_names()) | set(corpus_scene_names())


def test_the_grounder_knows_every_word_of_the_corpus():
    """A word the lexicon lacks makes the robot say "I don't know the word ..." even when the
    steps come out right ("put it in the right bin as well"); the corpus is what people say."""
    from services.grounder.tagger import tag, tokenize
    unknown = {e.id: [t.text for t in tag(tokenize(e.text)) if t.how == "unknown"]
               for e in CORPUS}
    assert {i: words for i, words in unknown.items() if words} == {}


MISTAKES = [e for e in CORPUS if e.problems]


def test_the_corpus_has_mistakes_and_nested_references():
    assert len(MISTAKES) >= 5 and all(e.scopes == [] for e in MISTAKES)
    nested = [e for e in CORPUS if any(
        m is not n and m.start <= n.start and n.end <= m.end and (m.start, m.end) != (n.start, n.end)
        for m in e.mentions for n in e.mentions)]
    assert len(nested) >= 8


@pytest.mark.parametrize("entry", MISTAKES, ids=[e.id for e in MISTAKES])
def test_a_mistake_is_said_and_not_acted_on(model, entry):
    from services.grounder.core import ground
    reply = ground(entry.text, corpus_scene(entry.scene), model)
    assert reply.scopes == [] and not reply.spec.conjuncts
    for expected in entry.problems:
        assert any(expected in p for p in reply.problems), reply.problems


@pytest.mark.parametrize("entry", CORPUS, ids=[e.id for e in CORPUS])
def test_annotation_checks_against_its_scene(entry):
    assert check_entry(entry) == []


def _gold_steps(entry):
    steps, held = [], {}
    for action, arm, obj in entry.scopes:
        if action == "pickup":
            held[arm] = obj
            steps.append(Step("pickup", obj, arm=arm, phrase=entry.text))
        else:
            steps.append(Step(action, obj, carried=held.pop(arm, None), arm=arm,
                              phrase=entry.text))
    return steps


@pytest.mark.parametrize("entry", [e for e in CORPUS if e.scopes],
                         ids=[e.id for e in CORPUS if e.scopes])
def test_gold_spec_is_satisfiable(entry):
    scene = corpus_scene(entry.scene)
    assert satisfiable(build_spec(_gold_steps(entry), scene))


def test_grounded_specs_are_satisfiable(model):
    from services.grounder.core import ground
    grounded = 0
    for entry in CORPUS[::3]:
        reply = ground(entry.text, corpus_scene(entry.scene), model)
        if [[x.action, x.gripper, x.object] for x in reply.scopes] == entry.scopes:
            grounded += 1
            assert satisfiable(reply.spec), entry.id
    assert grounded >= 0.8 * len(CORPUS[::3])


def test_a_drop_without_a_pickup_is_unsatisfiable(scenes):
    scene = scenes("sorting-02")
    spec = build_spec([Step("drop", "bin_right", arm="right", phrase="drop into the right bin")],
                      scene)
    assert not satisfiable(spec)


def test_satcheck_on_a_hand_worked_spec():
    from common.spec import Conjunct, Spec, Variable
    x, y = Variable(name="x", role="sensor"), Variable(name="y", role="action")
    base = [Conjunct(section="sys_trans", formula="y' <-> x'")]
    ok = Spec(inputs=[x], outputs=[y], conjuncts=base + [
        Conjunct(section="sys_liveness", formula="y")])
    bad = ok.with_conjuncts([Conjunct(section="env_trans", formula="!x'")])
    assert satisfiable(ok) and not satisfiable(bad)
