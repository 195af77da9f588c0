"""``specrepair synth FILE [--json] [--core] [--strategy OUT] [--counterstrategy OUT] [--repair]``.

FILE is ``.slugsin`` (by its suffix) or ``.structuredslugs`` (anything else). The verdict tells
``unsatisfiable`` (no environment at all lets the robot meet its goals) from ``unrealizable``.
``--core`` adds a minimal core: the system conjuncts that conflict. With ``--repair`` the mined
assumptions are accepted greedily, first ranked first, until the spec is realizable or nothing
is left to propose. ``--strategy`` / ``--counterstrategy`` write the controller /
counter-strategy as JSON (``common.strategy`` types) when the verdict has one. With two CPUs the
spec is solved twice at once, each with its own way of reordering the BDD variables, and the
first answer is taken (``--jobs 1``: once).
"""

from __future__ import annotations

import argparse
import sys

from services.cli.errors import CommandError

# The solver (CUDD) is imported in the solver's process only, when the command runs.

# The variable orderings (``services.synth.cudd.ORDERINGS``) raced for each number of jobs: one
# job keeps the process's own (CUDD's group sifting).
ORDERINGS_BY_JOBS = {1: (), 2: ("group", "paired")}


def default_jobs() -> int:
    """2 when this process may run on two CPUs or more, else 1."""
    import os
    try:
        cpus = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cpus = os.cpu_count() or 1
    return 2 if cpus >= 2 else 1


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "synth", help="check a GR(1) spec in slugs' format; optionally repair it",
        description=__doc__.split("\n\n")[1])
    parser.add_argument("file", metavar="FILE", help=".structuredslugs or .slugsin file")
    parser.add_argument("--json", action="store_true", help="one JSON document on stdout")
    parser.add_argument("--core", action="store_true",
                        help="also find a minimal core of the conflicting system conjuncts")
    parser.add_argument("--strategy", metavar="OUT", help="write the controller (JSON) to OUT")
    parser.add_argument("--counterstrategy", metavar="OUT",
                        help="write the environment's counter-strategy (JSON) to OUT")
    parser.add_argument("--repair", action="store_true",
                        help="mine and accept environment assumptions until realizable")
    parser.add_argument("--time-limit", type=float, default=600.0, metavar="S",
                        help="stop after S seconds: reading, building and solving (default 600)")
    parser.add_argument("--jobs", type=int, metavar="N",
                        help="solve in N processes at once, each reordering the BDD variables"
                             " its own way, and take the first answer: 1 or 2 (default 2 when"
                             " the command may use two CPUs, else 1)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if not 0 < args.time_limit <= 86_400:
        raise CommandError(f"--time-limit must be between 0 and 86400 s, not {args.time_limit}")
    if args.jobs is not None and args.jobs not in ORDERINGS_BY_JOBS:
        raise CommandError(f"--jobs must be 1 or 2, not {args.jobs}")
    from common.spec import SpecError
    from services.synth.errors import SolveTimeout, SynthError
    from services.synth.worker import WorkerDied, run_in_child
    job = _Job(file=args.file, repair=args.repair, core=args.core,
               strategy=bool(args.strategy), counterstrategy=bool(args.counterstrategy),
               time_limit_s=args.time_limit)
    try:
        outcome, counter = run_in_child(decide, job, limit_s=args.time_limit,
                                        orderings=ORDERINGS_BY_JOBS[args.jobs or default_jobs()])
    except (WorkerDied, SolveTimeout) as error:  # out of time is the system's failure (1)
        raise CommandError(f"{args.file}: {error}", status=1) from None
    except (SpecError, SynthError) as error:
        raise CommandError(f"{args.file}: {error}") from None
    _write(args.strategy, outcome.controller, "controller", outcome)
    _write(args.counterstrategy, counter, "counter-strategy", outcome)
    document = {"verdict": outcome.verdict, "seconds": round(outcome.seconds, 6)}
    if args.core:
        document["core"] = [{"section": c.section, "formula": c.formula, "source": c.source}
                            for c in outcome.core]
        document["core_minimal"] = outcome.core_minimal
    if args.repair:
        document["assumptions"] = [{"formula": a.formula, "literals": a.literals}
                                   for a in outcome.assumptions]
        document["repaired_verdict"] = outcome.repaired_verdict
    if args.json:
        from services.cli.output import print_json
        print_json(document)
    else:
        _print_text(document)
    return 0


class _Job:
    """What ``decide`` is asked to do (plain attributes: it crosses into the solver's process)."""

    def __init__(self, *, file: str, repair: bool, core: bool, strategy: bool,
                 counterstrategy: bool, time_limit_s: float):
        self.file, self.repair, self.core = file, repair, core
        self.strategy, self.counterstrategy = strategy, counterstrategy
        self.time_limit_s = time_limit_s


def decide(job: _Job):
    """Read, build and solve under one deadline; the outcome and the counter-strategy (if any).

    Runs in the solver's process; the verdict comes first, the core only when asked for.
    """
    from common.slugs_files import read_spec
    from services.synth.core import repair, synthesize
    from services.synth.deadline import Deadline
    deadline = Deadline(job.time_limit_s)
    spec = read_spec(job.file, check=deadline.check)
    if not job.repair:
        outcome = synthesize(spec, want_strategy=job.strategy,
                             want_counterstrategy=job.counterstrategy, want_core=job.core,
                             deadline=deadline)
        return outcome, outcome.counterstrategy
    outcome = repair(spec, want_strategy=job.strategy, want_core=job.core, deadline=deadline)
    counter = None
    if job.counterstrategy and outcome.verdict == "unrealizable":
        counter = synthesize(spec, want_counterstrategy=True, want_core=False,
                             deadline=deadline).counterstrategy
    return outcome, counter


def _write(path: str | None, strategy, what: str, outcome) -> None:
    if not path:
        return
    if strategy is None:
        verdict = outcome.repaired_verdict or outcome.verdict
        print(f"specrepair synth: no {what} to write: the spec is {verdict}", file=sys.stderr)
        return
    import msgspec

    from common.files import OutputFileError, write_file
    try:
        write_file(path, msgspec.json.encode(strategy))
    except OutputFileError as error:
        raise CommandError(f"the {what}: {error}") from None
    except OSError as error:
        raise CommandError(f"cannot write {what} to {path!r}: {error}") from None


def _print_text(document: dict) -> None:
    from services.cli.output import terminal_text
    print(f"{document['verdict']} ({document['seconds']:.3f} s)")
    for c in document.get("core", []):  # (the formulas and their sources come from the file)
        print(terminal_text(f"  core: [{c['section']}] {c['formula']}  # {c['source']}",
                            one_line=True))
    if document.get("core_minimal") is False:
        print("  (the core is not minimal: the time limit cut its search short)")
    for a in document.get("assumptions", []):
        print(terminal_text(f"  assumed: []<>({a['formula']})", one_line=True))
    if "repaired_verdict" in document:
        print(f"repaired: {document['repaired_verdict']}")
