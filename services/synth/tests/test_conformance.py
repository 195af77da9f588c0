"""Every peer spec (``peer_specs_dir()``: $SPECREPAIR_PEER_SPECS, or where CI keeps the suite) gets
slugs' verdict.

slugs does not tell unsatisfiable from unrealizable, so both count as "unrealizable" here. The
specs slugs needs 2 s or more for are marked slow (a solve of 10 s or more, several times that on
a loaded machine, does not belong in the CI run); those it needs 30 s or more for are left to
``specrepair bench synth``.
"""

from __future__ import annotations

import csv

import pytest

from common.slugs_files import read_spec
from services.synth import cudd
from services.synth.bench import peer_specs_dir
from services.synth.core import synthesize

PEER = peer_specs_dir()
CI_S = 2.0  # slugs' time below which a spec is checked in the CI run
BENCH_S = 30.0  # slugs' time from which a spec is left to the benchmark


def peer_rows() -> list[dict]:
    table = PEER / "verdicts.tsv"
    if not table.is_file():
        return []
    with table.open() as handle:
        return list(csv.DictReader(handle, delimiter="\t"))


ROWS = peer_rows()


def _param(row: dict):
    slow = float(row["slugs_seconds"]) >= CI_S
    return pytest.param(row, id=row["file"], marks=[pytest.mark.slow] if slow else [])


@pytest.mark.skipif(not ROWS, reason=f"no peer specs at {PEER}")
@pytest.mark.parametrize("ordering", cudd.ORDERINGS)
@pytest.mark.parametrize("row", [_param(r) for r in ROWS])
def test_verdict_equals_slugs(row, ordering):
    # in either variable ordering: `specrepair synth` takes whichever answers first
    if float(row["slugs_seconds"]) >= BENCH_S:
        pytest.skip(f"slugs needs {row['slugs_seconds']} s; run in `specrepair bench synth`")
    spec = read_spec(PEER / row["file"])
    before = cudd.ordering()
    cudd.use_ordering(ordering)
    try:
        verdict = synthesize(spec, want_core=False, time_limit_s=120).verdict
    finally:
        cudd.use_ordering(before)
    ours = "unrealizable" if verdict == "unsatisfiable" else verdict
    assert ours == row["slugs_verdict"]


@pytest.mark.skipif(not ROWS, reason=f"no peer specs at {PEER}")
def test_bit_counts_match_slugs_translation():
    from services.synth.bdd_game import encode
    for row in ROWS:
        if row["format"] != "structuredslugs":
            continue
        game = encode(read_spec(PEER / row["file"]), max_bits=10_000) if int(
            row["input_bits"]) + int(row["output_bits"]) < 40 else None
        if game is None:
            continue
        assert (len(game.inputs), len(game.outputs)) == (
            int(row["input_bits"]), int(row["output_bits"])), row["file"]


# Names slugs takes in a .slugsin file and the structured format would not (issue 29, finding
# 12): the keywords of the infix syntax, digits first, operators' letters inside, non-ASCII, a
# prime of its own. A name's next value is the name with one more "'".
ODD_NAMES = ("X", "F", "G", "U", "W", "next", "TRUE", "FALSE", "1a", "9", "a-b", "x:y", "@a",
             "é", "名前", "p'", "!x", "(", ")", "<->", "a#", "0x")


def renamed(text: str) -> str:
    """A slugsin text with every variable renamed to an odd name (slugs reads it the same)."""
    lines = text.split("\n")
    declared, header = [], ""
    for line in lines:
        stripped = line.strip()
        if stripped.startswith("["):
            header = stripped
        elif stripped and not stripped.startswith("#") and header in ("[INPUT]", "[OUTPUT]"):
            declared.append(stripped)
    new = {name: ODD_NAMES[k % len(ODD_NAMES)] + ("" if k < len(ODD_NAMES) else f"_{k}")
           for k, name in enumerate(declared)}

    def token(t: str) -> str:
        if t in new:
            return new[t]
        return new[t[:-1]] + "'" if t.endswith("'") and t[:-1] in new else t

    out, header = [], ""
    for line in lines:
        stripped = line.strip()
        if stripped.startswith("[") or not stripped or stripped.startswith("#"):
            header = stripped if stripped.startswith("[") else header
            out.append(stripped)
        elif header in ("[INPUT]", "[OUTPUT]"):
            out.append(new[stripped])
        else:
            out.append(" ".join(token(t) for t in stripped.split()))
    return "\n".join(out)


@pytest.mark.skipif(not ROWS, reason=f"no peer specs at {PEER}")
@pytest.mark.parametrize("row", [r for r in ROWS if r["format"] == "slugsin"
                                 and float(r["slugs_seconds"]) < 0.5], ids=lambda r: r["file"])
def test_a_slugsin_spec_renamed_to_names_only_slugs_takes_keeps_slugs_verdict(row, tmp_path):
    from common.slugs_files import parse_slugsin
    spec = parse_slugsin(renamed((PEER / row["file"]).read_text()))
    assert {v.name for v in spec.inputs + spec.outputs} & set(ODD_NAMES)
    verdict = synthesize(spec, want_core=False, time_limit_s=120).verdict
    assert ("unrealizable" if verdict == "unsatisfiable" else verdict) == row["slugs_verdict"]
