"""Readers and writer of slugs' formats; bad files get their line and reason."""

from __future__ import annotations

from pathlib import Path

import pytest

from common.slugs_files import parse_slugsin, parse_structuredslugs
from common.slugs_format import parse_formula, write_structuredslugs
from common.spec import SpecError
from services.synth.core import synthesize

STRUCTURED = """# a comment
[INPUT]
a
n: 0...5

[OUTPUT]
b
m: 2...4

[ENV_INIT]
n = 0
[SYS_INIT]
# source: start low
m = 2
[ENV_TRANS]
n' <= n + 1
[SYS_TRANS]
a' -> (m' = m + 1 | m' = 2)
| ! b b'
[SYS_LIVENESS]
[]<>(m = 4 | !a)
"""


def test_structured_reader_keeps_variables_sections_and_provenance():
    spec = parse_structuredslugs(STRUCTURED, name="t")
    assert [(v.name, v.kind, v.low, v.high) for v in spec.outputs] == [
        ("b", "bool", 0, 1), ("m", "int", 2, 4)]
    assert [c.section for c in spec.conjuncts] == [
        "env_init", "sys_init", "env_trans", "sys_trans", "sys_trans", "sys_liveness"]
    assert spec.section("sys_init")[0].source == "start low"
    assert spec.section("env_trans")[0].source == "t:16"
    assert spec.section("env_trans")[0].line == 16


def test_writer_round_trips():
    spec = parse_structuredslugs(STRUCTURED, name="t")
    again = parse_structuredslugs(write_structuredslugs(spec), name="t")
    assert again.inputs == spec.inputs and again.outputs == spec.outputs
    assert [(c.section, c.formula, c.source) for c in again.conjuncts] == [
        (c.section, c.formula, c.source) for c in spec.conjuncts]
    assert synthesize(again).verdict == synthesize(spec).verdict


def test_precedence_is_slugs():
    # & binds tighter than |, | than ^, ^ than ->, -> than <->; -> associates to the left
    assert parse_formula("a | b & c") == ("or", ("var", "a", False),
                                          ("and", ("var", "b", False), ("var", "c", False)))
    assert parse_formula("a -> b -> c")[0:2] == ("imp", ("imp", ("var", "a", False),
                                                         ("var", "b", False)))
    assert parse_formula("a <-> b -> c")[0] == "iff"
    assert parse_formula("x + 1 <= y", {"x", "y"})[0:2] == ("cmp", "<=")
    assert parse_formula("(x + 1) = 2 & a", {"x"})[0] == "and"
    assert parse_formula("X a") == ("next", ("var", "a", False))


def test_prefix_lines_and_memory_buffers():
    spec = parse_slugsin("[INPUT]\na\n[OUTPUT]\nb\n[SYS_TRANS]\n$ 2 ^ a' 1 | ? 0 b'\n"
                         "[SYS_LIVENESS]\n& b 1\n")
    assert synthesize(spec).verdict == "realizable"
    assert parse_formula("| ! a b")[0] == "or"


@pytest.mark.parametrize("text, line, reason", [
    ("[INPUT]\na\n[OUTPUT]\nb\n[SYS_TRANS]\nb' & c\n", 6, "unknown variable 'c'"),
    ("[INPUT]\na\n[OUTPUT]\nb\n[ENV_TRANS]\nb'\n", 6, "output \"b'\" may not appear in env_trans"),
    ("[INPUT]\na\n[OUTPUT]\nb\n[SYS_TRANS]\n(a & b\n", 6, "missing ')'"),
    ("[INPUT]\na\n[WHATEVER]\n", 3, "unknown section '[WHATEVER]'"),
    ("a\n", 1, "outside any section"),
    ("[INPUT]\nx: 5...1\n", 2, "5 is above 1"),
    ("[INPUT]\nx: 0...3\n[OUTPUT]\n[SYS_TRANS]\nx' - 1 = x\n", 5, "not supported"),
    ("[INPUT]\na\n[OUTPUT]\nb\n[SYS_LIVENESS]\na U b\n", 6, "not GR(1)"),
    ("[INPUT]\na\n[OUTPUT]\nb\n[ENV_INIT]\n[]a\n", 6, "outside the GR(1) shape"),
    ("[INPUT]\na\na\n", 0, "declared twice"),
])
def test_bad_structured_files_name_line_and_reason(text, line, reason):
    with pytest.raises(SpecError) as error:
        parse_structuredslugs(text)
    assert error.value.line == line
    assert reason in str(error.value)


def test_bad_slugsin_names_line():
    with pytest.raises(SpecError) as error:
        parse_slugsin("[INPUT]\na\n[OUTPUT]\nb\n[SYS_TRANS]\n& a\n")
    assert error.value.line == 6 and "lacks operands" in error.value.reason
    with pytest.raises(SpecError) as error:
        parse_slugsin("[INPUT]\na\n[OUTPUT]\nb\n[SYS_TRANS]\n$ 1 ? 3\n")
    assert error.value.line == 6 and "not stored yet" in error.value.reason


def test_reading_a_spec_leaves_no_reference_cycles():
    # (a failed parse used to be remembered as its exception, whose traceback held the parser
    # and its callers' frames: the encoder's BDD manager lived on in that cycle until the
    # cycle collector freed it and its nodes in any order, and dd printed an error)
    import gc

    from common.slugs_files import read_spec
    gc.collect()
    gc.disable()
    try:
        read_spec(Path(__file__).parent / "specs" / "stack_take_red.structuredslugs")
        parse_formula("(a & b) | c", set(), {"a", "b", "c"})
        assert gc.collect() == 0
    finally:
        gc.enable()
