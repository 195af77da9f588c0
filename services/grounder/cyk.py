"""A CYK parser over the grammar: the cheapest tree of a tagged sentence, robust to leftovers.

Cells hold, for every label, the cheapest way to build it over that span (Viterbi CYK with a unary
closure). A sentence the grammar cannot cover is parsed again with the absorbing rules of
``grammar.ROBUST_RULES``; if that fails too, the sentence becomes a fragment: the cheapest
sequence of whole phrases and single words that covers it, so grounding still sees every word.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from services.grounder.grammar import (GAPPED_LABELS, GRAMMAR, ROBUST_GRAMMAR, VISIBLE_LABEL,
                                       Grammar)
from services.grounder.lexicon import base_tag
from services.grounder.tagger import Token

# Lexical cost of a word's second, third... tag: the lexicon lists the usual tag first.
_TAG_RANK_COST = 0.2
_FRAGMENT_WORD_COST = 4.0
_FRAGMENT_LABELS = ("S", "VP", "NP", "PP", "PP-MNR", "PP-LOC", "NP-LOC", "ADJP")


@dataclass
class Node:
    """A node of a parse tree. Leaves are preterminals: ``label`` is the tag, ``token`` the word."""

    label: str
    start: int
    end: int
    children: list["Node"] = field(default_factory=list)
    token: Token | None = None
    # A gapped clause ("and the blue cube in the right bin"): the clause whose verb it shares.
    antecedent: "Node | None" = field(default=None, repr=False, compare=False)
    gapped: bool = False

    @property
    def is_leaf(self) -> bool:
        return self.token is not None

    @property
    def tag(self) -> str:
        """The Penn Treebank label of this node (the grammar's subtype stripped)."""
        return base_tag(self.label) if self.is_leaf else self.label

    def verb_leaves(self) -> list["Node"]:
        """The verbs of a clause: its own, those of the verb phrase inside it, or for a gapped
        clause those of its antecedent."""
        if self.antecedent is not None:
            return self.antecedent.verb_leaves()
        own = [c for c in self.children if c.is_leaf and c.tag == "VB"]
        if own:
            return own
        for child in self.children:
            if child.label == "VP" and (inner := child.verb_leaves()):
                return inner
        return []

    def leaves(self) -> list["Node"]:
        if self.is_leaf:
            return [self]
        return [leaf for child in self.children for leaf in child.leaves()]

    def words(self) -> list[str]:
        return [leaf.token.word for leaf in self.leaves()]

    def walk(self):
        """Every node, children before parents (the order the DCG grounds them in)."""
        for child in self.children:
            yield from child.walk()
        yield self

    def bracketed(self) -> str:
        """Penn Treebank bracketing, e.g. ``(VP (VB pick) (PRT (RP up)) (NP ...))``."""
        if self.is_leaf:
            return f"({self.tag} {self.token.text})"
        return f"({self.label} {' '.join(c.bracketed() for c in self.children)})"


Cell = dict[str, tuple[float, tuple]]


def _close_unary(cell: Cell, grammar: Grammar) -> None:
    """Add every label reachable by unary rules, keeping the cheapest derivation."""
    agenda = list(cell)
    while agenda:
        label = agenda.pop()
        cost = cell[label][0]
        for parent, rule_cost in grammar.unary.get(label, ()):
            total = cost + rule_cost
            if parent not in cell or total < cell[parent][0] - 1e-12:
                cell[parent] = (total, ("unary", label))
                agenda.append(parent)


def _chart(tokens: list[Token], grammar: Grammar) -> list[list[Cell]]:
    n = len(tokens)
    chart: list[list[Cell]] = [[{} for _ in range(n + 1)] for _ in range(n + 1)]
    for i, token in enumerate(tokens):
        cell = chart[i][i + 1]
        for rank, tag in enumerate(token.tags):
            cell[tag] = (rank * _TAG_RANK_COST, ("lex", tag))
        _close_unary(cell, grammar)
    binary = grammar.binary
    for width in range(2, n + 1):
        for i in range(0, n - width + 1):
            j = i + width
            cell = chart[i][j]
            for k in range(i + 1, j):
                left, right = chart[i][k], chart[k][j]
                if not left or not right:
                    continue
                for b, (cost_b, _) in left.items():
                    if b not in grammar.left_labels:
                        continue
                    for c, (cost_c, _) in right.items():
                        rules = binary.get((b, c))
                        if rules is None:
                            continue
                        base = cost_b + cost_c
                        for a, rule_cost in rules:
                            total = base + rule_cost
                            if a not in cell or total < cell[a][0] - 1e-12:
                                cell[a] = (total, ("bin", k, b, c))
            if cell:
                _close_unary(cell, grammar)
    return chart


def _build(chart: list[list[Cell]], tokens: list[Token], i: int, j: int, label: str) -> list[Node]:
    """The subtree(s) for ``label`` over ``[i, j)``; hidden ``@`` labels splice into the parent."""
    _, back = chart[i][j][label]
    if back[0] == "lex":
        token = tokens[i]
        nodes = [Node(label, token.index, token.index + 1, token=token)]
    elif back[0] == "unary":
        nodes = _build(chart, tokens, i, j, back[1])
    else:
        _, k, b, c = back
        nodes = _build(chart, tokens, i, k, b) + _build(chart, tokens, k, j, c)
    if label.startswith("@") or back[0] == "lex":
        return nodes
    return [Node(VISIBLE_LABEL.get(label, label), tokens[i].index, tokens[j - 1].index + 1, nodes,
                 gapped=label in GAPPED_LABELS)]


def link_gaps(root: Node) -> None:
    """Give every gapped clause its antecedent: the nearest whole verb phrase before it whose
    verb puts ("put" in "put the red cube in the left bin and the blue one in the right").

    A verbless clause with no such clause before it ("then a green block on top of the red
    one", "and the blue one on the green one" after "pick up the red cube") names a cube and a
    destination: it means putting, and reads an implied "put" (``implied_put``)."""
    parents = {id(c): n for n in root.walk() for c in n.children}
    clauses = sorted((n for n in root.walk() if n.label == "VP"
                      and parents.get(id(n), Node("", 0, 0)).label != "VP"),
                     key=lambda n: n.start)
    for k, clause in enumerate(clauses):
        if clause.gapped:
            before = next((c for c in reversed(clauses[:k])
                           if not c.gapped and c.verb_leaves()), None)
            if before is None or not before.verb_leaves()[0].label.startswith("VB-PUT"):
                before = implied_put(clause.start)
            clause.antecedent = before


def implied_put(index: int) -> Node:
    """A verb phrase of one implied word, "put", for a verbless clause starting at ``index``."""
    token = Token(index, "put", "put", "put", ["VB-PUT"], "implied")
    return Node("VP", index, index, [Node("VB-PUT", index, index, token=token)])


def parse(tokens: list[Token]) -> tuple[Node, float]:
    """The cheapest ROOT tree of a tagged sentence, and its cost; a FRAG root if none exists."""
    for grammar in (GRAMMAR, ROBUST_GRAMMAR):
        chart = _chart(tokens, grammar)
        if "ROOT" in chart[0][len(tokens)]:
            cost = chart[0][len(tokens)]["ROOT"][0]
            root = _build(chart, tokens, 0, len(tokens), "ROOT")[0]
            link_gaps(root)
            return root, cost
    return _fragment(chart, tokens)


def _fragment(chart: list[list[Cell]], tokens: list[Token]) -> tuple[Node, float]:
    """The cheapest cover of the sentence by whole phrases and single (unattached) words."""
    n = len(tokens)
    best: list[tuple[float, int, str | None]] = [(0.0, 0, None)] + [(float("inf"), 0, None)] * n
    for j in range(1, n + 1):
        for i in range(j):
            if best[i][0] == float("inf"):
                continue
            options = [(chart[i][j][lab][0], lab) for lab in _FRAGMENT_LABELS if lab in chart[i][j]]
            if j == i + 1:
                options.append((_FRAGMENT_WORD_COST, None))
            for cost, label in options:
                if best[i][0] + cost < best[j][0]:
                    best[j] = (best[i][0] + cost, i, label)
    pieces: list[Node] = []
    j = n
    while j > 0:
        _, i, label = best[j]
        if label is None:
            token = tokens[i]
            pieces.append(Node(token.tags[0], token.index, token.index + 1, token=token))
        else:
            pieces.extend(_build(chart, tokens, i, j, label))
        j = i
    pieces.reverse()
    return Node("FRAG", tokens[0].index, tokens[-1].index + 1, pieces), best[n][0]
