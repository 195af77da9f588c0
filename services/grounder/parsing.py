"""Text to parse trees: tokens, tags, sentences, and the cheapest tree of each sentence."""

from __future__ import annotations

from dataclasses import dataclass

from services.grounder.cyk import Node, parse
from services.grounder.tagger import Token, split_sentences, tag, tokenize


@dataclass
class Parsed:
    tokens: list[Token]
    trees: list[Node]

    def bracketed(self) -> list[str]:
        return [tree.bracketed() for tree in self.trees]


def parse_text(text: str) -> Parsed:
    """Tokenize, tag and parse a whole instruction, sentence by sentence."""
    tokens = tag(tokenize(text))
    trees = [parse(sentence)[0] for sentence in split_sentences(tokens)]
    return Parsed(tokens, trees)


def maximal(node: Node, parents: dict[int, Node], label: str) -> bool:
    """Whether ``node`` has ``label`` and its parent does not (a whole NP, a whole clause)."""
    parent = parents.get(id(node))
    return node.label == label and (parent is None or parent.label != label)
