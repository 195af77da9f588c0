"""The annotated instruction corpus as the grounder reads it: its entries and their loading.

``data/corpus.jsonl`` holds one annotated instruction a line (``CorpusEntry``): its scene, its
parse, the objects its noun phrases mention, the scopes it plays out to and the gold symbols of
every phrase. It is built from the hand-written source by ``corpus_build.py``; this module only
reads it, so everything that learns from or evaluates on the corpus depends on this leaf alone.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import msgspec

from common.scenes import Scene, load_scene

DATA = "data"
CORPUS_FILE = "corpus.jsonl"
# Scenes written for the corpus only (rows and stacks, several cubes of a colour), by name;
# a corpus entry's scene is a built-in scene or one of these.
SCENES_DIR = "scenes"


def data_path(name: str) -> Path:
    return Path(str(resources.files("services.grounder") / DATA / name))


def corpus_scene(name: str) -> Scene:
    """The scene of a corpus entry: a built-in scene, or a corpus scene in data/scenes/."""
    own = data_path(SCENES_DIR) / f"{name}.json"
    if "/" not in name and own.is_file():
        return load_scene(str(own))
    return load_scene(name)


def corpus_scene_names() -> list[str]:
    return sorted(p.stem for p in data_path(SCENES_DIR).glob("*.json"))


class NodeAnnotation(msgspec.Struct, frozen=True):
    label: str
    start: int
    end: int
    symbols: list[list[str]]


class Mention(msgspec.Struct, frozen=True):
    start: int
    end: int
    objects: list[str]
    words: str


class CorpusEntry(msgspec.Struct, frozen=True, kw_only=True):
    """One annotated instruction of ``corpus.jsonl``."""

    id: str
    scene: str
    task: str
    text: str
    parse: list[str]
    mentions: list[Mention]
    scopes: list[list[str]]
    nodes: list[NodeAnnotation]
    # A mistake (a color the scene does not have...): what the robot must say, and no steps.
    problems: list[str] = []
    # What the user said, when the grammar reads other words (``meaning.read``: "do not touch
    # the green block. set ..." is read as "set ..."); ``text`` is then the reading, which the
    # parse, mentions and nodes are of. Empty when the two are the same.
    said: str = ""


_entry_decoder = msgspec.json.Decoder(CorpusEntry)


def load_corpus(path: Path | None = None) -> list[CorpusEntry]:
    path = path or data_path(CORPUS_FILE)
    return [_entry_decoder.decode(line) for line in path.read_bytes().splitlines() if line.strip()]


def gold_of(entry: CorpusEntry) -> dict[tuple[str, int, int], frozenset]:
    return {(n.label, n.start, n.end): frozenset(tuple(s) for s in n.symbols)
            for n in entry.nodes}
