"""A picking verb with a destination means carrying: "take the blue cube to the right bin".

The grammar gives the verbs of picking ("take", "get", "grab") an object and no destination, so
a destination after one is parsed as part of the object ("the blue cube [to the right bin]") and
grounding it names the cube alone: the robot would pick the cube up and forget where it was to
go. ``carry_to_destinations`` rewrites such a verb phrase, before grounding, as the user means
it: a verb of moving, its object, and the destination ("move the blue cube to the right bin").

A destination is a prepositional phrase right after the object whose prepositions are those of
motion ("to", "into", "onto", "over to"), or "in"/"inside" a bin when nothing is in any bin (so
"the block in the right bin" cannot describe where a block is). "On the red cube" stays what it
usually is, a description ("take the blue cube on the red cube").

A destination after a source ("move the blue cube from the green cube onto the red cube", "take
the red cube off the table into the left bin") is parsed as part of the source, for a noun phrase
takes a prepositional phrase ("the green cube [onto the red cube]"): nothing is onto the green
cube, and the robot would find nowhere to put the blue one, or pick it up and hold it.
``destinations_after_sources`` moves such a destination out of the source to where the verb has
it, before ``carry_to_destinations`` reads a picking verb's object.

``onto_cubes`` reads "in" a cube as "on" it where a verb of putting has it as its destination
("stack the leftmost block in the block in the center", as "on" is often heard): nothing goes
inside a cube, and without it the robot knows nowhere to put the block. "To" a cube is read as
"on" it too, and asked about first ("move the blue cube to the green cube").
"""

from __future__ import annotations

from dataclasses import replace

from services.grounder.cyk import Node
from services.grounder.lexicon import BIN_NOUNS, CUBE_NOUNS, WORD_CLASS

_TOWARDS = {"to", "into", "onto"}
_INSIDE = {"in", "inside"}
_ALSO = {"over", "up", "down", "back", "across"}   # "over to", "back into"
_FROM = {"from", "off", "of", "out"}   # "from", "off", "off of", "out of"
_CARRY_VERB = "move"   # how the features read the rewritten verb: a verb of moving


def carry_to_destinations(root: Node, bins_empty: bool) -> None:
    """Rewrite, in place, each picking verb phrase of ``root`` with a destination after its
    object as moving the object there (``bins_empty``: nothing is in any bin)."""
    for node, verb in _verb_phrases(root, "VB"):
        if WORD_CLASS.get(verb.token.canonical) != "PICK":
            continue
        thing = node.children[-1]
        if thing.label != "NP" or len(thing.children) != 2:
            continue
        head, phrase = thing.children
        if head.label == "NP" and phrase.label == "PP" and _is_destination(phrase, bins_empty):
            verb.label = "VB-PUT"
            verb.token = replace(verb.token, canonical=_CARRY_VERB, tags=["VB-PUT"])
            node.children = node.children[:-1] + [head, phrase]


def destinations_after_sources(root: Node, bins_empty: bool) -> None:
    """Move, in place, each destination the parser put inside a source phrase of ``root``
    ("from the green cube [onto the red cube]") out of it: after the source in the verb phrase
    when the source is the verb's ("move the blue cube [from ...] [onto ...]"), or after the
    object it describes ("take [the red cube from the table] [into the left bin]")."""
    for parent in list(root.walk()):
        if parent.label not in ("VP", "NP"):
            continue
        for i, source in enumerate(parent.children):
            destination = _destination_inside(source, bins_empty)
            if destination is None:
                continue
            described = source.children[-1]
            source.children[-1] = described.children[0]
            source.end = described.children[0].end
            if parent.label == "VP":
                parent.children.insert(i + 1, destination)
            else:
                inner = Node("NP", parent.start, source.end, parent.children)
                parent.children = [inner, destination]
            break


def _destination_inside(source: Node, bins_empty: bool) -> Node | None:
    """The destination at the end of ``source`` when it is a source phrase whose noun phrase
    ends in one ("from [[the table] [into the left bin]]"), else None."""
    if source.label != "PP" or len(source.children) < 2 or source.children[-1].label != "NP":
        return None
    prepositions = [c.token.canonical for c in source.children[:-1] if c.is_leaf]
    if not prepositions or any(p not in _FROM for p in prepositions) or \
            len(prepositions) != len(source.children) - 1:
        return None
    described = source.children[-1]
    if len(described.children) != 2:
        return None
    head, phrase = described.children
    if head.label != "NP" or phrase.label != "PP" or not _is_destination(phrase, bins_empty):
        return None
    return phrase


def _verb_phrases(root: Node, verb_label: str):
    """Each verb phrase of ``root`` that starts with a verb tagged ``verb_label``, with it."""
    for node in root.walk():
        if node.label == "VP" and node.children:
            verb = node.children[0]
            if verb.is_leaf and verb.label == verb_label:
                yield node, verb


def _is_destination(phrase: Node, bins_empty: bool) -> bool:
    prepositions = [c.token.canonical for c in phrase.children if c.is_leaf]
    objects = [c for c in phrase.children if not c.is_leaf]
    if not prepositions or len(objects) != 1 or objects[0].label != "NP":
        return False
    if any(p not in _TOWARDS | _INSIDE | _ALSO for p in prepositions):
        return False   # "next to", "close to": a description
    if any(p in _TOWARDS for p in prepositions):
        return True
    return (bins_empty and any(p in _INSIDE for p in prepositions)
            and _head_noun(objects[0]) in BIN_NOUNS)


def _head_noun(phrase: Node) -> str | None:
    """The noun a noun phrase is about: its first ("the bin on the right", "the block in the
    center"; places and hands are no heads)."""
    return next((leaf.token.canonical for leaf in phrase.leaves() if leaf.label == "NN"), None)


def onto_cubes(root: Node) -> list[str]:
    """Rewrite, in place, "in"/"into"/"inside" as "onto" in each destination of a verb of
    putting whose noun names a cube, and "to" too; the words of each "to" phrase so read
    ("move the blue cube to the green cube" may mean next to it: ``core`` asks first)."""
    guessed = []
    for node, _ in _verb_phrases(root, "VB-PUT"):
        for phrase in node.children[1:]:
            if phrase.label != "PP" or not phrase.children:
                continue
            preposition, *rest = phrase.children
            if (preposition.is_leaf
                    and preposition.token.canonical in ("in", "into", "inside", "to")
                    and len(rest) == 1 and rest[0].label == "NP"
                    and _head_noun(rest[0]) in CUBE_NOUNS):
                if preposition.token.canonical == "to":
                    guessed.append(" ".join(phrase.words()))
                preposition.token = replace(preposition.token, canonical="onto")
    return guessed
