"""The benchmark's omega translation gives omega's verdict on the same BDDs; the bench runs."""

from __future__ import annotations

import io
from pathlib import Path

import pytest
from omega.games import gr1 as omega_gr1

from common.slugs_files import parse_structuredslugs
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


def _one_spec_suite(tmp_path: Path, name: str, text: str, fmt: str) -> tuple[Path, Path]:
    """A suite of one spec with its verdicts.tsv, and a stand-in for slugs that answers as
    slugs does without solving anything."""
    suite = tmp_path / "suite"
    suite.mkdir()
    (suite / name).write_text(text)
    (suite / "verdicts.tsv").write_text("file\tformat\tinput_bits\toutput_bits\tslugs_verdict"
                                        f"\tslugs_seconds\n{name}\t{fmt}\t1\t1\t"
                                        "realizable\t0.01\n")
    stand_in = tmp_path / "slugs"
    stand_in.write_text("#!/bin/sh\necho 'RESULT: Specification is realizable.'\n")
    stand_in.chmod(0o755)
    return suite, stand_in


def test_slugs_bench_alternates_with_a_stand_in_binary(tmp_path):
    from services.cli.bench_slugs import meets_goal, run_slugs_bench
    suite, stand_in = _one_spec_suite(tmp_path, "tiny.slugsin",
                                      "[INPUT]\na\n[OUTPUT]\nb\n[SYS_TRANS]\n| ! b' a'\n", "slugsin")
    lines: list[str] = []
    rows = run_slugs_bench(suite, stand_in, out=lines.append, timeout_s=120,
                           solve_only=lambda path, limit: {"seconds": 0.001})
    assert [(r["cmd_verdict"], r["slugs_run_verdict"]) for r in rows] == [
        ("realizable", "realizable")]
    assert rows[0]["cmd_s"] > 0 and rows[0]["solve_over_slugs"] is not None
    assert lines[-1].startswith("suite: command") and "VERDICT DIFFERS" not in "".join(lines)
    # the header says which specrepair it timed: the compiled launcher or Python
    from services.cli import launcher
    from services.cli.bench_slugs import ours_command
    assert lines[1].startswith("specrepair: ")
    assert ("the compiled launcher (" in lines[1]) == launcher.is_compiled(Path(ours_command()[0]))
    with pytest.raises(FileNotFoundError):
        run_slugs_bench(suite, tmp_path / "none", out=lines.append, timeout_s=1)
    assert meets_goal(0.3, 0.05) and not meets_goal(0.4, 0.05)
    assert meets_goal(1.0, 1.0) and not meets_goal(1.1, 1.0) and meets_goal(5.0, None)


def test_slugs_bench_translates_a_structured_spec_from_a_relative_suite(tmp_path, monkeypatch):
    from services.cli.bench_slugs import run_slugs_bench
    _, stand_in = _one_spec_suite(tmp_path, "tiny.structuredslugs",
                                  "[INPUT]\na\n[OUTPUT]\nb\n[SYS_TRANS]\n!b' | a'\n", "structured")
    compiler = tmp_path / "slugs-src" / "tools" / "StructuredSlugsParser" / "compiler.py"
    compiler.parent.mkdir(parents=True)
    # a stand-in for slugs' compiler: it reads the file it is given from its own directory
    compiler.write_text("import sys\nopen(sys.argv[1]).read()\n"
                        "print('[INPUT]\\na\\n[OUTPUT]\\nb\\n')\n")
    monkeypatch.chdir(tmp_path)
    lines: list[str] = []
    rows = run_slugs_bench(Path("suite"), stand_in, out=lines.append, timeout_s=120,
                           compiler=compiler, solve_only=lambda path, limit: {"seconds": 0.001})
    assert [r.get("slugs_run_verdict") for r in rows] == ["realizable"], lines


def test_slugs_bench_times_the_command_with_the_jobs_asked_for(tmp_path):
    from services.cli.bench_slugs import run_slugs_bench
    suite, stand_in = _one_spec_suite(tmp_path, "tiny.slugsin",
                                      "[INPUT]\na\n[OUTPUT]\nb\n[SYS_TRANS]\n| ! b' a'\n", "slugsin")
    lines: list[str] = []
    rows = run_slugs_bench(suite, stand_in, out=lines.append, timeout_s=120, jobs=1,
                           solve_only=lambda path, limit: {"seconds": 0.001})
    assert lines[0].startswith("specrepair synth --jobs 1: one process, CUDD's group sifting")
    assert rows[0]["cmd_verdict"] == "realizable"


@pytest.mark.parametrize("argv, message", [
    (["bench", "synth", "--slugs", "/bin/true", "--jobs", "3"], "--jobs is 1 or 2"),
    (["bench", "synth", "--jobs", "1"], "beside --slugs"),
    (["bench", "bus", "--jobs", "1"], "are options of 'synth'"),
])
def test_bench_jobs_is_checked_before_anything_runs(capsys, argv, message):
    from services.cli import main
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1 and message in captured.err
