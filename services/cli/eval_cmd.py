"""``specrepair eval grounding``: the paper's grounding table on the project's corpus."""

from __future__ import annotations

import argparse

from services.cli.errors import CommandError
from services.cli.output import print_json


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("eval", help="evaluations (grounding)")
    parser.add_argument("what", choices=["grounding"], help="what to evaluate")
    parser.add_argument("--folds", type=int, default=5, help="k of k-fold CV (default 5)")
    parser.add_argument("--seed", type=int, default=0, help="shuffle seed of the folds")
    parser.add_argument("--dev", metavar="DIR", help="instead, score a development set of "
                        "cases in DIR (*.jsonl with scenes/ beside), per tag, misses listed")
    parser.add_argument("--json", action="store_true")
    parser.set_defaults(func=run)


def _run_dev(args: argparse.Namespace) -> int:
    from services.grounder.evaluation import score_dev
    try:
        result = score_dev(args.dev)
    except (OSError, ValueError, KeyError) as exc:
        raise CommandError(f"cannot score {args.dev}: {exc}") from None
    if args.json:
        print_json(result)
        return 0
    print(f"development set {args.dev}: right {result['right']}/{result['total']}, "
          f"safe {result['safe']}, wrong {result['wrong']}")
    print(f"  {'tag':<24} {'right':>5} {'safe':>5} {'wrong':>5}")
    for tag_name, row in sorted(result["tags"].items()):
        print(f"  {tag_name:<24} {row['right']:>5} {row['safe']:>5} {row['wrong']:>5}")
    for miss in result["misses"]:
        print(f"{miss['outcome']} {miss['id']}: {miss['text']!r} got {miss['got']} expected "
              f"{miss['expect']}" + (f" (asked about {miss['asked']})" if miss["asked"] else "")
              + (f" ({'; '.join(miss['problems'])})" if miss["problems"] else ""))
    return 0


def run(args: argparse.Namespace) -> int:
    from services.grounder.evaluation import NEAR_DUPLICATE, PAPER, evaluate, format_table
    if args.dev:
        return _run_dev(args)
    if args.folds < 2:
        raise CommandError("--folds must be at least 2")
    table = evaluate(k=args.folds, seed=args.seed)
    if args.json:
        rows = {task: {name: {"correct": s.correct, "total": s.total, "wrong": s.wrong}
                       for name, s in row.items()} for task, row in table["rows"].items()}
        print_json({"instructions": table["instructions"], "k": table["k"], "rows": rows,
                    "paper": {t: {"correct": c, "total": n} for t, (c, n) in PAPER.items()},
                    "mistakes": {"correct": table["mistakes"].correct,
                                 "total": table["mistakes"].total,
                                 "wrong": table["mistakes"].wrong},
                    "folds": {"by": "instruction; near-duplicates (word-bigram Jaccard >= "
                                    f"{NEAR_DUPLICATE}, transitively) in one fold",
                              "groups": table["groups"], "seed": table["seed"]},
                    "seconds": table["seconds"]})
    else:
        print(format_table(table))
    return 0
