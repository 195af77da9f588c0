"""The speech model: what it is built from, building it, and loading it.

``specrepair train speech`` builds it from the instructions of the grounder's corpus (their texts
and parse trees, handed over by the command line: the dialog never reads the grounder's files),
what people say besides them (``data/phrasings.txt``: the constructs the grounder reads by
rule, in words no corpus instruction has) and the phrases below, into ``data/speech/``: a trigram model of what people say to the robot and
the pronunciations of exactly those words (``speech_lm``), and the words answers to a
which-question are made of, with their Penn Treebank tags (``which_words.json``). A test checks
that the packaged files are current with the corpus.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from services.dialog import answers, speech_lm
from services.dialog.audio import RecognitionError

MODEL_DIR = Path(__file__).parent / "data" / "speech"
# What people say besides the corpus, "scene | words" a line (the file's header says why).
PHRASINGS_FILE = Path(__file__).parent / "data" / "phrasings.txt"
LM_NAME, DICT_NAME, MANIFEST_NAME = "instructions.lm", "words.dict", "model.json"
# The words of answers to a which-question, with their tags (built from the corpus's parses).
LEXICON_NAME = "which_words.json"

# The answers people give to a yes/no question as they say them (the classifier's phrases in
# ``answers`` are written without apostrophes; the builder restores them).
ANSWER_PHRASES = (
    "yes", "yeah", "yep", "yup", "sure", "of course", "it will", "yes it will", "yes please",
    "okay", "ok", "absolutely", "certainly", "definitely", "correct", "i think so", "it does",
    "no", "nope", "nah", "it won't", "it will not", "i will not", "i won't", "of course not",
    "no way", "never", "no it won't", "no it will not", "definitely not", "not really",
    "maybe", "i don't know", "not sure", "yes it does", "no it doesn't", "it doesn't",
    "yes it can", "no it can't", "sure it will", "no it will not",
)
# Calling the task off when asked which object was meant (services.dialog.answers.cancels).
CANCEL_PHRASES = ("never mind", "forget it", "cancel", "nothing", "neither", "none of them",
                  "neither of them", "stop")
# The ways people ask for something before saying what (the grounder reads each as the bare
# instruction; a test checks it): each goes before a few corpus instructions in the language
# model, so that a way of asking no sentence of a scene used is heard all the same.
REQUEST_FRAMES = (
    "please", "now", "okay", "robot", "could you", "can you", "would you", "will you",
    "can you please", "could you please", "would you please", "please would you",
    "i want you to", "i need you to", "i'd like you to", "i would like you to",
    "you need to", "you should", "go ahead and", "let's", "would you mind",
    "it would be great if you could", "would you be so kind as to", "try to",
)

# A word of the corpus is in the grammar when this many instructions use it: rarer words (typos,
# one-off synonyms) make a grammar this loose that the decoder hears them everywhere.
MIN_INSTRUCTIONS = 4


# --- what the model is built from --------------------------------------------------------------

def answer_phrases() -> list[str]:
    """Every answer phrase the dialog understands, as spoken: ours and the classifier's."""
    phrases = list(ANSWER_PHRASES)
    for phrase in answers.YES_PHRASES + answers.NO_PHRASES + answers.HEDGES:
        if phrase not in phrases:
            phrases.append(phrase)
    return phrases


def spoken_phrases() -> list[str]:
    """What the trigram model learns besides the instructions: the answer phrases and the ways
    of calling a task off when asked which object was meant (ours, then the classifier's in
    sorted order, so that the model is built the same every time)."""
    phrases = answer_phrases()
    for phrase in CANCEL_PHRASES + tuple(sorted(answers.CANCEL_PHRASES)):
        if phrase not in phrases:
            phrases.append(phrase)
    return phrases


def phrasings(path: Path = PHRASINGS_FILE) -> list[tuple[str, str]]:
    """``(scene, words)`` of each phrasing people say besides the corpus's instructions."""
    out = []
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        scene, bar, words = line.partition("|")
        if not bar or not scene.strip() or not words.strip():
            raise RecognitionError(f"{path}:{number}: not 'scene | what is said': {line!r}")
        out.append((scene.strip(), words.strip()))
    return out


def _utterances(instructions: Sequence[str]) -> list[str]:
    """What the trigram model learns as instructions: the corpus's and the phrasings."""
    return list(instructions) + [words for _, words in phrasings()]


def tagged_lexicon(parses: Iterable[Sequence[str]],
                   min_instructions: int = MIN_INSTRUCTIONS) -> dict[str, list[str]]:
    """Word -> Penn Treebank tags as the parse trees of annotated instructions use them (their
    leaves ``(TAG word)``; one list of trees per instruction), for the words at least
    ``min_instructions`` instructions use."""
    lexicon: dict[str, list[str]] = {}
    used: dict[str, int] = {}
    for trees in parses:
        seen: set[str] = set()
        for tree in trees:
            for tag, word in re.findall(r"\(([A-Z$]+) ([^()\s]+)\)", str(tree)):
                word = word.lower()
                seen.add(word)
                if tag not in lexicon.setdefault(word, []):
                    lexicon[word].append(tag)
        for word in seen:
            used[word] = used.get(word, 0) + 1
    return {w: tags for w, tags in sorted(lexicon.items())
            if used.get(w, 0) >= min_instructions}


def build_model(instructions: Sequence[str], parses: Iterable[Sequence[str]],
                out_dir: Path = MODEL_DIR) -> dict:
    """Build the speech model from ``instructions``, their parse trees ``parses``, the
    phrasings and the spoken phrases (answers, calling it off) and write it to ``out_dir``; the
    manifest is returned (its "instructions" count the phrasings too)."""
    model = speech_lm.build(_utterances(instructions), spoken_phrases(), cmudict_text(),
                            REQUEST_FRAMES)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / LM_NAME).write_text(model.arpa)
    (out_dir / DICT_NAME).write_text(model.dictionary)
    (out_dir / MANIFEST_NAME).write_text(json.dumps(model.manifest, indent=1) + "\n")
    (out_dir / LEXICON_NAME).write_text(_lexicon_text(tagged_lexicon(parses)))
    return model.manifest


def _lexicon_text(lexicon: dict[str, list[str]]) -> str:
    return json.dumps({"min_instructions": MIN_INSTRUCTIONS, "words": lexicon},
                      indent=1) + "\n"


def model_is_current(instructions: Sequence[str], parses: Iterable[Sequence[str]],
                     model_dir: Path = MODEL_DIR) -> bool:
    """Whether the model in ``model_dir`` was built from exactly these inputs."""
    try:
        manifest = json.loads((model_dir / MANIFEST_NAME).read_text())
        lexicon = (model_dir / LEXICON_NAME).read_text()
    except (OSError, ValueError):
        return False
    return manifest.get("inputs_sha256") == speech_lm.inputs_hash(
        _utterances(instructions), spoken_phrases(), REQUEST_FRAMES) and \
        lexicon == _lexicon_text(tagged_lexicon(parses))


def acoustic_model() -> Path:
    """The US English acoustic model of pocketsphinx's wheel."""
    import pocketsphinx
    return Path(pocketsphinx.get_model_path()) / "en-us"


CMN_MODES = ("batch", "live", "none")


def feature_params(directory: Path, *, cmn: str) -> Path:
    """The acoustic model's feature parameters with cepstral mean normalisation ``cmn``,
    written to ``directory``; the file's path."""
    if cmn not in CMN_MODES:
        raise RecognitionError(f"cmn must be one of {', '.join(CMN_MODES)}, not {cmn!r}")
    lines = (acoustic_model() / "en-us" / "feat.params").read_text().splitlines()
    kept = [line for line in lines if line.split()[:1] != ["-cmn"]]
    path = directory / "feat.params"
    path.write_text("\n".join([*kept, f"-cmn {cmn}"]) + "\n")
    return path


def cmudict_text() -> str:
    """The CMU pronouncing dictionary of the acoustic model."""
    return (acoustic_model() / "cmudict-en-us.dict").read_text()


# --- the packaged model ------------------------------------------------------------------------

@dataclass
class SpeechModel:
    """A built speech model's files: the n-gram model (and read back), the pronunciations,
    the manifest, and the tagged words of answers to a which-question."""
    lm: Path
    dictionary: Path
    arpa: speech_lm.ArpaModel
    manifest: dict = field(default_factory=dict)
    which_lexicon: dict[str, list[str]] = field(default_factory=dict)


def load_model(model_dir: Path = MODEL_DIR) -> SpeechModel:
    """The packaged speech model's files, its n-gram model and its which-words read back."""
    try:
        manifest = json.loads((model_dir / MANIFEST_NAME).read_text())
        arpa = speech_lm.ArpaModel((model_dir / LM_NAME).read_text())
        lexicon = json.loads((model_dir / LEXICON_NAME).read_text())["words"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise RecognitionError(f"no speech model in {model_dir} ({exc}); build it with "
                               f"`specrepair train speech`") from None
    dictionary = model_dir / DICT_NAME
    if not dictionary.is_file():
        raise RecognitionError(f"the speech model lacks {dictionary}; build it with "
                               f"`specrepair train speech`")
    return SpeechModel(model_dir / LM_NAME, dictionary, arpa, manifest, lexicon)
