"""The dialog's speech data is built from the grounder's corpus at train time and shipped with the
dialog (services/dialog/data/speech/): it is current with the corpus, and it hears what the
grounder understands. When the corpus grows, `specrepair train speech` rebuilds it."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from services.cli.train_cmd import speech_corpus
from services.dialog import speech_model
from services.dialog.audio import RecognitionError
from services.dialog.speech_grammar import answer_grammar
from services.dialog.speech_lm import words_of

REBUILD = ("the dialog's speech model is older than the grounder's corpus or the answer "
           "phrases: run `specrepair train speech` and commit services/dialog/data/speech/")
FILES = (speech_model.LM_NAME, speech_model.DICT_NAME, speech_model.MANIFEST_NAME,
         speech_model.LEXICON_NAME)


def test_the_packaged_speech_model_is_built_from_the_corpus_as_it_is():
    texts, parses = speech_corpus()
    assert speech_model.model_is_current(texts, parses), REBUILD


def test_a_model_built_from_another_corpus_is_not_current(tmp_path):
    texts, parses = speech_corpus()
    speech_model.build_model(texts[:40], parses[:40], tmp_path)
    assert speech_model.model_is_current(texts[:40], parses[:40], tmp_path)
    assert not speech_model.model_is_current(texts, parses, tmp_path)
    # the same texts with other parses: the which-words differ
    assert not speech_model.model_is_current(texts[:40], parses[40:80], tmp_path)


def test_the_packaged_model_covers_every_corpus_word_and_answer():
    manifest = json.loads((speech_model.MODEL_DIR / speech_model.MANIFEST_NAME).read_text())
    vocabulary = set(manifest["vocabulary"])
    fixed = manifest["corrected"]
    texts, _ = speech_corpus()
    corpus_words = {fixed.get(w, w) for t in texts for w in words_of(t)}
    assert corpus_words <= vocabulary, REBUILD
    dictionary = (speech_model.MODEL_DIR / speech_model.DICT_NAME).read_text()
    assert {line.split()[0].split("(")[0] for line in dictionary.splitlines()} == vocabulary
    grammar = answer_grammar(vocabulary)
    for phrase in ("yes", "no it won't", "i don't know", "of course not"):
        assert f"| {phrase} |" in grammar or f"= {phrase} |" in grammar


def test_train_speech_writes_the_packaged_model_again(tmp_path):
    # in a process of its own with another string hash seed: the build is the same every time
    run = subprocess.run([sys.executable, "-m", "services.cli", "train", "speech", "--out",
                          str(tmp_path / "speech")], capture_output=True, text=True, timeout=120,
                         env=dict(os.environ, PYTHONHASHSEED="12345"))
    assert run.returncode == 0, run.stderr
    texts, parses = speech_corpus()
    assert speech_model.model_is_current(texts, parses, tmp_path / "speech")
    for name in FILES:
        assert (tmp_path / "speech" / name).read_text() == \
            (speech_model.MODEL_DIR / name).read_text(), REBUILD


def test_the_dialog_reads_no_file_of_the_grounder():
    # a service reading another's files is a hidden edge: the corpus reaches the dialog only
    # through `specrepair train speech`
    dialog = Path(speech_model.__file__).parent
    for path in sorted(dialog.glob("*.py")):
        text = path.read_text(encoding="utf-8")
        assert "corpus.jsonl" not in text and '/ "grounder"' not in text, path


@pytest.mark.parametrize("frame", speech_model.REQUEST_FRAMES)
def test_the_grounder_reads_every_way_of_asking_as_the_bare_instruction(frame):
    from services.grounder.core import ground
    from services.grounder.corpus import corpus_scene
    scene = corpus_scene("sorting-01")
    bare = ground("put the blue cube in the left bin", scene)
    asked = ground(f"{frame} put the blue cube in the left bin", scene)
    assert not asked.problems and not asked.clarifications
    assert [f.formula for f in asked.formulas] == [f.formula for f in bare.formulas]


# --- what people say besides the corpus (data/phrasings.txt) ---------------------------------

UNKNOWN = re.compile(r"don't know (?:the word|what) '([^']+)'")


@pytest.mark.parametrize("scene,said", speech_model.phrasings())
def test_the_grounder_knows_every_word_of_each_phrasing(scene, said):
    from services.grounder.core import ground
    from services.grounder.corpus import corpus_scene
    result = ground(said, corpus_scene(scene))
    assert not [p for p in result.problems if UNKNOWN.search(p)], result.problems
    assert result.formulas or result.problems or result.nothing_to_do


def test_no_phrasing_is_a_corpus_instruction():
    # the speech bench holds a scene's instructions out of the model it hears them with
    texts, _ = speech_corpus()
    corpus = {tuple(words_of(t)) for t in texts}
    assert not [s for _, s in speech_model.phrasings() if tuple(words_of(s)) in corpus]


def test_a_phrasing_line_without_its_scene_is_a_one_line_error(tmp_path):
    path = tmp_path / "phrasings.txt"
    path.write_text("# fine\nsorting-02 | put the red cube in the left bin\nput it there\n")
    with pytest.raises(RecognitionError, match=r"phrasings.txt:3: not 'scene \| what is said'"):
        speech_model.phrasings(path)


def _documented_examples() -> list[tuple[str, str]]:
    """(scene, what you say) of every example table row in docs/what-you-can-say.md."""
    doc = Path(__file__).resolve().parents[1] / "docs" / "what-you-can-say.md"
    rows = re.findall(r"^\| (.+?) \| `([a-z]+-\d+)` \|", doc.read_text(encoding="utf-8"), re.M)
    return [(scene, said) for said, scene in rows]


def test_every_documented_example_can_be_said_aloud():
    # every word of them the grounder knows is a word the speech model hears ("scratch that",
    # "whichever", "see" were not); the words it is shown not to know ("frobnicate") are not
    from services.grounder.core import ground
    from services.grounder.corpus import corpus_scene
    manifest = json.loads((speech_model.MODEL_DIR / speech_model.MANIFEST_NAME).read_text())
    vocabulary = set(manifest["vocabulary"])
    examples = _documented_examples()
    assert len(examples) > 50
    missing = {}
    for scene, said in examples:
        unknown = {w for p in ground(said, corpus_scene(scene)).problems
                   for w in UNKNOWN.findall(p)}
        words = {w for w in words_of(said.replace("…", " ")) if w not in unknown}
        if words - vocabulary:
            missing[said] = sorted(words - vocabulary)
    assert not missing, REBUILD if missing else ""


DEV_SETS = Path(__file__).resolve().parents[1] / ".." / "shared"


@pytest.mark.skipif(not (DEV_SETS / "hard-dev").is_dir(), reason="no development sets here")
def test_no_phrasing_is_near_a_development_set_sentence():
    # measured on them, never learned from their sentences: by the grounder's near-duplicate
    # rule (the bigrams shared over the bigrams of either)
    from services.grounder.corpus import CorpusEntry
    from services.grounder.evaluation import NEAR_DUPLICATE, _bigrams

    def grams(text):
        return _bigrams(CorpusEntry(id="", scene="", task="", text=text, parse=[], mentions=[],
                                    scopes=[], nodes=[]))
    dev = [grams(json.loads(line)["text"]) for name in ("hard-dev", "crowd-dev")
           for f in (DEV_SETS / name).glob("*.jsonl") for line in f.read_text().splitlines()]
    assert dev
    near = [said for _, said in speech_model.phrasings()
            if any(len(grams(said) & d) / len(grams(said) | d) >= NEAR_DUPLICATE for d in dev)]
    assert not near
