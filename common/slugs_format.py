"""Slugs' formulas: the parser of one formula line of either format, the checks of a conjunct
against its spec, and a writer of ``.structuredslugs`` (the files are read by
``common.slugs_files``, which also says what names each format takes).

The formats are slugs' (public repository ``VerifiableRobotics/slugs``, ``doc/input_formats.md``):

- structured: sections ``[INPUT] [OUTPUT] [ENV_INIT] [SYS_INIT] [ENV_TRANS] [SYS_TRANS]
  [ENV_LIVENESS] [SYS_LIVENESS]``; variables ``name`` or ``name: low...high``; infix formulas with
  ``! ~ & && /\\ | || \\/ ^ -> --> <-> <-->``, ``'`` or ``X``/``next`` for next, ``TRUE``/``FALSE``,
  ``+ *`` and ``= != < <= > >=`` over bounded integers, ``#`` comments. As in slugs' compiler, a
  line that already is a formula in prefix notation is taken as one.
- ``.slugsin``: Boolean variables only, prefix formulas with ``! & | ^``, ``0``/``1`` and the
  memory buffers ``$ N f0 ... fN-1`` / ``? i``.

Precedence, lowest first, is slugs' (``grammar.wi``): ``<->``, ``->`` (left associative), ``^``,
``|``, ``&``, unary operators, then comparisons of sums of products.

A parsed formula is a tree of tuples (see ``Node``); the solver compiles it to BDDs. Chains of
``&`` and of ``|`` become balanced trees, so that a long conjunction is a shallow tree.

Input is bounded where it enters: a file must be a regular file of at most ``MAX_FILE_BYTES``;
a formula has at most ``MAX_FORMULA_TOKENS`` tokens and nests at most ``MAX_DEPTH`` deep
(parentheses, unary operators, or the parsed tree). The largest peer spec formula has about
1,700 tokens and a tree 55 deep. Past a bound the reader raises ``SpecError`` (one line), never a
``RecursionError``. Error messages quote at most ``QUOTE_CHARS`` characters of the input.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Callable, Collection

from common.spec import SECTIONS, Conjunct, Section, Spec, SpecError

MAX_FILE_BYTES = 8 * 2**20
MAX_FORMULA_TOKENS = 50_000
MAX_DEPTH = 1_000
QUOTE_CHARS = 80
# The infix parser descends about ten Python frames per nesting level, and the solver compiles
# a tree by recursion; Python calls between Python functions use no C stack (3.11), so the
# interpreter's limit is raised to what MAX_DEPTH needs.
sys.setrecursionlimit(max(sys.getrecursionlimit(), 20 * MAX_DEPTH))

# Called with the stage's name between steps of a read; raises to stop it (a deadline).
Check = Callable[[str], None]

# Tree nodes. Boolean: ("const", bool) ("var", name, primed) ("not", a) ("and", a, b)
# ("or", a, b) ("xor", a, b) ("imp", a, b) ("iff", a, b) ("next", a) ("always", a)
# ("eventually", a) ("cmp", op, lhs, rhs) ("mem", [f0, ...]) ("ref", i).
# Arithmetic: ("num", n) ("int", name, primed) ("add", a, b) ("mul", a, b).
Node = tuple

SECTION_HEADERS: dict[str, Section] = {f"[{s.upper()}]": s for s in SECTIONS}
INPUT_HEADERS = ("[INPUT]", "[OBSERVABLE_INPUT]", "[UNOBSERVABLE_INPUT]")
OUTPUT_HEADERS = ("[OUTPUT]", "[CONTROLLABLE_INPUT]")

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_@.]*$")
_WORD = re.compile(r"[a-zA-Z_.'@][a-zA-Z0-9_.'@]*")
_NUMBER = re.compile(r"[0-9]+")
# Longest operators first so that "<->" is not read as "<" then "->".
_OPERATORS = ("<-->", "<->", "-->", "->", "<=", ">=", "!=", "&&", "||", "/\\", "\\/", "[]",
              "<>", "!", "~", "&", "|", "^", "(", ")", "[", "]", "+", "-", "*", "/", "=",
              "<", ">")
# Whitespace, or a token (a word, a number, an operator), or a character that is none of them.
_LEXEME = re.compile(r"\s+|(" + _WORD.pattern + "|" + _NUMBER.pattern + "|"
                     + "|".join(re.escape(op) for op in _OPERATORS) + r")|(.)", re.DOTALL)
_KEYWORDS = {"TRUE", "FALSE", "X", "F", "G", "U", "W", "next"}
# What slugs' C++ reader splits a prefix formula on (istream >>) and trims a line of.
SLUGS_WHITESPACE = " \t\n\v\f\r"
_SLUGS_SPACE = re.compile(r"[ \t\n\v\f\r]+")
_COMPARATORS = {"=", "!=", "<", "<=", ">", ">="}
SOURCE_COMMENT = "# source: "


def quote(text: str, limit: int = QUOTE_CHARS) -> str:
    """``text`` quoted for an error message, cut to about ``limit`` characters."""
    text = text.strip()
    if len(text) <= limit:
        return repr(text)
    return f"{text[:limit]!r}... ({len(text)} characters)"


# ---------------------------------------------------------------------------------------------
# One formula line
# ---------------------------------------------------------------------------------------------

def parse_formula(text: str, int_names: Collection[str] = (), bool_names: Collection[str] | None
                  = None, *, line: int = 0) -> Node:
    """Parse one formula line of the structured format (infix, or prefix as slugs allows).

    ``bool_names`` decides, as in slugs' compiler, whether a line is already in prefix notation;
    when it is None every name that is not an integer counts as Boolean.
    """
    tokens = prefix_tokens(text)
    if len(tokens) > MAX_FORMULA_TOKENS:
        raise SpecError(f"formula has more than {MAX_FORMULA_TOKENS} tokens", line)
    if "$" in tokens or _is_prefix_line(tokens, int_names, bool_names):
        return parse_prefix(text, line=line, names=bool_names)
    node = _InfixParser(text, set(int_names), line).parse()
    _check_depth(node, line)
    return node


def tree_depth(node: Node) -> int:
    """The number of nodes on the longest path from ``node`` down (a leaf is 1)."""
    deepest = 0
    work = [(node, 1)]
    while work:
        n, depth = work.pop()
        if depth > deepest:
            deepest = depth
        kind = n[0]
        if kind == "mem":
            work.extend((part, depth + 1) for part in n[1])
        elif kind in _BRANCHES:
            for child in n[_BRANCHES[kind]:]:
                work.append((child, depth + 1))
    return deepest


# Where the children of an inner node start (leaves: var, int, const, num, ref).
_BRANCHES = {"not": 1, "next": 1, "always": 1, "eventually": 1, "and": 1, "or": 1, "xor": 1,
             "imp": 1, "iff": 1, "add": 1, "mul": 1, "cmp": 2}


def _check_depth(node: Node, line: int) -> None:
    if tree_depth(node) > MAX_DEPTH:
        raise SpecError(f"formula nests deeper than {MAX_DEPTH} levels", line)


def prefix_tokens(text: str) -> list[str]:
    """The tokens of a prefix formula as slugs reads them: what lies between ASCII whitespace."""
    return [token for token in _SLUGS_SPACE.split(text) if token]


def resolve(token: str, names: Collection[str]) -> tuple[str, bool] | None:
    """The (name, primed) a prefix formula's token stands for among the declared ``names``, as
    in slugs: a declared name, or one with ``'`` after it for its next value; None if neither."""
    if token in names:
        return token, False
    if token.endswith("'") and token[:-1] in names:
        return token[:-1], True
    return None


def _is_prefix_line(tokens: list[str], int_names: Collection[str],
                    bool_names: Collection[str] | None) -> bool:
    """True if the tokens, read right to left, leave exactly one formula (slugs' own test).

    With the Boolean names known, a name token is one of them (whatever its letters: a slugsin
    spec's names are any tokens); without, a plain name that is not a keyword."""
    depth = 0
    for token in reversed(tokens):
        if token in ("|", "&", "^"):
            if depth < 2:
                return False
            depth -= 1
        elif token == "!":
            if depth < 1:
                return False
        elif token in ("0", "1"):
            depth += 1
        elif bool_names is not None:
            if resolve(token, bool_names) is None:
                return False
            depth += 1
        else:
            name = token[:-1] if token.endswith("'") else token
            if not _NAME.match(name) or name in int_names or name in _KEYWORDS:
                return False
            depth += 1
    return depth == 1


def parse_prefix(text: str, *, line: int = 0, names: Collection[str] | None = None) -> Node:
    """Parse a formula in slugs' prefix notation, memory buffers included.

    With the declared Boolean ``names``, a token is read as slugs reads it (``resolve``; one
    that is none of them is left as a variable of its own name, which ``check_conjunct`` reports
    as unknown); without, a plain name with an optional ``'``.
    """
    raw = prefix_tokens(text)
    if len(raw) > MAX_FORMULA_TOKENS:
        raise SpecError(f"formula has more than {MAX_FORMULA_TOKENS} tokens", line)
    items: list[tuple] = []
    k = 0
    while k < len(raw):
        token = raw[k]
        if token in ("$", "?"):
            if k + 1 >= len(raw) or not raw[k + 1].isascii() or not raw[k + 1].isdigit():
                raise SpecError(f"expected a number after {token!r}", line)
            items.append((token, int(raw[k + 1])))
            k += 2
            continue
        items.append(("tok", token))
        k += 1
    stack: list[Node] = []
    for kind, value in reversed(items):
        if kind == "$":
            if value < 1:
                raise SpecError(f"memory buffer '$ {value}' holds no formula (it needs at least"
                                f" one)", line)
            if len(stack) < value:
                raise SpecError(f"memory buffer '$ {value}' has fewer than {value} formulas", line)
            parts = [stack.pop() for _ in range(value)]
            stack.append(("mem", parts))
        elif kind == "?":
            stack.append(("ref", value))
        elif value in ("&", "|", "^"):
            if len(stack) < 2:
                raise SpecError(f"operator {value!r} lacks operands", line)
            a, b = stack.pop(), stack.pop()
            stack.append(({"&": "and", "|": "or", "^": "xor"}[value], a, b))
        elif value == "!":
            if not stack:
                raise SpecError("operator '!' lacks an operand", line)
            stack.append(("not", stack.pop()))
        elif value in ("0", "1"):
            stack.append(("const", value == "1"))
        elif names is not None:
            found = resolve(value, names)
            stack.append(("var", *found) if found else ("var", value, False))
        else:
            stack.append(_variable_node(value, (), line))
    if len(stack) != 1:
        raise SpecError(f"prefix formula leaves {len(stack)} formulas instead of one", line)
    _check_depth(stack[0], line)
    _check_recalls(stack[0], 0, line)
    return stack[0]


def _check_recalls(node: Node, stored: int, line: int) -> None:
    """Every ``? i`` recalls an element of its buffer stored before it."""
    work = [(node, stored)]
    while work:
        n, available = work.pop()
        if n[0] == "ref" and n[1] >= available:
            raise SpecError(f"'? {n[1]}' recalls a memory element not stored yet", line)
        if n[0] == "mem":
            work.extend((part, k) for k, part in enumerate(n[1]))
        elif n[0] == "not":
            work.append((n[1], available))
        elif n[0] in ("and", "or", "xor"):
            work.extend(((n[1], available), (n[2], available)))


def _variable_node(token: str, int_names: Collection[str], line: int) -> Node:
    primed = token.endswith("'")
    name = token[:-1] if primed else token
    if not _NAME.match(name):
        raise SpecError(f"bad variable name {quote(token)}", line)
    return ("int" if name in int_names else "var", name, primed)


def _tokenize(text: str, line: int) -> list[str]:
    tokens = []
    for match in _LEXEME.finditer(text):
        token, stray = match.group(1, 2)
        if stray is not None:
            raise SpecError(f"unexpected character {stray!r}", line)
        if token is not None:
            tokens.append(token)
            if len(tokens) > MAX_FORMULA_TOKENS:
                raise SpecError(f"formula has more than {MAX_FORMULA_TOKENS} tokens", line)
    return tokens


class _Failed:
    """A sum that failed to parse, remembered without the exception itself: a stored exception
    keeps its traceback, whose frames hold this parser (a cycle) and, up their callers, whatever
    the callers hold, such as the BDD manager of the game being built, until the cycle collector
    frees it all in any order (dd then reports nodes still referenced)."""

    def __init__(self, error: SpecError):
        self.args = (error.reason, error.line, error.source)

    def error(self) -> SpecError:
        return SpecError(*self.args)


class _InfixParser:
    """Recursive descent over slugs' grammar; one method per precedence level.

    ``depth`` counts the nesting levels open (unary operators and parentheses), each a few
    frames of recursion, and is bounded by ``MAX_DEPTH``. An integer sum is parsed at most once
    from each position (``sums`` keeps the outcome), so the attempts to read a parenthesis as an
    integer expression first take linear time however deep the parentheses nest.
    """

    def __init__(self, text: str, int_names: set[str], line: int):
        self.text, self.ints, self.line = text, int_names, line
        self.tokens = _tokenize(text, line)
        self.k = 0
        self.depth = 0
        self.sums: dict[int, tuple[Node, int] | _Failed] = {}

    def error(self, reason: str) -> SpecError:
        return SpecError(f"{reason} in {quote(self.text)}", self.line)

    def enter(self) -> None:
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise SpecError(f"formula nests deeper than {MAX_DEPTH} levels", self.line)

    def peek(self) -> str | None:
        return self.tokens[self.k] if self.k < len(self.tokens) else None

    def take(self, *options: str) -> str | None:
        if self.peek() in options:
            self.k += 1
            return self.tokens[self.k - 1]
        return None

    def parse(self) -> Node:
        if not self.tokens:
            raise self.error("empty formula")
        node = self.iff()
        if self.peek() is not None:
            raise self.error(f"unexpected {quote(self.peek())}")
        return node

    def iff(self) -> Node:
        node = self.imp()
        while self.take("<->", "<-->"):
            node = ("iff", node, self.imp())
        return node

    def imp(self) -> Node:
        node = self.xor()
        while self.take("->", "-->"):
            node = ("imp", node, self.xor())
        return node

    def xor(self) -> Node:
        node = self.disjunction()
        while self.take("^"):
            node = ("xor", node, self.disjunction())
        return node

    def disjunction(self) -> Node:
        terms = [self.conjunction()]
        while self.take("|", "||", "\\/"):
            terms.append(self.conjunction())
        return _balanced("or", terms)

    def conjunction(self) -> Node:
        terms = [self.unary()]
        while self.take("&", "&&", "/\\"):
            terms.append(self.unary())
        if self.peek() in ("U", "W"):
            raise self.error(f"temporal operator {quote(self.peek())} is not GR(1)")
        return _balanced("and", terms)

    def unary(self) -> Node:
        self.enter()
        try:
            return self._unary()
        finally:
            self.depth -= 1

    def _unary(self) -> Node:
        if self.take("!", "~"):
            return ("not", self.unary())
        if self.take("X", "next"):
            return ("next", self.unary())
        if self.peek() == "(" and self.k + 1 < len(self.tokens) and self.tokens[self.k + 1] == ")":
            self.k += 2
            return ("next", self.unary())
        if self.take("[]", "G"):
            return ("always", self.unary())
        if self.take("<>", "F"):
            return ("eventually", self.unary())
        return self.atom()

    def atom(self) -> Node:
        token = self.peek()
        if token is None:
            raise self.error("formula ends too early")
        if self.take("TRUE"):
            return ("const", True)
        if self.take("FALSE"):
            return ("const", False)
        start = self.k
        if token == "(" or token.isdigit() or self._is_int_word(token):
            try:
                return self.comparison()
            except SpecError:
                if token != "(":
                    raise
                self.k = start
        if self.take("(", "["):
            closing = ")" if token == "(" else "]"
            node = self.iff()
            if not self.take(closing):
                raise self.error(f"missing {quote(closing)}")
            return node
        if _WORD.fullmatch(token) and token not in _KEYWORDS:
            self.k += 1
            node = _variable_node(token, (), self.line)
            if node[1].endswith("'"):
                raise self.error(f"doubly primed {quote(token)}")
            return node
        raise self.error(f"unexpected {quote(token)}")

    def _is_int_word(self, token: str) -> bool:
        return (token[:-1] if token.endswith("'") else token) in self.ints

    def comparison(self) -> Node:
        lhs = self.sum()
        op = self.take(*_COMPARATORS)
        if op is None:
            raise self.error("expected a comparison after an integer expression")
        return ("cmp", op, lhs, self.sum())

    def sum(self) -> Node:
        start = self.k
        known = self.sums.get(start)
        if isinstance(known, _Failed):
            raise known.error()
        if known is not None:
            node, self.k = known
            return node
        try:
            node = self._sum()
        except SpecError as error:
            self.sums[start] = _Failed(error)
            raise
        self.sums[start] = (node, self.k)
        return node

    def _sum(self) -> Node:
        terms = [self.product()]
        while self.take("+"):
            terms.append(self.product())
        if self.peek() in ("-", "/"):
            raise self.error(f"operator {quote(self.peek())} is not supported (as in slugs)")
        node = terms[-1]
        for term in reversed(terms[:-1]):  # right-nested, as the grammar has it
            node = ("add", term, node)
        return node

    def product(self) -> Node:
        node = self.number_atom()
        if self.take("*"):
            return ("mul", node, self.number_atom())
        return node

    def number_atom(self) -> Node:
        token = self.peek()
        if token is None:
            raise self.error("formula ends inside an integer expression")
        if token.isdigit():
            self.k += 1
            return ("num", int(token))
        if self._is_int_word(token):
            self.k += 1
            return _variable_node(token, self.ints, self.line)
        if self.take("("):
            self.enter()
            try:
                node = self.sum()
            finally:
                self.depth -= 1
            if not self.take(")"):
                raise self.error("missing ')'")
            return node
        raise self.error(f"{quote(token)} is not an integer expression")


def _balanced(kind: str, terms: list[Node]) -> Node:
    """``t0 kind t1 kind ...`` as a balanced tree (``and`` and ``or`` are associative)."""
    while len(terms) > 1:
        paired = [(kind, terms[k], terms[k + 1]) for k in range(0, len(terms) - 1, 2)]
        if len(terms) % 2:
            paired.append(terms[-1])
        terms = paired
    return terms[0]


def strip_temporal(node: Node, section: Section, *, line: int = 0) -> Node:
    """Remove the ``[]`` of a safety or the ``[]<>`` of a liveness; reject other temporal use."""
    if section.endswith("trans") and node[0] == "always":
        node = node[1]
    elif section.endswith("liveness") and node[0] == "always" and node[1][0] == "eventually":
        node = node[1][1]
    _reject_temporal(node, line)
    return node


def _reject_temporal(node: Node, line: int) -> None:
    work = [node]
    while work:
        n = work.pop()
        if n[0] in ("always", "eventually"):
            raise SpecError("temporal operator [] or <> outside the GR(1) shape", line)
        if n[0] == "mem":
            work.extend(n[1])
        elif n[0] in ("not", "next"):
            work.append(n[1])
        elif n[0] in ("and", "or", "xor", "imp", "iff"):
            work.extend(n[1:])


def node_variables(node: Node) -> set[tuple[str, bool]]:
    """The (name, primed) pairs a formula reads, a ``next`` priming what it covers."""
    found: set[tuple[str, bool]] = set()
    stack = [(node, False)]
    while stack:
        n, primed = stack.pop()
        kind = n[0]
        if kind in ("var", "int"):
            found.add((n[1], n[2] or primed))
        elif kind == "next":
            stack.append((n[1], True))
        elif kind == "mem":
            stack.extend((part, primed) for part in n[1])
        elif kind == "cmp":
            stack.extend(((n[2], primed), (n[3], primed)))
        elif kind in ("not", "always", "eventually"):
            stack.append((n[1], primed))
        elif kind in ("and", "or", "xor", "imp", "iff", "add", "mul"):
            stack.extend(((n[1], primed), (n[2], primed)))
    return found


# Which (role, primed) a section may read, as slugs checks it.
_ALLOWED = {
    "env_init": {("in", False)},
    "sys_init": {("in", False), ("out", False)},
    "env_trans": {("in", False), ("out", False), ("in", True)},
    "sys_trans": {("in", False), ("out", False), ("in", True), ("out", True)},
    "env_liveness": {("in", False), ("out", False), ("in", True), ("out", True)},
    "sys_liveness": {("in", False), ("out", False), ("in", True), ("out", True)},
}


class Roles:
    """A spec's variables by name: whose each is ("in" or "out") and its kind; made once per
    spec for all its conjuncts."""

    def __init__(self, spec: Spec):
        self.of = {v.name: ("in", v.kind) for v in spec.inputs}
        self.of.update({v.name: ("out", v.kind) for v in spec.outputs})
        self.ints = {name for name, (_, kind) in self.of.items() if kind == "int"}
        self.bools = {name for name, (_, kind) in self.of.items() if kind == "bool"}


def conjunct_tree(spec: Spec, conjunct: Conjunct, *, structured: bool = True,
                  roles: Roles | None = None) -> Node:
    """The parsed formula of one conjunct, its ``[]``/``[]<>`` removed."""
    roles = roles or Roles(spec)
    line = conjunct.line
    if structured:
        node = parse_formula(conjunct.formula, roles.ints, roles.bools, line=line)
    else:
        node = parse_prefix(conjunct.formula, line=line, names=roles.bools)
    return strip_temporal(node, conjunct.section, line=line)


def check_conjunct(spec: Spec, conjunct: Conjunct, *, structured: bool = True,
                   roles: Roles | None = None) -> Node:
    """Parse a conjunct and check its variables against the spec; returns the tree."""
    roles = roles or Roles(spec)
    node = conjunct_tree(spec, conjunct, structured=structured, roles=roles)
    allowed = _ALLOWED[conjunct.section]
    where = dict(line=conjunct.line, source=conjunct.source)
    for name, primed in sorted(node_variables(node)):
        if name not in roles.of:
            raise SpecError(f"unknown variable {quote(name)} in {quote(conjunct.formula)}",
                            **where)
        role, _ = roles.of[name]
        if (role, primed) not in allowed:
            shown = name + ("'" if primed else "")
            raise SpecError(f"{'input' if role == 'in' else 'output'} {quote(shown)} may not"
                            f" appear in {conjunct.section}", **where)
    _check_kinds(node, roles.of, conjunct)
    return node


def _check_kinds(node: Node, roles: dict[str, tuple[str, str]], conjunct: Conjunct) -> None:
    stack = [node]
    while stack:
        n = stack.pop()
        if n[0] == "var" and roles[n[1]][1] == "int":
            raise SpecError(f"integer {quote(n[1])} used as a proposition", line=conjunct.line,
                            source=conjunct.source)
        if n[0] == "int" and roles[n[1]][1] == "bool":
            raise SpecError(f"proposition {quote(n[1])} used as an integer", line=conjunct.line,
                            source=conjunct.source)
        if n[0] == "mem":
            stack.extend(n[1])
        elif n[0] == "cmp":
            stack.extend(n[2:])
        elif n[0] in ("not", "next", "always", "eventually"):
            stack.append(n[1])
        elif n[0] in ("and", "or", "xor", "imp", "iff", "add", "mul"):
            stack.extend(n[1:])


def write_structuredslugs(spec: Spec) -> str:
    """The spec as a ``.structuredslugs`` text; provenance tags go in ``# source:`` comments."""
    out: list[str] = []
    if _comment(spec.name):
        out.append(f"# {_comment(spec.name)}")
    for header, variables in (("[INPUT]", spec.inputs), ("[OUTPUT]", spec.outputs)):
        out.append(header)
        for v in variables:
            out.append(f"{v.name}: {v.low}...{v.high}" if v.kind == "int" else v.name)
        out.append("")
    for section in SECTIONS:
        conjuncts = spec.section(section)
        if not conjuncts:
            continue
        out.append(f"[{section.upper()}]")
        for c in conjuncts:
            if _comment(c.source):
                out.append(SOURCE_COMMENT + _comment(c.source))
            out.append(" ".join(c.formula.split()))
        out.append("")
    return "\n".join(out)


def _comment(text: str) -> str:
    """``text`` as one line of a comment: no line breaks or other control characters (a scene
    name or a phrase from a user must not end the comment and become spec text)."""
    return " ".join("".join(ch if ch.isprintable() else " " for ch in text).split())
