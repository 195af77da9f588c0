"""``specrepair bench synth``: this solver and omega's on each peer spec, in the same run, and the
ratio to slugs' recorded time.

Each measurement runs in a fresh child process with its own time limit, so that one slow solver
cannot stall the table and every solver starts with a cold CUDD. Columns:

- ``ours_s``: the whole verdict as ``specrepair synth`` gives it (read, encode, solve, and the
  satisfiability check that tells unsatisfiable from unrealizable);
- ``solve_s``: our realizability fixpoint alone on the encoded game;
- ``omega_s``: ``omega.games.gr1.solve_streett_game`` plus ``is_realizable`` on the very same BDDs
  (copied into omega's manager), with slugs' semantics set (``moore=False``, ``plus_one=False``,
  ``qinit='\\A \\E'``); primed liveness is rewritten with a fresh system bit as
  ``peer-specs/README.md`` explains, since omega 0.4 rejects it;
- ``ours/slugs`` = ``ours_s / slugs_seconds`` and ``solve/omega`` = ``solve_s / omega_s``.
"""

from __future__ import annotations

import csv
import multiprocessing
import os
import sys
import time
from pathlib import Path
from collections.abc import Callable
from typing import TextIO

SLOW_S = 30.0
DEFAULT_TIMEOUT_S = 300.0


PEER_SPECS_ENV = "SPECREPAIR_PEER_SPECS"


class NoPeerSuite(LookupError):
    """No peer suite was named: the project ships none."""


def peer_specs_dir(specs_dir: str | Path | None = None) -> Path:
    """The peer suite (a folder with ``verdicts.tsv``): ``specs_dir``, else
    ``$SPECREPAIR_PEER_SPECS``; ``NoPeerSuite`` when neither names one."""
    if specs_dir is not None:
        return Path(specs_dir)
    if not os.environ.get(PEER_SPECS_ENV):
        raise NoPeerSuite(f"no peer suite: give --specs DIR or set {PEER_SPECS_ENV}")
    return Path(os.environ[PEER_SPECS_ENV])


def run_bench(specs_dir: str | Path | None = None, *, include_slow: bool = True,
              out: TextIO | Callable[[str], None] = sys.stdout,
              timeout_s: float = DEFAULT_TIMEOUT_S, only: str = "") -> list[dict]:
    """Time both solvers on every spec of ``specs_dir/verdicts.tsv``; print and return the rows.

    ``specs_dir`` defaults to ``peer_specs_dir()``; ``out`` is a text file or a function taking
    one line. Without ``include_slow`` the specs slugs needs 30 s or more for are left out (the
    conformance test covers the rest); ``only`` keeps the files whose name contains it.
    (``specrepair bench synth --slugs PATH`` measures the whole command against a slugs binary
    instead: ``services/cli/bench_slugs.py``.)
    """
    specs_dir = peer_specs_dir(specs_dir)
    emit = out if callable(out) and not hasattr(out, "write") else (
        lambda line: print(line, file=out, flush=True))
    with (specs_dir / "verdicts.tsv").open() as handle:
        table = list(csv.DictReader(handle, delimiter="\t"))
    table = [r for r in table if (include_slow or float(r["slugs_seconds"]) < SLOW_S)
             and only in r["file"]]
    rows = []
    header = (f"{'spec':58s} {'slugs':>13s} {'slugs_s':>8s} {'ours_s':>8s} {'solve_s':>8s}"
              f" {'omega_s':>8s} {'ours/slugs':>10s} {'solve/omega':>11s}")
    emit(header)
    for k, r in enumerate(table, start=1):
        path = specs_dir / r["file"]
        ours = _measure(_ours, path, timeout_s)
        solve = _measure(_solve_only, path, timeout_s)
        omega = _measure(_omega, path, timeout_s)
        slugs_s = float(r["slugs_seconds"])
        row = {"file": r["file"], "slugs_verdict": r["slugs_verdict"], "slugs_s": slugs_s,
               "ours_verdict": ours.get("verdict"), "ours_s": ours.get("seconds"),
               "solve_s": solve.get("seconds"), "omega_verdict": omega.get("verdict"),
               "omega_s": omega.get("seconds"),
               "ours_over_slugs": ratio(ours.get("seconds"), slugs_s),
               "solve_over_omega": ratio(solve.get("seconds"), omega.get("seconds"))}
        agree = same_verdict(row["ours_verdict"], r["slugs_verdict"]) and (
            row["omega_verdict"] is None
            or same_verdict(row["omega_verdict"], r["slugs_verdict"]))
        rows.append(row)
        emit(f"{r['file'][:58]:58s} {r['slugs_verdict']:>13s} {slugs_s:8.3f}"
              f" {show_seconds(ours):>8s} {show_seconds(solve):>8s} {show_seconds(omega):>8s}"
              f" {fmt_ratio(row['ours_over_slugs']):>10s}"
              f" {fmt_ratio(row['solve_over_omega']):>11s}"
              f"{'' if agree else '  VERDICT DIFFERS'}  [{k}/{len(table)}]")
    emit(summary(rows))
    return rows


def summary(rows: list[dict]) -> str:
    """Totals over the suite: our time against slugs' and against omega's."""
    timed = [r for r in rows if r["ours_s"] is not None]
    ours = sum(r["ours_s"] for r in timed)
    slugs = sum(r["slugs_s"] for r in timed)
    both = [r for r in rows if r["solve_s"] is not None and r["omega_s"] is not None]
    faster = sum(1 for r in both if r["solve_s"] < r["omega_s"])
    omega_out = sum(1 for r in rows if r["omega_s"] is None)
    return (f"suite: ours {ours:.2f} s vs slugs {slugs:.2f} s (ratio {fmt_ratio(ours / slugs if slugs else None)});"
            f" solve faster than omega on {faster}/{len(both)} specs"
            f"{f', omega timed out on {omega_out}' if omega_out else ''}")


def same_verdict(ours: str | None, slugs: str) -> bool:
    return ours is not None and ("unrealizable" if ours == "unsatisfiable" else ours) == slugs


def ratio(a: float | None, b: float | None) -> float | None:
    return a / b if a is not None and b else None


def fmt_ratio(x: float | None) -> str:
    return "-" if x is None else f"{x:.3f}"


def show_seconds(result: dict) -> str:
    return result.get("error", "?") if result.get("seconds") is None else f"{result['seconds']:.3f}"


def time_solve_only(path: Path, timeout_s: float) -> dict:
    """Our realizability fixpoint alone on the encoded game, in a child process: its seconds."""
    return _measure(_solve_only, path, timeout_s)


def _measure(job, path: Path, timeout_s: float) -> dict:
    """Run ``job(path)`` in a child process; its result dict, or an error after the timeout."""
    context = multiprocessing.get_context("fork")
    receive, send = context.Pipe(duplex=False)
    child = context.Process(target=_child, args=(job, str(path), send), daemon=True)
    child.start()
    send.close()
    if receive.poll(timeout_s):
        result = receive.recv()
    else:
        result = {"seconds": None, "error": "timeout"}
    child.kill()
    child.join()
    return result


def _child(job, path: str, send) -> None:
    sys.stdout = open(os.devnull, "w")  # omega prints its verdict explanation on stdout
    try:
        send.send(job(Path(path)))
    except Exception as error:  # reported in the table, not raised: the bench goes on
        send.send({"seconds": None, "error": type(error).__name__})


def _ours(path: Path) -> dict:
    from common.slugs_files import read_spec
    from services.synth.core import verdict_of
    start = time.perf_counter()
    verdict = verdict_of(read_spec(path), time_limit_s=3_600)
    return {"seconds": time.perf_counter() - start, "verdict": verdict}


def _solve_only(path: Path) -> dict:
    from common.slugs_files import read_spec
    from services.synth import gr1
    from services.synth.bdd_game import encode
    from services.synth.deadline import Deadline
    game = encode(read_spec(path))
    start = time.perf_counter()
    solution = gr1.solve(game, Deadline(3_600), stop_if_losing=True)
    return {"seconds": time.perf_counter() - start,
            "verdict": "realizable" if solution.realizable else "unrealizable"}


def _omega(path: Path) -> dict:
    from omega.games import gr1 as omega_gr1
    from common.slugs_files import read_spec
    from services.synth.bdd_game import encode
    game = encode(read_spec(path))
    aut = to_omega(game)
    start = time.perf_counter()
    z, _, _ = omega_gr1.solve_streett_game(aut)
    realizable = omega_gr1.is_realizable(z, aut)
    return {"seconds": time.perf_counter() - start,
            "verdict": "realizable" if realizable else "unrealizable"}


def to_omega(game):
    """An omega ``Automaton`` with the game's BDDs, slugs' semantics, state-based liveness."""
    from omega.symbolic import temporal as trl
    bdd = game.bdd
    names = game.inputs + game.outputs
    # omega's parser wants plain identifiers: the bits become v0, v1, ... in both managers
    plain = {name: f"v{k}" for k, name in enumerate(names)}
    for name, new in plain.items():
        bdd.declare(new, new + "'")
    renaming = {**plain, **{n + "'": v + "'" for n, v in plain.items()}}

    def moved(u):
        return bdd.copy(bdd.let(renaming, u), aut.bdd)

    aut = trl.Automaton()
    goals, holds, fresh, definitions = [], [], [], []
    aut.declare_variables(**{v: "bool" for v in plain.values()})
    for kind, formulas in (("goal", game.sys_liveness), ("hold", game.env_liveness)):
        for k, u in enumerate(formulas):
            if any(v.endswith("'") for v in bdd.support(u)):
                bit = f"{kind}{k}"
                aut.declare_variables(**{bit: "bool"})
                fresh.append(bit)
                definitions.append((bit, u))
                state = aut.add_expr(bit)
            else:
                state = None
            (goals if kind == "goal" else holds).append((state, u))
    aut.varlist["env"] = [plain[n] for n in game.inputs]
    aut.varlist["sys"] = [plain[n] for n in game.outputs] + fresh
    aut.moore = False
    aut.plus_one = False
    aut.qinit = r"\A \E"
    sys_action = moved(game.sys_trans)
    for bit, u in definitions:
        sys_action &= ~aut.bdd.apply("xor", aut.add_expr(f"{bit}'"), moved(u))
    aut.init["env"] = moved(game.env_init)
    aut.init["sys"] = moved(game.sys_init)
    aut.action["env"] = moved(game.env_trans)
    aut.action["sys"] = sys_action
    aut.win["[]<>"] = [state if state is not None else moved(u) for state, u in goals]
    aut.win["<>[]"] = [~(state if state is not None else moved(u)) for state, u in holds]
    aut.prime_varlists()
    return aut
