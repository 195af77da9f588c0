"""The DCG model: it learns, it is a file, evaluation stays above a floor."""

import pytest

from services.grounder.corpus import load_corpus
from services.grounder.evaluation import cross_validate, score
from services.grounder.model import DCGModel, default_model, packaged_model_path
from services.grounder.training import train, training_examples


def test_packaged_model_exists_and_loads():
    assert packaged_model_path().is_file()
    model = DCGModel.load(packaged_model_path())
    assert model.weights and model.allowed and model.beam == 4


def test_training_learns():
    # (how long training takes is measured by `specrepair bench ground`)
    entries = load_corpus()
    model = train(training_examples(entries))
    assert score(model, entries).ratio >= 0.95
    assert score(DCGModel(allowed=model.allowed), entries).ratio < 0.2   # untrained: nothing


def test_model_round_trips_through_bytes():
    model = default_model()
    again = DCGModel.from_bytes(model.to_bytes())
    assert again.weights == {k: round(v, 5) for k, v in model.weights.items()
                             if abs(v) >= 1e-4} or again.weights == model.weights


@pytest.mark.slow
def test_cross_validation_floor():
    """At least 93% of instructions fully correct under 5-fold CV, joint model (slow: five
    trainings on the whole corpus; `specrepair eval grounding` prints the table)."""
    results = cross_validate(load_corpus(), k=5)
    correct = sum(r.correct for r in results.values())
    total = sum(r.total for r in results.values())
    assert correct / total >= 0.93


def test_folds_keep_near_duplicates_together_and_cover_everything():
    from services.grounder.evaluation import _bigrams, NEAR_DUPLICATE, folds
    entries = load_corpus()
    split = folds(entries, 5)
    assert sorted(e.id for f in split for e in f) == sorted(e.id for e in entries)
    assert max(len(f) for f in split) - min(len(f) for f in split) <= 0.25 * len(entries) / 5
    fold_of = {e.id: i for i, f in enumerate(split) for e in f}
    grams = {e.id: _bigrams(e) for e in entries}
    for i, a in enumerate(entries):
        for b in entries[i + 1:]:
            union = grams[a.id] | grams[b.id]
            if len(grams[a.id] & grams[b.id]) / len(union) >= NEAR_DUPLICATE:
                assert fold_of[a.id] == fold_of[b.id], (a.text, b.text)


def test_training_gives_the_same_weights_whatever_the_hash_seed(tmp_path):
    # Feature columns used to follow set order, so CV scores moved by one between runs.
    import os
    import subprocess
    import sys

    program = ("import json, sys; from services.grounder.corpus import load_corpus; "
               "from services.grounder.training import train, training_examples; "
               "m = train(training_examples(load_corpus()[:200])); "
               "json.dump(m.weights, sys.stdout, sort_keys=True)")
    runs = [subprocess.run([sys.executable, "-c", program], capture_output=True, timeout=120,
                           env={**os.environ, "PYTHONHASHSEED": seed}, check=True).stdout
            for seed in ("1", "2")]
    assert runs[0] == runs[1]
