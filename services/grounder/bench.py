"""``specrepair bench ground``: inference time per sentence and training time on the corpus.

References (the goals set for the grounder): a median of at most 20 ms per sentence, training in at most 60 s on
two cores. Ratios below 1 meet them.
"""

from __future__ import annotations

import statistics
import sys
import time

from services.grounder.core import ground
from services.grounder.corpus import corpus_scene, load_corpus
from services.grounder.model import default_model
from services.grounder.training import train, training_examples
from services.grounder.tagger import split_sentences, tag, tokenize

MEDIAN_REFERENCE_S = 0.020
TRAIN_REFERENCE_S = 60.0


def _emit(out, line: str) -> None:
    if callable(out):
        out(line)
    else:
        print(line, file=out, flush=True)


def run_bench(out=sys.stdout, repeats: int = 3) -> dict:
    """Ground every corpus instruction ``repeats`` times, and train once on the whole corpus."""
    entries = load_corpus()
    model = default_model()
    scenes = {e.scene: corpus_scene(e.scene) for e in entries}
    per_sentence: list[float] = []
    for entry in entries:
        text = entry.said or entry.text   # what was said, as a user types it
        sentences = max(1, len(split_sentences(tag(tokenize(text)))))
        for _ in range(repeats):
            started = time.perf_counter()
            ground(text, scenes[entry.scene], model)
            per_sentence.append((time.perf_counter() - started) / sentences)
    per_sentence.sort()
    median = statistics.median(per_sentence)
    p95 = per_sentence[min(len(per_sentence) - 1, int(0.95 * len(per_sentence)))]
    started = time.perf_counter()
    trained = train(training_examples(entries))
    train_s = time.perf_counter() - started
    result = {"sentences_timed": len(per_sentence), "median_ms": round(1000 * median, 3),
              "p95_ms": round(1000 * p95, 3), "train_s": round(train_s, 3),
              "train_factors": trained.info.get("factors"),
              "train_features": trained.info.get("features"),
              "median_over_reference": round(median / MEDIAN_REFERENCE_S, 4),
              "train_over_reference": round(train_s / TRAIN_REFERENCE_S, 4)}
    _emit(out, f"grounding per sentence: median {result['median_ms']} ms, p95 "
               f"{result['p95_ms']} ms ({result['median_over_reference']} of the 20 ms goal)")
    _emit(out, f"training on {len(entries)} instructions: {result['train_s']} s "
               f"({result['train_over_reference']} of the 60 s goal)")
    return result
