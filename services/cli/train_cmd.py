"""``specrepair train [grounder|speech]``: rebuild the models from the corpus (both by
default)."""

from __future__ import annotations

import argparse
import sys

from services.cli.errors import CommandError
from services.cli.output import print_json

MODELS = ("grounder", "speech")


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "train", help="train the grounding model and the speech model on the corpus",
        description="grounder: re-annotate the corpus source, train the DCG model on all of it, "
                    "and write the model file (default: the packaged one, "
                    "services/grounder/data/). speech: build the recognizer's language model "
                    "and pronunciation dictionary from the corpus texts and the answer phrases "
                    "(default: services/dialog/data/speech/). Without a name, both, in that "
                    "order.")
    parser.add_argument("models", nargs="*", metavar="MODEL", choices=[[], *MODELS],
                        help="grounder, speech (default both)")
    parser.add_argument("--out", metavar="PATH",
                        help="where to write the model (a file for grounder, a directory for "
                             "speech; with one MODEL only)")
    parser.add_argument("--l2", type=float, default=None, help="L2 penalty (default 0.1)")
    parser.add_argument("--no-rebuild", action="store_true",
                        help="train on corpus.jsonl as it is, without re-annotating the source")
    parser.add_argument("--json", action="store_true")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    models = list(dict.fromkeys(args.models)) or list(MODELS)
    unknown = [m for m in models if m not in MODELS]
    if unknown:
        raise CommandError(f"unknown model {', '.join(unknown)}; known: {', '.join(MODELS)}")
    if args.out and len(models) != 1:
        raise CommandError("--out needs exactly one MODEL (grounder or speech)")
    infos = {}
    if "grounder" in models:
        infos["grounder"] = _train_grounder(args)
    if "speech" in models:
        infos["speech"] = _train_speech(args)
    if args.json:
        print_json(infos if len(infos) > 1 else next(iter(infos.values())))
    return 0


def _train_grounder(args: argparse.Namespace) -> dict:
    from services.grounder import corpus, corpus_build
    from services.grounder.model import packaged_model_path
    from services.grounder.training import DEFAULT_L2, train, training_examples
    if not args.no_rebuild:
        annotations = corpus_build.build()
        bad = [a for a in annotations if a.problems]
        if bad:
            raise CommandError(f"{len(bad)} corpus entries do not check out, first "
                               f"{bad[0].entry.id}: {bad[0].problems[0]}")
    entries = corpus.load_corpus()
    model = train(training_examples(entries), l2=args.l2 if args.l2 else DEFAULT_L2)
    out = args.out or str(packaged_model_path())
    try:
        model.save(out)
    except OSError as exc:
        raise CommandError(f"cannot write {out}: {exc.strerror}") from None
    info = dict(model.info, model=out)
    if not args.json:
        print(f"trained on {info['examples']} instructions ({info['factors']} factors, "
              f"{info['features']} features) in "
              f"{info['extract_seconds'] + info['optimize_seconds']:.2f} s; wrote {out}",
              file=sys.stdout)
    return info


def speech_corpus() -> tuple[list[str], list[list[str]]]:
    """The grounder's corpus as the dialog's speech model is built from it: each instruction's
    text, and its parse trees (the command line hands them over: services do not read each
    other's files)."""
    import msgspec

    from services.grounder.corpus import CORPUS_FILE, data_path, load_corpus
    try:
        entries = load_corpus()
    except OSError as exc:
        raise CommandError(f"cannot read the corpus {data_path(CORPUS_FILE)}: "
                           f"{exc.strerror}") from None
    except msgspec.MsgspecError as exc:
        raise CommandError(f"the corpus {data_path(CORPUS_FILE)} is not well formed: "
                           f"{exc}") from None
    # what people said is what the recognizer must hear; the parses are of what the grammar reads
    return [e.said or e.text for e in entries], [e.parse for e in entries]


def _train_speech(args: argparse.Namespace) -> dict:
    from pathlib import Path

    from services.dialog.audio import RecognitionError
    from services.dialog.speech_model import MODEL_DIR, build_model
    out = Path(args.out) if args.out else MODEL_DIR
    texts, parses = speech_corpus()
    try:
        manifest = build_model(texts, parses, out)
    except RecognitionError as exc:
        raise CommandError(str(exc)) from None
    except OSError as exc:
        raise CommandError(f"cannot write the speech model to {out}: {exc.strerror}") from None
    info = {key: manifest[key] for key in ("instructions", "answers", "utterances", "words",
                                           "corrected", "not_in_cmudict", "inputs_sha256")}
    info["model"] = str(out)
    if not args.json:
        print(f"speech model: {info['utterances']} utterances, {info['words']} words; corrected "
              f"{len(info['corrected'])} typos, {len(info['not_in_cmudict'])} words not in the "
              f"CMU dictionary; wrote {out}", file=sys.stdout)
    return info
