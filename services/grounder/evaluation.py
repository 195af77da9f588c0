"""Evaluation of the grounding model on the corpus, as in the paper's evaluation section.

An instruction is *fully correct* when its grounded steps — action, arm and object, in order —
are exactly the annotated scopes. Two protocols:

- the paper's: train on all the instructions of a task (or of both, "joint") and test on the same
  instructions (the paper: stacking 19/21, sorting 28/39, joint 42/60);
- the honest one: k-fold cross-validation, every instruction scored by a model that never saw it.
"""

from __future__ import annotations

import random
import time
from dataclasses import dataclass

from common import tasks
from services.grounder.core import analyze
from services.grounder.corpus import CorpusEntry, corpus_scene, load_corpus
from services.grounder.model import DCGModel
from services.grounder.training import DEFAULT_L2, train, training_examples
from services.grounder.tagger import tag, tokenize

# The paper's numbers: each task's own (common.tasks) and the joint model's on all 60.
PAPER = {**{t.name: t.paper_grounding for t in tasks.all_tasks() if t.paper_grounding},
         "joint": (42, 60)}


@dataclass
class Score:
    correct: int
    total: int
    wrong: list[str]

    @property
    def ratio(self) -> float:
        return self.correct / self.total if self.total else 0.0


def score(model: DCGModel, entries: list[CorpusEntry]) -> Score:
    scenes: dict = {}
    correct, wrong = 0, []
    for entry in entries:
        scene = scenes.setdefault(entry.scene, corpus_scene(entry.scene))
        result = analyze(entry.said or entry.text, scene, model)
        said = all(any(expected in p for p in result.problems) for expected in entry.problems)
        if [[s.action, s.arm, s.object] for s in result.steps] == entry.scopes and said:
            correct += 1
        else:
            wrong.append(entry.id)
    return Score(correct, len(entries), wrong)


# Two instructions whose word bigrams overlap this much (Jaccard) are near-duplicates: the same
# sentence with a different color or hand, or typed again with a typo. They go to the same fold.
NEAR_DUPLICATE = 0.6


def _bigrams(entry: CorpusEntry) -> set:
    words = ["<s>"] + [t.canonical.lower() for t in tag(tokenize(entry.said or entry.text))
                       if t.how != "punctuation"] + ["</s>"]
    return set(zip(words, words[1:]))


def near_duplicate_groups(entries: list[CorpusEntry]) -> list[list[CorpusEntry]]:
    """The entries grouped so that near-duplicates (``NEAR_DUPLICATE``), transitively, share
    a group; in corpus order."""
    grams = [_bigrams(e) for e in entries]
    parent = list(range(len(entries)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i in range(len(entries)):
        for j in range(i + 1, len(entries)):
            union = len(grams[i] | grams[j])
            if union and len(grams[i] & grams[j]) / union >= NEAR_DUPLICATE:
                parent[find(j)] = find(i)
    groups: dict[int, list[CorpusEntry]] = {}
    for i, entry in enumerate(entries):
        groups.setdefault(find(i), []).append(entry)
    return list(groups.values())


def folds(entries: list[CorpusEntry], k: int, seed: int = 0) -> list[list[CorpusEntry]]:
    """``k`` folds by instruction, never splitting a group of near-duplicates (so no test
    instruction has a near-copy in training); groups are shuffled (``seed``) and dealt, largest
    first, to the fold with the fewest instructions of the group's task."""
    rng = random.Random(seed)
    groups = near_duplicate_groups(entries)
    rng.shuffle(groups)
    groups.sort(key=len, reverse=True)
    out: list[list[CorpusEntry]] = [[] for _ in range(k)]
    for group in groups:
        task = group[0].task
        target = min(range(k), key=lambda i: (sum(e.task == task for e in out[i]), len(out[i])))
        out[target].extend(group)
    return out


def cross_validate(entries: list[CorpusEntry], k: int = 5, seed: int = 0,
                   train_on: str = "joint") -> dict[str, Score]:
    """k-fold scores per task; ``train_on`` joint trains one model on every task per fold."""
    names = corpus_tasks(entries)
    results = {t: Score(0, 0, []) for t in names}
    for i, test in enumerate(folds(entries, k, seed)):
        test_ids = {e.id for e in test}
        rest = [e for e in entries if e.id not in test_ids]
        joint = train(training_examples(rest)) if train_on == "joint" else None
        for task in names:
            model = joint or train(training_examples([e for e in rest if e.task == task]))
            s = score(model, [e for e in test if e.task == task])
            r = results[task]
            results[task] = Score(r.correct + s.correct, r.total + s.total, r.wrong + s.wrong)
    return results


def corpus_tasks(entries: list[CorpusEntry]) -> list[str]:
    """The tasks the entries have, in the order they are defined (``common.tasks``)."""
    present = {e.task for e in entries}
    return [t for t in tasks.names() if t in present]


def evaluate(k: int = 5, seed: int = 0) -> dict:
    """The whole table: paper protocol and k-fold CV, separate and joint models."""
    started = time.perf_counter()
    entries = load_corpus()
    by_task = {t: [e for e in entries if e.task == t] for t in corpus_tasks(entries)}
    table: dict = {"instructions": {t: len(v) for t, v in by_task.items()}, "k": k, "rows": {}}
    joint_model = train(training_examples(entries))
    for task, chosen in by_task.items():
        separate = score(train(training_examples(chosen)), chosen)
        joint = score(joint_model, chosen)
        table["rows"][task] = {"train_test_all_separate": separate, "train_test_all_joint": joint}
    table["rows"]["joint"] = {"train_test_all_joint": score(joint_model, entries)}
    cv_joint = cross_validate(entries, k, seed, "joint")
    cv_separate = cross_validate(entries, k, seed, "separate")
    for task in by_task:
        table["rows"][task]["cv_joint"] = cv_joint[task]
        table["rows"][task]["cv_separate"] = cv_separate[task]
    total = Score(sum(s.correct for s in cv_joint.values()), sum(s.total for s in cv_joint.values()),
                  [w for s in cv_joint.values() for w in s.wrong])
    table["rows"]["joint"]["cv_joint"] = total
    mistakes = {e.id for e in entries if e.problems}
    table["mistakes"] = Score(len(mistakes - set(total.wrong)), len(mistakes),
                              sorted(mistakes & set(total.wrong)))
    table["groups"] = len(near_duplicate_groups(entries))
    table["seed"] = seed
    table["seconds"] = round(time.perf_counter() - started, 2)
    return table


def format_table(table: dict) -> str:
    """The paper's table with this corpus's numbers beside the paper's."""
    def cell(s: Score | None) -> str:
        return f"{s.correct}/{s.total} ({100 * s.ratio:.0f}%)" if s else "-"

    k = table["k"]
    lines = ["Grounding: instructions fully correct (steps: action, arm, object, in order)",
             f"{'task':<9} {'paper (train=test)':<19} {'train=test, separate':<21} "
             f"{'train=test, joint':<18} {f'{k}-fold CV, separate':<19} {f'{k}-fold CV, joint':<18}"]
    for task in table["rows"]:
        row = table["rows"][task]
        c, n = PAPER.get(task, (0, 0))
        paper = f"{c}/{n} ({100 * c / n:.0f}%)" if n else "-"
        lines.append(f"{task:<9} {paper:<19} "
                     f"{cell(row.get('train_test_all_separate')):<21} "
                     f"{cell(row.get('train_test_all_joint')):<18} "
                     f"{cell(row.get('cv_separate')):<19} {cell(row.get('cv_joint')):<18}")
    lines.append("paper: separate models scored on their own training data (stacking, sorting) "
                 "and the joint model on all 60 (joint).")
    mistakes = table.get("mistakes")
    if mistakes is not None and mistakes.total:
        lines.append(f"mistakes (a color or a bin the scene does not have; the robot must say so "
                     f"and do nothing): {cell(mistakes)} under CV, counted in the rows above")
    lines.append(f"CV folds: by instruction, near-duplicates (word-bigram Jaccard >= "
                 f"{NEAR_DUPLICATE}, transitively: {table.get('groups')} groups) kept in one "
                 f"fold, seed {table.get('seed')}; every model trained only on its training "
                 f"folds, with the fixed L2 = {DEFAULT_L2} (no tuning on test folds).")
    wrong = table["rows"]["joint"]["cv_joint"].wrong
    if wrong:
        lines.append(f"wrong under CV (joint): {', '.join(sorted(wrong))}")
    lines.append(f"({table['seconds']} s)")
    return "\n".join(lines)


# ---- a development set of real people's instructions -----------------------------------------

def scopes_match(got: list[list[str]], expect: list[list[str]]) -> bool:
    """The multiset of scopes equals ``expect``, each ``*x`` arm bound to one arm throughout."""
    import itertools
    if len(got) != len(expect):
        return False
    for perm in itertools.permutations(range(len(got))):
        bound: dict[str, str] = {}
        if all(a == got[j][0] and o == got[j][2]
               and (bound.setdefault(g, got[j][1]) == got[j][1] if g.startswith("*")
                    else g == got[j][1])
               for (a, g, o), j in zip(expect, perm)):
            return True
    return False


def outcome(expect, got: list[list[str]], asked: bool, said: bool) -> str:
    """``right``, ``safe`` or ``wrong`` of one development case (hard-dev's README): ``expect``
    is the scopes, ``[]`` for nothing to do, or ``"ask"``. Right: the scopes equal the expected
    ones (for "ask": no scopes, and a question or a stated problem); safe: no scopes where
    steps were expected; wrong: any scopes that are not the expected ones."""
    if expect == "ask":
        return "right" if not got and (asked or said) else "safe" if not got else "wrong"
    if not isinstance(expect, list):
        raise ValueError(f"expect must be a list of scopes, [] or \"ask\", not {expect!r}")
    if not expect:
        return "right" if not got and not asked else "safe" if not got else "wrong"
    if scopes_match(got, expect):
        return "right"
    return "safe" if not got else "wrong"


def score_dev(folder, model: DCGModel | None = None) -> dict:
    """Score a development set: ``<folder>/*.jsonl`` lines with ``id``, ``scene`` (a file in
    ``<folder>/scenes/``), ``text``, ``expect`` (scopes, ``[]`` or ``"ask"``) and a ``tag`` or
    ``tags``; right / safe / wrong overall and per tag, the misses listed."""
    import json
    from pathlib import Path
    from common.files import read_text
    from common.scenes import load_scene
    folder = Path(folder)
    lines = [json.loads(line) for f in sorted(folder.glob("*.jsonl"))
             for line in read_text(f, max_bytes=16 * 2**20).splitlines() if line.strip()]
    if not lines:
        raise ValueError(f"{folder}: no *.jsonl cases")
    scenes: dict = {}
    counts = {"right": 0, "safe": 0, "wrong": 0}
    misses, tags = [], {}
    for case in lines:
        if case["scene"] not in scenes:
            scenes[case["scene"]] = load_scene(str(folder / "scenes" / f"{case['scene']}.json"))
        result = analyze(case["text"], scenes[case["scene"]], model)
        got = [[s.action, s.arm, s.object] for s in result.steps]
        verdict = outcome(case["expect"], got, bool(result.clarifications),
                          bool(result.problems))
        counts[verdict] += 1
        names = case.get("tags") or ([case["tag"]] if case.get("tag") else [])
        for tag_name in names:
            row = tags.setdefault(tag_name, {"right": 0, "safe": 0, "wrong": 0})
            row[verdict] += 1
        if verdict != "right":
            misses.append({"id": case["id"], "outcome": verdict, "text": case["text"],
                           "got": got, "expect": case["expect"],
                           "asked": [c.span.words for c in result.clarifications],
                           "problems": result.problems[:3]})
    return {**counts, "correct": counts["right"], "total": len(lines), "tags": tags,
            "misses": misses}
