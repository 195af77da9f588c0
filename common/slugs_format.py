"""Slugs' two input formats: readers for ``.structuredslugs`` and ``.slugsin``, a writer of
``.structuredslugs``, and the parser of one formula line.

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

A parsed formula is a tree of tuples (see ``Node``); the solver compiles it to BDDs.
"""

from __future__ import annotations

import re
from collections.abc import Collection
from pathlib import Path

from common.spec import SECTIONS, Conjunct, Section, Spec, SpecError, Variable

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
_KEYWORDS = {"TRUE", "FALSE", "X", "F", "G", "U", "W", "next"}
_COMPARATORS = {"=", "!=", "<", "<=", ">", ">="}
SOURCE_COMMENT = "# source: "


# ---------------------------------------------------------------------------------------------
# One formula line
# ---------------------------------------------------------------------------------------------

def parse_formula(text: str, int_names: Collection[str] = (), bool_names: Collection[str] | None
                  = None, *, line: int = 0) -> Node:
    """Parse one formula line of the structured format (infix, or prefix as slugs allows).

    ``bool_names`` decides, as in slugs' compiler, whether a line is already in prefix notation;
    when it is None every name that is not an integer counts as Boolean.
    """
    tokens = text.split()
    if "$" in tokens or _is_prefix_line(tokens, int_names, bool_names):
        return parse_prefix(text, line=line)
    return _InfixParser(text, set(int_names), line).parse()


def _is_prefix_line(tokens: list[str], int_names: Collection[str],
                    bool_names: Collection[str] | None) -> bool:
    """True if the tokens, read right to left, leave exactly one formula (slugs' own test)."""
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
        else:
            name = token[:-1] if token.endswith("'") else token
            if not _NAME.match(name) or name in int_names or name in _KEYWORDS:
                return False
            if bool_names is not None and name not in bool_names:
                return False
            depth += 1
    return depth == 1


def parse_prefix(text: str, *, line: int = 0) -> Node:
    """Parse a formula in slugs' prefix notation, memory buffers included."""
    raw = text.split()
    items: list[tuple] = []
    k = 0
    while k < len(raw):
        token = raw[k]
        if token in ("$", "?"):
            if k + 1 >= len(raw) or not raw[k + 1].isdigit():
                raise SpecError(f"expected a number after {token!r}", line)
            items.append((token, int(raw[k + 1])))
            k += 2
            continue
        items.append(("tok", token))
        k += 1
    stack: list[Node] = []
    for kind, value in reversed(items):
        if kind == "$":
            if value < 1 or len(stack) < value:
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
        else:
            stack.append(_variable_node(value, (), line))
    if len(stack) != 1:
        raise SpecError(f"prefix formula leaves {len(stack)} formulas instead of one", line)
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
        raise SpecError(f"bad variable name {token!r}", line)
    return ("int" if name in int_names else "var", name, primed)


def _tokenize(text: str, line: int) -> list[str]:
    tokens, k = [], 0
    while k < len(text):
        ch = text[k]
        if ch.isspace():
            k += 1
            continue
        m = _WORD.match(text, k) or _NUMBER.match(text, k)
        if m:
            tokens.append(m.group(0))
            k = m.end()
            continue
        for op in _OPERATORS:
            if text.startswith(op, k):
                tokens.append(op)
                k += len(op)
                break
        else:
            raise SpecError(f"unexpected character {ch!r}", line)
    return tokens


class _InfixParser:
    """Recursive descent over slugs' grammar; one method per precedence level."""

    def __init__(self, text: str, int_names: set[str], line: int):
        self.text, self.ints, self.line = text, int_names, line
        self.tokens = _tokenize(text, line)
        self.k = 0

    def error(self, reason: str) -> SpecError:
        return SpecError(f"{reason} in {self.text.strip()!r}", self.line)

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
            raise self.error(f"unexpected {self.peek()!r}")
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
        node = self.conjunction()
        while self.take("|", "||", "\\/"):
            node = ("or", node, self.conjunction())
        return node

    def conjunction(self) -> Node:
        node = self.unary()
        while self.take("&", "&&", "/\\"):
            node = ("and", node, self.unary())
        if self.peek() in ("U", "W"):
            raise self.error(f"temporal operator {self.peek()!r} is not GR(1)")
        return node

    def unary(self) -> Node:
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
                raise self.error(f"missing {closing!r}")
            return node
        if _WORD.fullmatch(token) and token not in _KEYWORDS:
            self.k += 1
            node = _variable_node(token, (), self.line)
            if node[1].endswith("'"):
                raise self.error(f"doubly primed {token!r}")
            return node
        raise self.error(f"unexpected {token!r}")

    def _is_int_word(self, token: str) -> bool:
        return (token[:-1] if token.endswith("'") else token) in self.ints

    def comparison(self) -> Node:
        lhs = self.sum()
        op = self.take(*_COMPARATORS)
        if op is None:
            raise self.error("expected a comparison after an integer expression")
        return ("cmp", op, lhs, self.sum())

    def sum(self) -> Node:
        node = self.product()
        if self.take("+"):
            return ("add", node, self.sum())
        if self.peek() in ("-", "/"):
            raise self.error(f"operator {self.peek()!r} is not supported (as in slugs)")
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
            node = self.sum()
            if not self.take(")"):
                raise self.error("missing ')'")
            return node
        raise self.error(f"{token!r} is not an integer expression")


def strip_temporal(node: Node, section: Section, *, line: int = 0) -> Node:
    """Remove the ``[]`` of a safety or the ``[]<>`` of a liveness; reject other temporal use."""
    if section.endswith("trans") and node[0] == "always":
        node = node[1]
    elif section.endswith("liveness") and node[0] == "always" and node[1][0] == "eventually":
        node = node[1][1]
    _reject_temporal(node, line)
    return node


def _reject_temporal(node: Node, line: int) -> None:
    if node[0] in ("always", "eventually"):
        raise SpecError("temporal operator [] or <> outside the GR(1) shape", line)
    if node[0] == "mem":
        for part in node[1]:
            _reject_temporal(part, line)
    elif node[0] in ("not", "next"):
        _reject_temporal(node[1], line)
    elif node[0] in ("and", "or", "xor", "imp", "iff"):
        _reject_temporal(node[1], line)
        _reject_temporal(node[2], line)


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


# ---------------------------------------------------------------------------------------------
# Files
# ---------------------------------------------------------------------------------------------

def read_spec(path: str | Path) -> Spec:
    """Read a ``.slugsin`` or (any other suffix) ``.structuredslugs`` file."""
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as error:
        raise SpecError(f"cannot read {str(path)!r}: {error}") from None
    if path.suffix == ".slugsin":
        return parse_slugsin(text, name=path.stem)
    return parse_structuredslugs(text, name=path.stem)


def parse_structuredslugs(text: str, *, name: str = "") -> Spec:
    """Parse the text of a ``.structuredslugs`` file; every conjunct is checked."""
    return _parse_sections(text, name=name, structured=True)


def parse_slugsin(text: str, *, name: str = "") -> Spec:
    """Parse the text of a ``.slugsin`` file (Boolean variables, prefix formulas)."""
    return _parse_sections(text, name=name, structured=False)


def _parse_sections(text: str, *, name: str, structured: bool) -> Spec:
    inputs: list[Variable] = []
    outputs: list[Variable] = []
    pending: list[tuple[Section, str, int, str]] = []
    header = ""
    source_note = ""
    for number, raw in enumerate(text.splitlines(), start=1):
        stripped = raw.strip()
        if stripped.startswith(SOURCE_COMMENT.strip()):
            source_note = stripped[len(SOURCE_COMMENT.strip()):].strip()
            continue
        if not stripped or stripped.startswith("#"):
            continue
        if stripped.startswith("[") and stripped.endswith("]") and stripped[1:2].isalpha():
            header = stripped
            if not (header in SECTION_HEADERS or header in INPUT_HEADERS
                    or header in OUTPUT_HEADERS):
                raise SpecError(f"unknown section {header!r}", number)
            if not structured and header not in ("[INPUT]", "[OUTPUT]") \
                    and header not in SECTION_HEADERS:
                raise SpecError(f"section {header!r} is not part of the slugsin format", number)
            continue
        if not header:
            raise SpecError(f"{stripped!r} is outside any section", number)
        if header in INPUT_HEADERS or header in OUTPUT_HEADERS:
            variable = _parse_variable(stripped, number, structured)
            (inputs if header in INPUT_HEADERS else outputs).append(variable)
        else:
            source = source_note or (f"{name}:{number}" if name else f"line {number}")
            pending.append((SECTION_HEADERS[header], stripped, number, source))
        source_note = ""
    names = [v.name for v in inputs + outputs]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise SpecError(f"variable {duplicates[0]!r} is declared twice")
    spec = Spec(inputs=inputs, outputs=outputs, name=name, conjuncts=[
        Conjunct(section=section, formula=formula, source=source, line=number)
        for section, formula, number, source in pending])
    for conjunct in spec.conjuncts:
        check_conjunct(spec, conjunct, structured=structured)
    return spec


def _parse_variable(text: str, line: int, structured: bool) -> Variable:
    if ":" not in text:
        if not _NAME.match(text) or text in _KEYWORDS:
            raise SpecError(f"bad variable name {text!r}", line)
        return Variable(name=text)
    if not structured:
        raise SpecError(f"integer variable {text!r} in a slugsin file", line)
    name, _, bounds = (part.strip() for part in text.partition(":"))
    m = re.fullmatch(r"(-?\d+)\s*\.\.\.\s*(-?\d+)", bounds)
    if not _NAME.match(name) or "@" in name or name in _KEYWORDS:
        raise SpecError(f"bad variable name {name!r}", line)
    if not m:
        raise SpecError(f"bounds {bounds!r} of {name!r} are not 'low...high'", line)
    low, high = int(m.group(1)), int(m.group(2))
    if low > high:
        raise SpecError(f"bounds of {name!r}: {low} is above {high}", line)
    if low < 0:
        raise SpecError(f"bounds of {name!r}: negative {low} is not supported", line)
    return Variable(name=name, kind="int", low=low, high=high)


# Which (role, primed) a section may read, as slugs checks it.
_ALLOWED = {
    "env_init": {("in", False)},
    "sys_init": {("in", False), ("out", False)},
    "env_trans": {("in", False), ("out", False), ("in", True)},
    "sys_trans": {("in", False), ("out", False), ("in", True), ("out", True)},
    "env_liveness": {("in", False), ("out", False), ("in", True), ("out", True)},
    "sys_liveness": {("in", False), ("out", False), ("in", True), ("out", True)},
}


def conjunct_tree(spec: Spec, conjunct: Conjunct, *, structured: bool = True) -> Node:
    """The parsed formula of one conjunct, its ``[]``/``[]<>`` removed."""
    ints = {v.name for v in spec.inputs + spec.outputs if v.kind == "int"}
    bools = {v.name for v in spec.inputs + spec.outputs if v.kind == "bool"}
    line = conjunct.line
    if structured:
        node = parse_formula(conjunct.formula, ints, bools, line=line)
    else:
        node = parse_prefix(conjunct.formula, line=line)
    return strip_temporal(node, conjunct.section, line=line)


def check_conjunct(spec: Spec, conjunct: Conjunct, *, structured: bool = True) -> Node:
    """Parse a conjunct and check its variables against the spec; returns the tree."""
    node = conjunct_tree(spec, conjunct, structured=structured)
    roles = {v.name: ("in", v.kind) for v in spec.inputs}
    roles.update({v.name: ("out", v.kind) for v in spec.outputs})
    allowed = _ALLOWED[conjunct.section]
    where = dict(line=conjunct.line, source=conjunct.source)
    for name, primed in sorted(node_variables(node)):
        if name not in roles:
            raise SpecError(f"unknown variable {name!r} in {conjunct.formula.strip()!r}", **where)
        role, _ = roles[name]
        if (role, primed) not in allowed:
            shown = name + ("'" if primed else "")
            raise SpecError(f"{'input' if role == 'in' else 'output'} {shown!r} may not appear in"
                            f" {conjunct.section}", **where)
    _check_kinds(node, roles, conjunct)
    return node


def _check_kinds(node: Node, roles: dict[str, tuple[str, str]], conjunct: Conjunct) -> None:
    stack = [node]
    while stack:
        n = stack.pop()
        if n[0] == "var" and roles[n[1]][1] == "int":
            raise SpecError(f"integer {n[1]!r} used as a proposition", line=conjunct.line,
                            source=conjunct.source)
        if n[0] == "int" and roles[n[1]][1] == "bool":
            raise SpecError(f"proposition {n[1]!r} used as an integer", line=conjunct.line,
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
    if spec.name:
        out.append(f"# {spec.name}")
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
            if c.source:
                out.append(SOURCE_COMMENT + " ".join(c.source.split()))
            out.append(" ".join(c.formula.split()))
        out.append("")
    return "\n".join(out)
