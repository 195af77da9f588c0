"""Reading slugs' files: the sections, the variables they declare, and the names each format
takes (the formulas themselves are parsed by ``common.slugs_format``).

Names differ between the two formats, as they do in slugs:

- ``.structuredslugs``: a name is ``[A-Za-z_][A-Za-z0-9_@.]*`` and not a keyword of the infix
  syntax (``TRUE FALSE X F G U W next``); ``name: low...high`` declares a bounded integer.
- ``.slugsin``: slugs reads a declaration as the whole line and a formula as tokens between ASCII
  whitespace, so a name is any token without whitespace: ``X``, ``next``, ``TRUE``, ``1a``,
  ``9``, ``a-b``, ``x:y``, ``@a`` and ``é`` are names like any other, and ``name'`` is the next
  value of ``name`` (a declared ``a'`` is a name too; its next value is ``a''``). As in slugs, a
  name that is an operator (``! & | ^ $ ?``) or a constant (``0 1``) may be declared but no
  formula can refer to it; a line is split on ``\\n`` only (slugs' ``getline``) and trimmed of
  ASCII whitespace, and every line that begins with ``[`` is a section header. Refused where
  slugs is not: a declaration with whitespace inside (no formula could name it), and a file that
  is not UTF-8 (slugs takes bytes).
"""

from __future__ import annotations

import re
from collections import Counter
from pathlib import Path

from common.files import InputFileError, read_text
from common.slugs_format import (_KEYWORDS, _NAME, INPUT_HEADERS, MAX_FILE_BYTES, OUTPUT_HEADERS,
                                 SECTION_HEADERS, SLUGS_WHITESPACE, SOURCE_COMMENT, Check, Roles,
                                 check_conjunct, quote)
from common.spec import Conjunct, Section, Spec, SpecError, Variable


def read_spec(path: str | Path, *, check: Check | None = None) -> Spec:
    """Read a ``.slugsin`` or (any other suffix) ``.structuredslugs`` file.

    Only a regular file of at most ``MAX_FILE_BYTES`` in UTF-8 is read; ``check`` is called
    between conjuncts (a deadline raises from it).
    """
    path = Path(path)
    try:
        text = read_text(path, max_bytes=MAX_FILE_BYTES)
    except InputFileError as error:
        raise SpecError(str(error)) from None
    if path.suffix == ".slugsin":
        return parse_slugsin(text, name=path.stem, check=check)
    return parse_structuredslugs(text, name=path.stem, check=check)


def parse_structuredslugs(text: str, *, name: str = "", check: Check | None = None) -> Spec:
    """Parse the text of a ``.structuredslugs`` file; every conjunct is checked."""
    return _parse_sections(text, name=name, structured=True, check=check)


def parse_slugsin(text: str, *, name: str = "", check: Check | None = None) -> Spec:
    """Parse the text of a ``.slugsin`` file (Boolean variables, prefix formulas)."""
    return _parse_sections(text, name=name, structured=False, check=check)


def _lines(text: str, structured: bool):
    """(number, stripped line) of a file, as the format's reader splits and trims them."""
    if structured:
        return ((n, raw.strip()) for n, raw in enumerate(text.splitlines(), start=1))
    return ((n, raw.strip(SLUGS_WHITESPACE)) for n, raw in enumerate(text.split("\n"), start=1))


def _is_header(line: str, structured: bool) -> bool:
    if structured:
        return line.startswith("[") and line.endswith("]") and line[1:2].isalpha()
    return line.startswith("[")


def _parse_sections(text: str, *, name: str, structured: bool, check: Check | None) -> Spec:
    inputs: list[Variable] = []
    outputs: list[Variable] = []
    pending: list[tuple[Section, str, int, str]] = []
    header = ""
    source_note = ""
    for number, stripped in _lines(text, structured):
        if check is not None and number % 1024 == 0:
            check("reading the spec")
        if stripped.startswith(SOURCE_COMMENT.strip()):
            source_note = stripped[len(SOURCE_COMMENT.strip()):].strip()
            continue
        if not stripped or stripped.startswith("#"):
            continue
        if _is_header(stripped, structured):
            header = stripped
            if not (header in SECTION_HEADERS or header in INPUT_HEADERS
                    or header in OUTPUT_HEADERS):
                raise SpecError(f"unknown section {quote(header)}", number)
            if not structured and header not in ("[INPUT]", "[OUTPUT]") \
                    and header not in SECTION_HEADERS:
                raise SpecError(f"section {quote(header)} is not part of the slugsin format",
                                number)
            continue
        if not header:
            raise SpecError(f"{quote(stripped)} is outside any section", number)
        if header in INPUT_HEADERS or header in OUTPUT_HEADERS:
            parse = _parse_variable if structured else _parse_slugsin_variable
            (inputs if header in INPUT_HEADERS else outputs).append(parse(stripped, number))
        else:
            source = source_note or (f"{name}:{number}" if name else f"line {number}")
            pending.append((SECTION_HEADERS[header], stripped, number, source))
        source_note = ""
    _check_declared_once([v.name for v in inputs + outputs])
    spec = Spec(inputs=inputs, outputs=outputs, name=name, conjuncts=[
        Conjunct(section=section, formula=formula, source=source, line=number)
        for section, formula, number, source in pending])
    roles = Roles(spec)
    for conjunct in spec.conjuncts:
        if check is not None:
            check("parsing the spec")
        check_conjunct(spec, conjunct, structured=structured, roles=roles)
    return spec


def _check_declared_once(names: list[str]) -> None:
    """No name declared twice, nor (slugsin) both ``a`` and ``a'``: slugs makes ``a'`` the next
    value of every ``a`` and refuses a name used twice."""
    duplicates = sorted(n for n, count in Counter(names).items() if count > 1)
    if duplicates:
        raise SpecError(f"variable {quote(duplicates[0])} is declared twice")
    declared = set(names)
    for name in names:
        if name.endswith("'") and name[:-1] in declared:
            raise SpecError(f"variable {quote(name)} is declared, but it is the next value of"
                            f" the variable {quote(name[:-1])}")


def _parse_slugsin_variable(text: str, line: int) -> Variable:
    """A slugsin declaration: the whole line is the name, any token without whitespace."""
    if any(ch in SLUGS_WHITESPACE for ch in text):
        raise SpecError(f"variable name {quote(text)} has whitespace in it: no formula could"
                        f" name it (slugs reads formulas as tokens between whitespace)", line)
    return Variable(name=text)


def _parse_variable(text: str, line: int) -> Variable:
    if ":" not in text:
        if not _NAME.match(text) or text in _KEYWORDS:
            raise SpecError(f"bad variable name {quote(text)}", line)
        return Variable(name=text)
    name, _, bounds = (part.strip() for part in text.partition(":"))
    m = re.fullmatch(r"(-?\d+)\s*\.\.\.\s*(-?\d+)", bounds)
    if not _NAME.match(name) or "@" in name or name in _KEYWORDS:
        raise SpecError(f"bad variable name {quote(name)}", line)
    if not m:
        raise SpecError(f"bounds {quote(bounds)} of {quote(name)} are not 'low...high'", line)
    low, high = int(m.group(1)), int(m.group(2))
    if low > high:
        raise SpecError(f"bounds of {quote(name)}: {low} is above {high}", line)
    if low < 0:
        raise SpecError(f"bounds of {quote(name)}: negative {low} is not supported", line)
    return Variable(name=name, kind="int", low=low, high=high)
