"""The production grammar: phrase rules over Penn Treebank tags, with costs, binarized for CYK.

The lexical productions are the lexicon (``lexicon.py``); the phrase productions are below. Each
rule has a cost, and the parser returns the cheapest tree: the costs encode the attachment
preferences that English speakers share in this domain — a verb of putting wants a destination
("put the cube *in the bin*"), a spatial phrase modifies the noun before it ("the box *on your
right*"), so does a prepositional phrase after the object of a verb that does not put ("take the
cube *on top of the red one*"), and a "with" phrase (``PP-MNR``, the manner: "*with your left
hand*") names the hand and attaches to the verb. Two clauses with nothing between them are
still two clauses, at a cost (the run-ons people type: "pick up red cube put it in left bin").
A second conjunct may leave its verb out ("put the red cube in the left bin *and the blue cube in
the right bin*": elliptical coordination, gapping): ``VP-GAP`` is such a verbless clause, a noun
phrase and a destination, allowed only after a conjunction; it comes out of the parser as a
``VP`` that shares the verb of the clause before it (``cyk.Node.antecedent``).

Labels starting with ``@`` are the grammar's own (binarization, hidden helpers); they are spliced
out of the trees the parser returns, so every visible node is a Penn Treebank phrase: ``S``,
``VP``, ``NP``, ``NX`` (the nominal inside a noun phrase: "blue cube" in "the blue cube"), ``PP``,
``ADJP``, ``ADVP``, ``PRT``, ``INTJ``, with ``-LOC`` on spatial phrases.
"""

from __future__ import annotations

from dataclasses import dataclass

# lhs -> rhs [cost]; "|" separates alternatives sharing the cost.
_RULES = """
ROOT -> S | S . | S , | S . .                                   0
S -> VP                                                          0
S -> NP VP                                                       0.6
S -> MD NP VP                                                    0.2
S -> S @CONJ S                                                   0
S -> INTJ S | S INTJ | ADVP S                                    0.1
S -> S ADVP                                                      0.3
S -> S , S                                                       0.4
S -> S S                                                         1.5
S -> @CONJ S                                                     0.3
S -> S @CONJ VP-GAP                                              0
S -> S , VP-GAP                                                  0.2
S -> VP-GAP                                                      0.8
S -> NP VBZ NP                                                   0.8
S -> PP-MNR , S                                                  0.3
S -> PP-MNR S                                                    0.4
VP-GAP -> NP @PPD                                                0.5
VP-GAP -> NP PP-MNR | NP @PPD PP-MNR                             0.5
@CONJ -> CC | CC RB | , CC | , RB | , CC RB | CC , | CC RB , | , RB , 0
@CONJ -> RB | RB ,                                               0.5
INTJ -> UH | UH , | UH UH | UH UH , | UH PRP | UH PRP ,           0
INTJ -> UH NN | UH NN ,                                         0.2
ADVP -> RB | RB RB | RB ,                                        0
VP -> VB NP | VB PRT NP | VB NP PRT                              0
VP -> VB PRT                                                     0.5
VP -> VB                                                         1.0
VP -> VB-PUT NP @PPD | VB-PUT PRT NP @PPD | VB-PUT NP PRT @PPD   0
VP -> VB-PUT @PPD | VB-PUT PRT @PPD                              0.6
VP -> VB-PUT NP | VB-PUT PRT NP | VB-PUT NP PRT                  1.2
VP -> VB-PUT                                                     1.5
@PPD -> PP | PP-LOC                                              0
VP -> VP PP                                                      0.8
VP -> VP PP-MNR | VP , PP-MNR                                    0.3
VP -> PP-MNR , VP                                                0.3
VP -> PP-MNR VP                                                  0.4
VP -> VB NP TO VP                                                0.3
VP -> VB NP-LOC                                                  0.1
VP -> VB PP-LOC | VB ADVP                                        1.3
VP -> VP PP-LOC                                                  1.5
VP -> VP ADVP                                                    0.3
VP -> ADVP VP | INTJ VP                                          0.1
VP -> MD VP | MD RB VP                                           0.2
VP -> TO VP                                                      0.3
VP -> VB VP                                                      1.6
VP -> VB TO VP                                                   0.3
PRT -> RP                                                        0
NP -> NX | DT NX | PRP$ NX | CD NX | DT CD NX | DT JJ CD NX      0
NP -> DT DT NX | DT DT CD NX                                     0
NX -> @NB                                                        0
NX -> @AJ                                                        0.5
@AJ -> JJ | JJS | JJ @AJ | JJS @AJ                              0
NP -> PRP | PRP-YOU                                              0
NP -> DT                                                         1.0
NP -> NP PP-LOC                                                  0.5
NP -> NP ADJP                                                    0.5
NP -> NP PP                                                      0.7
NP -> NP CC NP | NP , NP | NP , CC NP                            0.3
NP -> NP WDT VBZ PP-LOC | NP WDT VBZ PP                          0.5
NP -> NP WDT VBZ ADJP | NP WDT VBZ VBG PP | NP WDT VBZ VBG PP-LOC 0.5
NP -> NP WDT VBG PP | NP WDT VBG PP-LOC | NP WDT VBZ PP-LOC      0.5
NP -> NP VBG PP | NP VBG PP-LOC                                  0.5
@NB -> NN | NNS | NN-HAND | NN-LOC                               0
@NB -> JJ @NB | JJS @NB | JJ , @NB                               0
@NB -> NN @NB                                                    0.5
NP-LOC -> NN-LOC | DT NN-LOC | PRP$ NN-LOC | DT JJ NN-LOC | PRP$ JJ NN-LOC | DT JJS NN-LOC 0
PP -> IN NP | TO NP                                              0
PP -> IN IN NP | IN TO NP | IN NN-LOC IN NP                      0
PP -> RB IN NP                                                   0.3
PP-MNR -> IN-WITH NP                                             0
PP-LOC -> IN NP-LOC | TO NP-LOC | IN TO NP-LOC                   0
PP-LOC -> IN NN-LOC IN PRP-YOU                                   0
ADJP -> JJS PP-LOC | JJS PP | JJ PP-LOC | JJ PP | JJS           0.2
ADJP -> JJS RB PP | JJS RB PP-LOC | JJS RB | JJ RB PP            0.2
ADJP -> JJS NP                                                   0.4
"""

# Rules that let the parser absorb a word it cannot place (an unknown word, a stray "the"),
# tried only when the sentence has no parse without them; each absorbed word costs 3.
_ROBUST_RULES = """
S -> S @X | @X S                                                 3
VP -> VP @X | @X VP                                              3
NP -> @X NP | NP @X                                              3
@NB -> @X @NB                                                    2
"""

# Every preterminal a junk word may stand for.
JUNK_TAGS = ("NN", "NNS", "JJ", "JJS", "RB", "DT", "IN", "TO", "CC", "UH", "MD", "CD", "PRP",
             "PRP$", "RP", "VB", "VB-PUT", "NN-LOC", "NN-HAND", "VBZ", "VBG", "WDT", "FW", ",", ".",
             "IN-WITH", "PRP-YOU")


# Labels the grammar distinguishes that the trees show as their Penn Treebank phrase.
VISIBLE_LABEL = {"VP-GAP": "VP"}
# Of those, the verbless clauses that take their verb from the clause before them.
GAPPED_LABELS = frozenset({"VP-GAP"})


@dataclass(frozen=True)
class Rule:
    lhs: str
    rhs: tuple[str, ...]
    cost: float


def _parse_rules(text: str) -> list[Rule]:
    rules: list[Rule] = []
    for line in text.strip().splitlines():
        lhs, _, rest = line.partition("->")
        *body, cost = rest.split()
        for alternative in " ".join(body).split("|"):
            rules.append(Rule(lhs.strip(), tuple(alternative.split()), float(cost)))
    return rules


def _binarize(rules: list[Rule]) -> list[Rule]:
    """Rules with at most two symbols on the right; longer ones chained through ``@`` labels."""
    out: list[Rule] = []
    for rule in rules:
        rhs, lhs, cost = rule.rhs, rule.lhs, rule.cost
        while len(rhs) > 2:
            helper = f"@{lhs.lstrip('@')}|{'_'.join(rhs[1:])}"
            out.append(Rule(lhs, (rhs[0], helper), cost))
            lhs, rhs, cost = helper, rhs[1:], 0.0
        out.append(Rule(lhs, rhs, cost))
    return list(dict.fromkeys(out))


class Grammar:
    """Binary and unary rules indexed for CYK."""

    def __init__(self, rules: list[Rule]):
        self.rules = _binarize(rules)
        self.binary: dict[tuple[str, str], list[tuple[str, float]]] = {}
        self.unary: dict[str, list[tuple[str, float]]] = {}
        for rule in self.rules:
            if len(rule.rhs) == 2:
                self.binary.setdefault(rule.rhs, []).append((rule.lhs, rule.cost))
            else:
                self.unary.setdefault(rule.rhs[0], []).append((rule.lhs, rule.cost))
        self.left_labels = {b for b, _ in self.binary}
        self.right_labels = {c for _, c in self.binary}


BASE_RULES = _parse_rules(_RULES)
GRAMMAR = Grammar(BASE_RULES)
ROBUST_GRAMMAR = Grammar(BASE_RULES + _parse_rules(_ROBUST_RULES)
                         + [Rule("@X", (tag,), 0.0) for tag in JUNK_TAGS])
