"""The benchmark's omega translation gives omega's verdict on the same BDDs; the bench runs."""

from __future__ import annotations

import io
from pathlib import Path

import pytest
from omega.games import gr1 as omega_gr1

from common.slugs_format import parse_structuredslugs
from services.synth.bench import peer_specs_dir, run_bench, to_omega
from services.synth.bdd_game import encode
from services.synth.core import synthesize
from services.synth.tests.test_hand_worked import CASES

SPECS = Path(__file__).parent / "specs"


@pytest.mark.parametrize("name", sorted(CASES))
def test_omega_on_our_bdds_agrees(name, capsys):
    spec = parse_structuredslugs(CASES[name][0])
    aut = to_omega(encode(spec))
    z, _, _ = omega_gr1.solve_streett_game(aut)
    ours = synthesize(spec, want_core=False).verdict
    assert omega_gr1.is_realizable(z, aut) == (ours == "realizable")


@pytest.mark.skipif(not (peer_specs_dir() / "verdicts.tsv").is_file(), reason="no peer specs")
def test_bench_prints_a_row_per_spec():
    out = io.StringIO()
    rows = run_bench(only="slugs-examples__simple", out=out, timeout_s=60)
    assert len(rows) == 5 and all(r["ours_verdict"] == r["slugs_verdict"] for r in rows)
    assert all(r["omega_s"] is not None for r in rows)
    assert "suite:" in out.getvalue()
