"""``specrepair train``: rebuild the grounding model from the corpus."""

from __future__ import annotations

import argparse
import sys

from services.cli.errors import CommandError
from services.cli.output import print_json


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "train", help="train the grounding model on the corpus",
        description="Re-annotate the corpus source, train the DCG model on all of it, and write "
                    "the model file (default: the packaged one, services/grounder/data/).")
    parser.add_argument("--out", metavar="FILE", help="where to write the model")
    parser.add_argument("--l2", type=float, default=None, help="L2 penalty (default 0.1)")
    parser.add_argument("--no-rebuild", action="store_true",
                        help="train on corpus.jsonl as it is, without re-annotating the source")
    parser.add_argument("--json", action="store_true")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from services.grounder import corpus
    from services.grounder.model import DEFAULT_L2, packaged_model_path, train
    if not args.no_rebuild:
        annotations = corpus.build()
        bad = [a for a in annotations if a.problems]
        if bad:
            raise CommandError(f"{len(bad)} corpus entries do not check out, first "
                               f"{bad[0].entry.id}: {bad[0].problems[0]}")
    entries = corpus.load_corpus()
    model = train(corpus.training_examples(entries), l2=args.l2 if args.l2 else DEFAULT_L2)
    out = args.out or str(packaged_model_path())
    try:
        model.save(out)
    except OSError as exc:
        raise CommandError(f"cannot write {out}: {exc.strerror}") from None
    info = dict(model.info, model=out)
    if args.json:
        print_json(info)
    else:
        print(f"trained on {info['examples']} instructions ({info['factors']} factors, "
              f"{info['features']} features) in "
              f"{info['extract_seconds'] + info['optimize_seconds']:.2f} s; wrote {out}",
              file=sys.stdout)
    return 0
