"""``specrepair bench synth``; with ``--slugs PATH``: ``specrepair synth`` against a slugs binary,
run alternately spec by spec over the peer suite on this machine.

It sits in the command line, not in the synth service, because it times the command as a user
runs it (the launcher, the resident solver); without ``--slugs`` it runs the solver's own
benchmark against omega (``services.synth.bench``).

For each spec, three measurements:

- ``cmd_s``: the whole ``specrepair synth FILE --json`` command, process start included, as a
  user runs it (wall clock around the child process): the ``specrepair`` beside this Python
  (``scripts/setup``'s compiled launcher where it was built), with its bytecode compiled and the
  resident solver running (``services.cli.resident``), both made so before the first spec;
  ``SPECREPAIR_RESIDENT=0`` measures every command alone;
- ``slugs_s``: the whole ``slugs FILE.slugsin`` command, likewise. A ``.structuredslugs`` spec is
  first translated by slugs' own compiler (``tools/StructuredSlugsParser/compiler.py`` in slugs'
  source tree, found beside the binary or given with ``--slugs-compiler``); that translation is
  not timed, which favours slugs;
- ``solve_s``: our realizability fixpoint alone on the encoded game (no start, read or encode).

The two commands run in alternating order (ours first on even specs, slugs first on odd ones);
a spec that takes either of them under a second is run three times each way and the fastest run
of each kept, since on a shared machine small times are noisy. Ratios: ``cmd/slugs`` (the goal:
at most 1, or for a spec slugs decides in under 0.1 s, within 0.3 s of it) and ``solve/slugs``.
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from services.synth import bench as solver_bench
from services.synth.bench import (DEFAULT_TIMEOUT_S, SLOW_S, fmt_ratio, peer_specs_dir, ratio,
                                  same_verdict, show_seconds, time_solve_only)

QUICK_S = 1.0  # specs under this are measured three times each way
ROUNDS_QUICK = 3
SMALL_S = 0.1  # the goal's exception: specs slugs decides in under 0.1 s
SMALL_MARGIN_S = 0.3


def run_bench(*, out: Callable[[str], None], slugs: str | Path | None = None,
              slugs_compiler: str | Path | None = None, specs_dir: str | Path | None = None,
              only: str = "", jobs: int | None = None) -> list[dict]:
    """``specrepair bench synth``: the solver against omega over the peer suite
    (``services.synth.bench``), or with ``slugs`` the whole command against that binary."""
    if slugs is None:
        return solver_bench.run_bench(specs_dir, out=out, only=only)
    return run_slugs_bench(peer_specs_dir(specs_dir), slugs, out=out, timeout_s=DEFAULT_TIMEOUT_S,
                           only=only, slow_s=SLOW_S, compiler=slugs_compiler, jobs=jobs,
                           solve_only=time_solve_only)


def ours_command() -> list[str]:
    """How a user starts ``specrepair``: the command beside this interpreter (the compiled
    launcher, or pip's script where it was not built)."""
    from services.cli.launcher import default_target
    script = default_target()
    return [str(script)] if script.is_file() else [sys.executable, "-m", "services.cli"]


def launcher_line() -> str:
    """Which ``specrepair`` the bench runs."""
    from services.cli import launcher
    command = ours_command()
    if launcher.is_compiled(Path(command[0])):
        return f"specrepair: {command[0]}, the compiled launcher (no Python start for synth)"
    return f"specrepair: {' '.join(command)}, Python (the compiled launcher is not built here)"


def default_compiler(slugs: Path) -> Path:
    """slugs' structured-format compiler in the source tree the binary was built in."""
    return slugs.resolve().parent.parent / "tools" / "StructuredSlugsParser" / "compiler.py"


def run_slugs_bench(specs_dir: Path, slugs: str | Path, *, out: Callable[[str], None],
                    timeout_s: float, only: str = "", include_slow: bool = True,
                    slow_s: float = 30.0, compiler: str | Path | None = None,
                    solve_only: Callable[[Path, float], dict] | None = None,
                    jobs: int | None = None) -> list[dict]:
    """Measure both commands on every spec of ``specs_dir/verdicts.tsv``; print and return rows.

    ``jobs``: the ``--jobs`` of every ``specrepair synth`` run (None: the command's default)."""
    slugs = Path(slugs)
    if not slugs.is_file():
        raise FileNotFoundError(f"no slugs binary at {str(slugs)!r}")
    compiler = Path(compiler) if compiler else default_compiler(slugs)
    with (specs_dir / "verdicts.tsv").open() as handle:
        table = [r for r in csv.DictReader(handle, delimiter="\t")
                 if only in r["file"] and (include_slow or float(r["slugs_seconds"]) < slow_s)]
    from services.cli.synth_cmd import default_jobs
    options = ["--jobs", str(jobs)] if jobs else []
    used = jobs or default_jobs()
    out(f"specrepair synth --jobs {used}{' (its default here)' if not jobs else ''}: "
        + ("one process per variable ordering, the first answer taken" if used > 1 else
           "one process, CUDD's group sifting")
        + "; the solver alone: one process, group sifting")
    out(launcher_line())
    if table:
        out(warm_up(specs_dir / table[0]["file"], timeout_s, options))
    out(f"{'spec':52s} {'verdict':>13s} {'slugs_s':>8s} {'cmd_s':>8s} {'solve_s':>8s}"
        f" {'cmd/slugs':>9s} {'solve/slugs':>11s}")
    rows = []
    with tempfile.TemporaryDirectory(prefix="specrepair-bench-slugs-") as scratch:
        for k, r in enumerate(table):
            path = specs_dir / r["file"]
            row = {"file": r["file"], "slugs_verdict": r["slugs_verdict"]}
            try:
                slugsin = _as_slugsin(path, compiler, Path(scratch))
            except RuntimeError as error:
                row.update(error=str(error))
                rows.append(row)
                out(f"{r['file'][:52]:52s} cannot translate for slugs: {error}")
                continue
            ours_first = k % 2 == 0
            cmd, theirs = _alternate(path, slugsin, slugs, timeout_s, ours_first, options)
            if min(_or_inf(cmd), _or_inf(theirs)) < QUICK_S:
                for round_ in range(1, ROUNDS_QUICK):
                    again = _alternate(path, slugsin, slugs, timeout_s, (k + round_) % 2 == 0,
                                       options)
                    cmd, theirs = _faster(cmd, again[0]), _faster(theirs, again[1])
            solve = solve_only(path, timeout_s) if solve_only else {}
            row.update(
                cmd_verdict=cmd.get("verdict"), cmd_s=cmd.get("seconds"),
                slugs_run_verdict=theirs.get("verdict"), slugs_s=theirs.get("seconds"),
                solve_s=solve.get("seconds"),
                cmd_over_slugs=ratio(cmd.get("seconds"), theirs.get("seconds")),
                solve_over_slugs=ratio(solve.get("seconds"), theirs.get("seconds")))
            row["meets_goal"] = meets_goal(row["cmd_s"], row["slugs_s"])
            agree = all(same_verdict(v, r["slugs_verdict"]) for v in
                        (row["cmd_verdict"], row["slugs_run_verdict"]) if v is not None)
            rows.append(row)
            out(f"{r['file'][:52]:52s} {r['slugs_verdict']:>13s} {show_seconds(theirs):>8s}"
                f" {show_seconds(cmd):>8s} {show_seconds(solve):>8s} {fmt_ratio(row['cmd_over_slugs']):>9s}"
                f" {fmt_ratio(row['solve_over_slugs']):>11s}"
                f"{'' if agree else '  VERDICT DIFFERS'}"
                f"{'' if row['meets_goal'] else '  SLOWER'}  [{k + 1}/{len(table)}]")
    out(summary(rows))
    return rows


def warm_up(spec: Path, timeout_s: float, options: list[str] = ()) -> str:
    """Make the command what a user's installed one is before timing it: the project's
    bytecode compiled, and the resident solver started by one untimed run (unless
    ``SPECREPAIR_RESIDENT`` turns it off). The line that says which."""
    import compileall
    import os

    from services.cli import resident
    root = Path(__file__).resolve().parents[2]   # the project's folder
    for folder in ("common", "services"):
        compileall.compile_dir(root / folder, quiet=1)
    _time_ours(spec, timeout_s, options)
    if not resident.enabled():
        return f"resident solver: off ({resident.ENV}={os.environ.get(resident.ENV)})"
    path = resident.socket_path()
    if path is None:
        return "resident solver: no safe directory for its socket; every command ran alone"
    end = time.monotonic() + 30
    while time.monotonic() < end:
        if resident.answers(path):
            return "resident solver: on (started by an untimed run)"
        time.sleep(0.1)
    return "resident solver: did not start; every command ran alone"


def meets_goal(cmd_s: float | None, slugs_s: float | None) -> bool:
    """The goal: no slower than slugs, or within 0.3 s of it on a spec under 0.1 s."""
    if cmd_s is None:
        return False
    if slugs_s is None:  # slugs timed out and we did not
        return True
    return cmd_s <= slugs_s or (slugs_s < SMALL_S and cmd_s <= slugs_s + SMALL_MARGIN_S)


def summary(rows: list[dict]) -> str:
    """Totals over the specs both commands decided, and how many specs meet the goal."""
    both = [r for r in rows if r.get("cmd_s") is not None and r.get("slugs_s") is not None]
    cmd = sum(r["cmd_s"] for r in both)
    theirs = sum(r["slugs_s"] for r in both)
    solved = [r for r in both if r.get("solve_s") is not None]
    solve = sum(r["solve_s"] for r in solved)
    solve_slugs = sum(r["slugs_s"] for r in solved)
    faster = sum(1 for r in both if r["cmd_s"] <= r["slugs_s"])
    goal = sum(1 for r in rows if r.get("meets_goal"))
    return (f"suite: command {cmd:.2f} s vs slugs {theirs:.2f} s"
            f" (ratio {fmt_ratio(ratio(cmd, theirs))});"
            f" solver alone {solve:.2f} s (ratio {fmt_ratio(ratio(solve, solve_slugs))});"
            f" command no slower on {faster}/{len(both)}; goal met on {goal}/{len(rows)}")


def _as_slugsin(path: Path, compiler: Path, scratch: Path) -> Path:
    """The spec as slugsin: itself, or slugs' compiler's translation (not timed)."""
    if path.suffix == ".slugsin":
        return path
    if not compiler.is_file():
        raise RuntimeError(f"no slugs compiler at {str(compiler)!r} (use --slugs-compiler)")
    target = scratch / (path.stem + ".slugsin")
    with target.open("w") as handle:
        # the compiler runs in its own directory: the spec is named by its absolute path
        done = subprocess.run([sys.executable, str(compiler), str(path.resolve())], stdout=handle,
                              stderr=subprocess.PIPE, cwd=compiler.parent, timeout=600)
    if done.returncode != 0 or target.stat().st_size == 0:
        raise RuntimeError(f"slugs' compiler failed: {done.stderr.decode(errors='replace')[-200:]}")
    return target


def _alternate(spec: Path, slugsin: Path, slugs: Path, timeout_s: float,
               ours_first: bool, options: list[str]) -> tuple[dict, dict]:
    jobs = [lambda: _time_ours(spec, timeout_s, options),
            lambda: _time_slugs(slugs, slugsin, timeout_s)]
    if not ours_first:
        jobs.reverse()
    first, second = jobs[0](), jobs[1]()
    return (first, second) if ours_first else (second, first)


def _time_ours(spec: Path, timeout_s: float, options: list[str] = ()) -> dict:
    argv = [*ours_command(), "synth", str(spec), "--json", "--time-limit", f"{timeout_s:g}",
            *options]
    done, seconds = _run(argv, timeout_s)
    if done is None:
        return {"seconds": None, "error": "timeout"}
    if done.returncode != 0:
        return {"seconds": None, "error": f"exit {done.returncode}"}
    return {"seconds": seconds, "verdict": json.loads(done.stdout)["verdict"]}


def _time_slugs(slugs: Path, slugsin: Path, timeout_s: float) -> dict:
    done, seconds = _run([str(slugs), str(slugsin)], timeout_s)
    if done is None:
        return {"seconds": None, "error": "timeout"}
    text = (done.stdout + done.stderr).decode(errors="replace")
    if "Specification is realizable" in text:
        verdict = "realizable"
    elif "Specification is unrealizable" in text:
        verdict = "unrealizable"
    else:
        return {"seconds": None, "error": f"exit {done.returncode}"}
    return {"seconds": seconds, "verdict": verdict}


def _run(argv: list[str], timeout_s: float):
    start = time.perf_counter()
    try:
        done = subprocess.run(argv, capture_output=True, timeout=timeout_s + 5.0,
                              stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        return None, None
    return done, time.perf_counter() - start


def _faster(a: dict, b: dict) -> dict:
    return b if _or_inf(b) < _or_inf(a) else a


def _or_inf(result: dict) -> float:
    seconds = result.get("seconds")
    return float("inf") if seconds is None else seconds
