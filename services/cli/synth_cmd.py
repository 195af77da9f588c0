"""``specrepair synth FILE [--json] [--strategy OUT] [--counterstrategy OUT] [--repair]``.

FILE is ``.slugsin`` (by its suffix) or ``.structuredslugs`` (anything else). The verdict tells
``unsatisfiable`` (no environment at all lets the robot meet its goals) from ``unrealizable``.
With ``--repair`` the mined assumptions are accepted greedily, first ranked first, until the spec
is realizable or nothing is left to propose. ``--strategy`` / ``--counterstrategy`` write the
controller / counter-strategy as JSON (``common.strategy`` types) when the verdict has one.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import msgspec

from common.slugs_format import read_spec
from common.spec import SpecError
from services.cli.errors import CommandError
from services.cli.output import print_json


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "synth", help="check a GR(1) spec in slugs' format; optionally repair it",
        description=__doc__.split("\n\n")[1])
    parser.add_argument("file", metavar="FILE", help=".structuredslugs or .slugsin file")
    parser.add_argument("--json", action="store_true", help="one JSON document on stdout")
    parser.add_argument("--strategy", metavar="OUT", help="write the controller (JSON) to OUT")
    parser.add_argument("--counterstrategy", metavar="OUT",
                        help="write the environment's counter-strategy (JSON) to OUT")
    parser.add_argument("--repair", action="store_true",
                        help="mine and accept environment assumptions until realizable")
    parser.add_argument("--time-limit", type=float, default=600.0, metavar="S",
                        help="stop the solve after S seconds (default 600)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # Imported here: every command's module is loaded for the parser, and the synth's BDD
    # machinery would slow down the start of all of them.
    from services.synth.core import repair, synthesize
    from services.synth.errors import SynthError

    if not args.time_limit > 0:
        raise CommandError(f"--time-limit must be positive, not {args.time_limit}")
    try:
        spec = read_spec(args.file)
        if args.repair:
            outcome = repair(spec, want_strategy=bool(args.strategy),
                             time_limit_s=args.time_limit)
            counter = None
            if args.counterstrategy and outcome.verdict == "unrealizable":
                counter = synthesize(spec, want_counterstrategy=True, want_core=False,
                                     time_limit_s=args.time_limit).counterstrategy
        else:
            outcome = synthesize(spec, want_strategy=bool(args.strategy),
                                 want_counterstrategy=bool(args.counterstrategy),
                                 time_limit_s=args.time_limit)
            counter = outcome.counterstrategy
    except (SpecError, SynthError) as error:
        raise CommandError(f"{args.file}: {error}") from None
    _write(args.strategy, outcome.controller, "controller", outcome)
    _write(args.counterstrategy, counter, "counter-strategy", outcome)
    document = {"verdict": outcome.verdict, "seconds": round(outcome.seconds, 6),
                "core": [{"section": c.section, "formula": c.formula, "source": c.source}
                         for c in outcome.core]}
    if args.repair:
        document["assumptions"] = [{"formula": a.formula, "literals": a.literals}
                                   for a in outcome.assumptions]
        document["repaired_verdict"] = outcome.repaired_verdict
    if args.json:
        print_json(document)
    else:
        _print_text(document)
    return 0


def _write(path: str | None, strategy, what: str, outcome) -> None:
    if not path:
        return
    if strategy is None:
        verdict = outcome.repaired_verdict or outcome.verdict
        print(f"specrepair synth: no {what} to write: the spec is {verdict}", file=sys.stderr)
        return
    try:
        Path(path).write_bytes(msgspec.json.encode(strategy))
    except OSError as error:
        raise CommandError(f"cannot write {what} to {path!r}: {error}") from None


def _print_text(document: dict) -> None:
    print(f"{document['verdict']} ({document['seconds']:.3f} s)")
    for c in document["core"]:
        print(f"  core: [{c['section']}] {c['formula']}  # {c['source']}")
    for a in document.get("assumptions", []):
        print(f"  assumed: []<>({a['formula']})")
    if "repaired_verdict" in document:
        print(f"repaired: {document['repaired_verdict']}")
