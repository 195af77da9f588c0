"""Building and checking the annotated corpus: its source format, annotation conventions, checks.

The corpus is written by hand in ``data/corpus_source.txt`` (format in ``data/README.md``): each
instruction names its scene, marks every noun phrase that refers to an object with the object's
id, and lists the instruction's scopes (action, arm, object) in order. ``build`` parses every
instruction with the grammar and annotates every phrase of its tree with its symbols, by the
annotation conventions below, into ``data/corpus.jsonl`` (read by ``corpus.py``); it refuses an
instruction whose annotation does not play out to the scopes written for it, so a slip in the
source (a wrong id, a wrong arm, a mention that is not a phrase) is found when the corpus is
built, and the test suite checks every annotation against its scene again (``check_entry``).

Run ``python -m services.grounder.corpus_build`` (or ``specrepair train grounder``) to rebuild
``corpus.jsonl`` after editing the source.
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

import msgspec

from common import tasks
from services.grounder.corpus import (CORPUS_FILE, CorpusEntry, Mention, NodeAnnotation,
                                      corpus_scene, data_path, gold_of)
from services.grounder.cyk import Node
from services.grounder.lexicon import (BIN_NOUNS, COLOR_WORDS, CUBE_NOUNS, ORDINALS,
                                       RELATION_WORDS)
from services.grounder.model import GROUNDED_LABELS
from services.grounder.parsing import maximal, parse_text
from services.grounder.plan import Clause, build_steps, clause_hand, clause_scopes
from services.grounder.symbols import World, holds, task_actions
from services.grounder.training import gold_order

SOURCE_FILE = "corpus_source.txt"
# Further source files, read after SOURCE_FILE in name order: corpus_source_<topic>.txt.
SOURCE_GLOB = "corpus_source_*.txt"

# ---- annotation conventions ------------------------------------------------------------------

HAND_NOUNS = {"hand", "arm", "gripper", "claw"}
REGION_OF_PREPOSITION = {
    "in": "into", "into": "into", "inside": "into", "within": "into", "to": "into",
    "toward": "into", "on": "on", "onto": "on", "upon": "on", "atop": "on", "above": "on",
    "over": "on", "with": "with", "using": "with", "from": "from", "off": "from", "at": "at",
    "near": "at", "beside": "at", "by": "at", "next": "at"}
PICK_VERBS = {"pick", "take", "grab", "lift", "get", "grasp", "fetch", "collect", "hold", "seize",
              "retrieve", "raise", "remove", "choose", "select", "snatch", "clutch"}
WAIT_VERBS = {"wait", "let", "stop", "keep", "open", "close"}


def _direct_words(node: Node) -> list[str]:
    return [c.token.canonical for c in node.children if c.is_leaf]


def _relations(words: list[str]) -> list[str]:
    return list(dict.fromkeys(RELATION_WORDS[w] for w in words if w in RELATION_WORDS))


def annotate_tree(root: Node, mentions: dict[tuple[int, int], list[str]], world: World,
                  gold: dict[tuple[str, int, int], frozenset]) -> None:
    """Add the gold symbols of every phrase of one sentence tree to ``gold``."""
    parents = {id(c): n for n in root.walk() for c in n.children}

    def referent(node: Node) -> list[str]:
        """The objects of the innermost mention that contains ``node``."""
        best = None
        for (start, end), ids in mentions.items():
            if start <= node.start and node.end <= end:
                if best is None or end - start < best[1] - best[0]:
                    best = (start, end, ids)
        return best[2] if best else []

    for node in root.walk():
        if node.is_leaf or node.label not in GROUNDED_LABELS:
            continue
        symbols: set = set()
        words = _direct_words(node)
        kids = [c for c in node.children if not c.is_leaf]
        kid_symbols = [gold.get((c.label, c.start, c.end), frozenset()) for c in kids]
        if node.label == "NX":
            refs = referent(node)
            types = {world.type_of(o) for o in refs}
            for w in words:
                if w in CUBE_NOUNS or w in BIN_NOUNS or w == "box" or w in HAND_NOUNS:
                    if types:
                        symbols |= {("type", t) for t in types}
                    elif w in HAND_NOUNS:
                        symbols.add(("type", "gripper"))
                    elif w in BIN_NOUNS:
                        symbols.add(("type", "bin"))
                    else:
                        symbols.add(("type", "cube"))
                if w in COLOR_WORDS and w in tasks.all_colors():
                    symbols.add(("color", w))
            symbols |= {("rel", r) for r in _relations(words)}
        elif node.label == "NP":
            span = (node.start, node.end)
            parent = parents.get(id(node))
            if span in mentions:
                symbols |= {("obj", o) for o in mentions[span]}
            elif any(c.label == "NP" for c in kids) and any(c.tag == "CC" or c.tag == ","
                                                           for c in node.children):
                for s in kid_symbols:
                    symbols |= {x for x in s if x[0] == "obj"}
            elif parent is not None and parent.label == "NP" and not any(
                    c.is_leaf and c.tag in ("CC", ",") for c in parent.children):
                # The head of a modified noun phrase ("the red cube" in "the red cube closest
                # to you") denotes every object its own words fit; the modifier narrows it.
                described = set().union(*kid_symbols) if kid_symbols else set()
                symbols |= {("obj", o) for o in described_objects(world, described)}
        elif node.label in ("NP-LOC",):
            symbols |= {("rel", r) for r in _relations(words)}
        elif node.label == "PP-LOC":
            for s in kid_symbols:
                symbols |= {x for x in s if x[0] == "rel"}
        elif node.label == "ADJP":
            inner = {x[1] for s in kid_symbols for x in s if x[0] == "rel"}
            if "center" in inner and any(w in ("closest", "nearest", "close") for w in words):
                symbols.add(("rel", "closest_to_middle"))
            else:
                symbols |= {("rel", r) for r in _relations(words)}
        elif node.label in ("PP", "PP-MNR"):
            preps = [c.token.canonical for c in node.children if c.is_leaf and c.tag in
                     ("IN", "TO", "RB")]
            region = None
            if "top" in words and "of" in words:
                region = "on"
            else:
                region = next((REGION_OF_PREPOSITION[p] for p in preps
                               if p in REGION_OF_PREPOSITION), None)
            if region is not None:
                for c, s in zip(kids, kid_symbols):
                    if c.label == "NP":
                        symbols |= {("region", region, x[1]) for x in s if x[0] == "obj"}
        elif node.label == "VP":
            symbols |= _vp_scopes(node, kids, kid_symbols, world)
            symbols |= {("action", s[1]) for s in symbols if s[0] == "scope"}
        if symbols:
            gold[(node.label, node.start, node.end)] = frozenset(symbols)


def described_objects(world: World, properties: set) -> list[str]:
    """The objects of the world that a description's type, color and relations fit."""
    types = {s[1] for s in properties if s[0] == "type"}
    colors = {s[1] for s in properties if s[0] == "color"}
    relations = [s[1] for s in properties if s[0] == "rel"]
    if not types:
        types = {"cube"} if colors else {"cube", "bin"}
    pool = [o for o in world.ids if world.type_of(o) in types
            and (not colors or world.color_of(o) in colors)]
    fitting = []
    for o in pool:
        if all(holds(world, r, o, pool) or (
                r in ("left", "right")
                and holds(world, "leftmost" if r == "left" else "rightmost", o, pool))
               for r in relations):
            fitting.append(o)
    return fitting


def _vp_scopes(node: Node, kids: list[Node], kid_symbols: list[frozenset],
               world: World) -> set:
    if node.antecedent is not None:   # a gapped clause: the verb of the clause before it
        verbs = [leaf.token.canonical for leaf in node.verb_leaves()]
    else:
        verbs = [c.token.canonical for c in node.children if c.is_leaf and c.tag == "VB"]
    verb = verbs[0] if verbs else None
    scopes: set = set()
    carried: list[str] = []
    for c, s in zip(kids, kid_symbols):
        if c.label == "VP":
            if verb in WAIT_VERBS:
                continue
            scopes |= {x for x in s if x[0] == "scope"}
            carried += [x[2] for x in s if x[0] == "scope" and x[1] == "pickup"]
        if c.label == "NP":
            carried += [x[1] for x in s if x[0] == "obj" and world.type_of(x[1]) == "cube"]
    if verb in WAIT_VERBS:
        return set()
    destinations: list[str] = []
    for c, s in zip(kids, kid_symbols):
        if c.label == "PP":
            for x in s:
                if x[0] != "region" or world.type_of(x[2]) == "gripper":
                    continue
                if x[1] == "into" or (x[1] in ("on", "at") and verb not in PICK_VERBS):
                    destinations.append(x[2])
        elif (c.label == "PP-LOC" and verb not in PICK_VERBS
              and tasks.get(world.task).releases_onto("bin")):
            for x in s:
                if x[0] == "rel" and x[1] in ("left", "right"):
                    destinations.append(world.scene.bin_on_side(x[1]).id)
    if verb is not None or destinations:
        scopes |= {("scope", "pickup", c) for c in carried}
    for d in destinations:
        if d in carried:
            continue
        scopes.add(("scope", "drop" if world.type_of(d) == "bin" else "stack", d))
    return scopes


# ---- the source format -----------------------------------------------------------------------

_MENTION_END = re.compile(r"\]\(([a-z0-9_+]+)\)")


@dataclass
class SourceEntry:
    id: str
    scene: str
    text: str                       # the instruction as typed (brackets removed)
    mentions: list[tuple[int, int, list[str]]]   # token spans and their objects
    scopes: list[tuple[str, str, str]]           # (action, arm, object) as written
    line: int = 0
    problems: list[str] = field(default_factory=list)   # a mistake: what the robot must say
    said: str = ""   # with a '>' line: what the user said; ``text`` is then the reading


def _strip_mentions(line: str, count: int, number: int
                    ) -> tuple[str, list[tuple[int, int, list[str]]], int]:
    """The line without its ``[words](id)`` marks, the marks' token spans (nested marks
    allowed: ``[the cube on [the red one](cube_red_1)](cube_blue_1)``), and the token count."""
    from services.grounder.tagger import tokenize
    clean: list[str] = []
    mentions: list[tuple[int, int, list[str]]] = []
    opened: list[int] = []
    buffer, i = "", 0

    def flush() -> int:
        nonlocal buffer
        clean.append(buffer)
        n = len(tokenize(buffer))
        buffer = ""
        return n

    while i < len(line):
        char = line[i]
        if char == "[":
            count += flush()
            opened.append(count)
            i += 1
            continue
        if char == "]" and opened:
            match = _MENTION_END.match(line, i)
            if match is None:
                raise ValueError(f"line {number}: ']' without '(object_id)' after it")
            count += flush()
            mentions.append((opened.pop(), count, match.group(1).split("+")))
            i = match.end()
            continue
        buffer += char
        i += 1
    count += flush()
    if opened:
        raise ValueError(f"line {number}: a '[' is never closed")
    return "".join(clean), mentions, count


def parse_source(text: str) -> list[SourceEntry]:
    """The entries of a corpus source file (see data/README.md)."""
    entries: list[SourceEntry] = []
    header: tuple[str, str, int] | None = None
    pending: SourceEntry | None = None
    problems: list[str] = []
    for number, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if line.startswith("@"):
            scene, _, ident = line[1:].partition("|")
            header = (scene.strip(), ident.strip(), number)
            pending, problems = None, []
            continue
        if line.startswith("!"):
            problems.append(line[1:].strip())
            continue
        if line.startswith("="):
            if pending is None:
                raise ValueError(f"line {number}: scopes without an instruction")
            scopes = []
            for item in line[1:].split(";"):
                if item.strip():
                    action, arm, obj = item.split()
                    scopes.append((action, arm, obj))
            pending.scopes = scopes
            pending.problems = problems
            entries.append(pending)
            pending, header, problems = None, None, []
            continue
        if header is None:
            raise ValueError(f"line {number}: instruction without an '@ scene | id' header")
        if line.startswith(">"):
            # the reading of what was said (meaning.read), marked; what was said is unmarked
            if pending is None or pending.said or pending.mentions:
                raise ValueError(f"line {number}: a '>' reading needs the unmarked words said "
                                 f"before it, once")
            clean, mentions, _ = _strip_mentions(line[1:].strip(), 0, number)
            pending.said, pending.text, pending.mentions = pending.text, clean, mentions
            continue
        start = 0 if pending is None else _token_count(pending.text)
        clean, mentions, _ = _strip_mentions(line, start, number)
        if pending is None:
            pending = SourceEntry(header[1], header[0], clean, mentions, [], header[2])
        else:
            pending.text += " " + clean
            pending.mentions += mentions
    return entries


def _token_count(text: str) -> int:
    from services.grounder.tagger import tokenize
    return len(tokenize(text))


# ---- annotating and building -----------------------------------------------------------------

@dataclass
class Annotation:
    entry: CorpusEntry
    problems: list[str] = field(default_factory=list)


def gold_clauses(trees: list[Node], gold: dict, world: World) -> list[Clause]:
    """The clauses of the annotated trees (maximal VPs), with their ordered scopes and hand."""
    clauses: list[Clause] = []
    for root in trees:
        parents = {id(c): n for n in root.walk() for c in n.children}
        orders: dict[int, tuple] = {}
        for node in root.walk():
            if node.is_leaf:
                continue
            symbols = gold.get((node.label, node.start, node.end), frozenset())
            orders[id(node)] = gold_order(symbols, node.children, orders)
            if maximal(node, parents, "VP"):
                hand = clause_hand(node, lambda n: gold.get((n.label, n.start, n.end), ()))
                words = " ".join(leaf.token.text for leaf in node.leaves())
                clauses.append(Clause(clause_scopes(symbols, orders[id(node)]), hand, words,
                                      (node.start, node.end)))
    return clauses


def annotate(source: SourceEntry) -> Annotation:
    """Parse and annotate one source entry; ``problems`` lists what does not check out."""
    scene = corpus_scene(source.scene)
    world = World(scene)
    parsed = parse_text(source.text)
    problems: list[str] = []
    mentions = {(s, e): ids for s, e, ids in source.mentions}
    words = [t.text for t in parsed.tokens]
    for (s, e), ids in mentions.items():
        for o in ids:
            if o not in world.ids:
                problems.append(f"mention {' '.join(words[s:e])!r}: no object {o!r} in {scene.name}")
    nodes = {(n.start, n.end) for tree in parsed.trees for n in tree.walk()
             if not n.is_leaf and n.label == "NP"}
    for (s, e) in mentions:
        if (s, e) not in nodes:
            problems.append(f"mention {' '.join(words[s:e])!r} [{s},{e}) is not a noun phrase "
                            f"of the parse")
    gold: dict[tuple[str, int, int], frozenset] = {}
    if source.problems and source.scopes:
        problems.append("a mistake ('!' lines) grounds to no steps: its '=' line must be empty")
    if not problems and source.problems:
        from services.grounder.core import analyze   # the mistake must be said, not acted on
        said = analyze(source.text, scene).problems
        for expected in source.problems:
            if not any(expected in p for p in said):
                problems.append(f"expected the problem {expected!r}; the grounder says {said}")
    elif not problems:
        for tree in parsed.trees:
            annotate_tree(tree, mentions, world, gold)
        steps = build_steps(gold_clauses(parsed.trees, gold, world), world)
        derived = [(s.action, s.arm, s.object) for s in steps]
        if derived != [tuple(x) for x in source.scopes]:
            problems.append(f"scopes written {source.scopes} but the annotation plays out to "
                            f"{derived}")
    entry = CorpusEntry(
        id=source.id, scene=source.scene, task=scene.task, text=source.text,
        parse=parsed.bracketed(),
        mentions=[Mention(s, e, ids, " ".join(words[s:e])) for s, e, ids in source.mentions],
        scopes=[list(x) for x in source.scopes],
        nodes=[NodeAnnotation(label, s, e, sorted([list(x) for x in symbols]))
               for (label, s, e), symbols in sorted(gold.items(), key=lambda kv: kv[0][1:])],
        problems=list(source.problems), said=source.said)
    return Annotation(entry, problems)


def source_files() -> list[Path]:
    """The corpus source files: corpus_source.txt, then corpus_source_*.txt by name."""
    return [data_path(SOURCE_FILE)] + sorted(data_path(".").glob(SOURCE_GLOB))


def build(source_path: Path | None = None, out_path: Path | None = None) -> list[Annotation]:
    """Annotate the whole source; write corpus.jsonl if every entry checks out."""
    sources = [source_path] if source_path else source_files()
    out_path = out_path or data_path(CORPUS_FILE)
    annotations = [annotate(e) for path in sources for e in parse_source(path.read_text())]
    ids = [a.entry.id for a in annotations]
    duplicates = {i for i in ids if ids.count(i) > 1}
    for a in annotations:
        if a.entry.id in duplicates:
            a.problems.append(f"duplicate id {a.entry.id}")
    if not any(a.problems for a in annotations):
        encoder = msgspec.json.Encoder()
        out_path.write_bytes(b"".join(encoder.encode(a.entry) + b"\n" for a in annotations))
    return annotations


# ---- checking the built corpus ---------------------------------------------------------------

def check_entry(entry: CorpusEntry) -> list[str]:
    """Everything that should hold of one annotation in its scene; [] when it all does."""
    problems: list[str] = []
    scene = corpus_scene(entry.scene)
    world = World(scene)
    if entry.task != scene.task:
        problems.append(f"task {entry.task} but scene {scene.name} is {scene.task}")
    parsed = parse_text(entry.text)
    if parsed.bracketed() != entry.parse:
        problems.append("the grammar now parses the text differently from the stored parse "
                        "(rebuild the corpus)")
    for m in entry.mentions:
        for o in m.objects:
            if o not in world.ids:
                problems.append(f"{m.words!r}: no object {o} in {scene.name}")
                continue
            if o not in world.objects:
                continue
            obj = world.objects[o]
            # the mention's own words: a nested mention ("the cube on top of [the blue one]")
            # describes its own object
            inner = [n for n in entry.mentions if n is not m and m.start <= n.start
                     and n.end <= m.end]
            words = [t.word for t in parsed.tokens[m.start:m.end]
                     if not any(n.start <= t.index < n.end for n in inner)]
            colors = [w for w in words if w in COLOR_WORDS]
            if colors and obj.color not in colors:
                problems.append(f"{m.words!r} names {colors} but {o} is {obj.color}")
            if any(w in CUBE_NOUNS or w.rstrip("s") in CUBE_NOUNS for w in words) \
                    and obj.type != "cube":
                problems.append(f"{m.words!r} names a cube but {o} is a {obj.type}")
            if any(w in BIN_NOUNS or w.rstrip("s") in BIN_NOUNS for w in words) \
                    and obj.type != "bin":
                problems.append(f"{m.words!r} names a bin but {o} is a {obj.type}")
    gold = gold_of(entry)
    for (label, s, e), symbols in gold.items():
        for symbol in symbols:
            if symbol[0] in ("obj", "region", "scope") and symbol[-1] not in world.ids:
                problems.append(f"{label} [{s},{e}): {symbol} names no object of {scene.name}")
            if symbol[0] == "scope":
                otype = world.type_of(symbol[2])
                want = {"pickup": "cube", "drop": "bin", "stack": "cube"}[symbol[1]]
                if otype != want:
                    problems.append(f"{label} [{s},{e}): {symbol[1]} of a {otype}")
                if symbol[1] not in task_actions(world):
                    problems.append(f"{label} [{s},{e}): a {symbol[1]} in the {scene.task} "
                                    f"task, which has only {task_actions(world)}")
    # Relations written in a mention must hold of its object in the scene's geometry.
    for tree in parsed.trees:
        for node in tree.walk():
            if node.is_leaf or node.label != "NP":
                continue
            symbols = gold.get(("NP", node.start, node.end), frozenset())
            objs = [s[1] for s in symbols if s[0] == "obj"]
            if len(objs) != 1 or any(leaf.token.canonical in ORDINALS for leaf in node.leaves()):
                continue   # an ordinal's side word says where it counts from, not where it is
            obj = objs[0]
            otype = world.type_of(obj)
            color = world.color_of(obj)
            # a relation measured from another object ("closest to the right bin") is the
            # model's geometry to judge, not an absolute one
            child_symbols = [s for child in node.children
                             if not any(n.label == "NP" for n in child.walk() if n is not child)
                             for s in gold.get((child.label, child.start, child.end), frozenset())]
            named_color = any(w in COLOR_WORDS for w in node.words())
            pool = [i for i in world.ids if world.type_of(i) == otype
                    and (not named_color or world.color_of(i) == color)]
            for sym in child_symbols:
                if sym[0] != "rel":
                    continue
                rel = sym[1]
                ok = holds(world, rel, obj, pool) or (
                    rel in ("left", "right")
                    and holds(world, "leftmost" if rel == "left" else "rightmost", obj, pool))
                if not ok:
                    problems.append(f"{' '.join(node.words())!r}: {rel} does not hold of "
                                    f"{obj} in {scene.name}")
    steps = build_steps(gold_clauses(parsed.trees, gold, world), world)
    derived = [[s.action, s.arm, s.object] for s in steps]
    if derived != entry.scopes:
        problems.append(f"scopes {entry.scopes} but the annotation plays out to {derived}")
    return problems


def main(argv: list[str] | None = None) -> int:
    annotations = build()
    bad = [a for a in annotations if a.problems]
    for a in bad:
        for p in a.problems:
            print(f"{a.entry.id} ({a.entry.scene}): {p}\n    {a.entry.text}\n    "
                  f"{' '.join(a.entry.parse)}", file=sys.stderr)
    print(f"{len(annotations)} instructions, {len(bad)} with problems"
          + ("" if bad else f"; wrote {data_path(CORPUS_FILE)}"))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())