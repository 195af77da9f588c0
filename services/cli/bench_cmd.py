"""``specrepair bench [NAME ...]``: the performance benchmarks, each a ratio against its
reference measured in the same run."""

from __future__ import annotations

import argparse
import importlib
import sys

from services.cli.errors import CommandError
from services.cli.output import print_json

# name -> (module with run_bench, what it measures)
BENCHMARKS = {
    "bus": ("services.cli.bench_bus", "service runner vs raw Zenoh get, same router"),
    "synth": ("services.cli.bench_slugs",
              "GR(1) solve time vs omega, and vs slugs' recorded time"),
    "ground": ("services.grounder.bench", "grounding time per sentence, training time"),
    "sim": ("services.robot.bench", "simulated time over wall time while executing"),
    "perceive": ("services.cli.bench_perceive", "milliseconds per 640x480 frame"),
    "session": ("services.cli.bench_session", "instruction to first question, answer to next step"),
    "flood": ("services.cli.bench_flood", "the next person told their place (or asked) after "
                                          "one client's flood of 500 instructions, against "
                                          "the first question alone"),
    "load": ("services.cli.bench_load", "N scripted people on M cells: completed, crossed, "
                                        "first question and wait in line p50/p95, sessions "
                                        "per minute"),
    "speech": ("services.cli.bench_speech", "speech in over synthetic voices: decoder settings "
                                            "tuned, then accuracy, grounding and decode time"),
    "web": ("services.cli.bench_web", "the web page in Chromium: page load, and the first live "
                                      "frame after 'Yes'"),
}


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "bench", help="performance benchmarks",
        description="Benchmarks: " + "; ".join(f"{k}: {v[1]}" for k, v in BENCHMARKS.items()))
    parser.add_argument("names", nargs="*", metavar="NAME",
                        help=f"benchmarks to run (default all): {', '.join(BENCHMARKS)}")
    parser.add_argument("--json", action="store_true", help="one JSON document of all results")
    synth = parser.add_argument_group("synth")
    synth.add_argument("--slugs", metavar="PATH",
                       help="synth: run this slugs binary beside 'specrepair synth', alternating"
                            " spec by spec (instead of omega)")
    synth.add_argument("--slugs-compiler", metavar="PATH",
                       help="synth: slugs' compiler.py for .structuredslugs specs (default: in"
                            " the source tree beside the binary)")
    synth.add_argument("--specs", metavar="DIR",
                       help="synth: the peer suite, a folder with verdicts.tsv (default"
                            " $SPECREPAIR_PEER_SPECS)")
    synth.add_argument("--only", default="", metavar="TEXT",
                       help="synth: only the specs whose file name contains TEXT")
    synth.add_argument("--jobs", type=int, metavar="N",
                       help="synth --slugs: time 'specrepair synth --jobs N' (default: its own"
                            " default)")
    parser.add_argument("--save-settings", action="store_true",
                        help="speech: write the tuned decoder settings into the package")
    parser.add_argument("--no-tune", action="store_true",
                        help="speech: measure the packaged decoder settings without tuning")
    parser.add_argument("--thresholds", action="store_true",
                        help="speech: tune only the rejection thresholds and the N-best margin"
                             " of the packaged decoder settings")
    speech = parser.add_argument_group("speech")
    speech.add_argument("--voices", default="", metavar="V1,V2",
                        help="speech: measure on these eval voices only (default all installed)")
    speech.add_argument("--limit", type=int, default=0, metavar="N",
                        help="speech: N instructions per voice (default 40)")
    speech.add_argument("--no-listen", action="store_true",
                        help="speech: do not time `specrepair listen`")
    speech.add_argument("--noise", default="", metavar="N1,N2",
                        help="speech: measure in noise instead of tuning: pink, babble "
                             "(comma-separated), with --snr; the quiet case first in the same run")
    speech.add_argument("--snr", default="", metavar="DB1,DB2",
                        help="speech --noise: the signal-to-noise ratios in dB (default 20,10,5)")
    load = parser.add_argument_group("load")
    load.add_argument("--users", type=int, default=12, metavar="N",
                      help="load: scripted people (default 12)")
    load.add_argument("--cells", type=int, default=2, metavar="M",
                      help="load: cells of the local stack (default 2; 1 to 8)")
    load.add_argument("--sweep", action="store_true",
                      help="load: for 1, 2 and 3 cells, and how throughput grows")
    load.add_argument("--no-execute", action="store_true",
                      help="load: plan only (each person's session ends with its plan)")
    parser.set_defaults(func=run)


def _progress(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    names = args.names or list(BENCHMARKS)
    unknown = [n for n in names if n not in BENCHMARKS]
    if unknown:
        raise CommandError(f"unknown benchmark {', '.join(unknown)}; known: {', '.join(BENCHMARKS)}")
    given = (("slugs", args.slugs), ("slugs_compiler", args.slugs_compiler),
             ("specs_dir", args.specs), ("only", args.only), ("jobs", args.jobs))
    synth_options = {k: v for k, v in given if v is not None and v != ""}
    if synth_options and "synth" not in names:
        raise CommandError("--slugs, --slugs-compiler, --specs, --only and --jobs are options of"
                           " 'synth'")
    from services.cli.synth_cmd import ORDERINGS_BY_JOBS
    if args.jobs is not None and (args.jobs not in ORDERINGS_BY_JOBS or not args.slugs):
        raise CommandError("--jobs is 1 or 2, and times 'specrepair synth' beside --slugs")
    if args.limit < 0:
        raise CommandError("--limit must be a positive number of instructions")
    if (args.users < 1 or not 1 <= args.cells <= 8) and "load" in names:
        raise CommandError("--users must be at least 1 and --cells 1 to 8")
    if args.thresholds and args.no_tune:
        raise CommandError("--thresholds tunes the thresholds: not with --no-tune")
    noise = None
    if args.noise or args.snr:
        from services.cli import speech_noise
        if not args.noise:
            raise CommandError("--snr is an option of --noise")
        if args.save_settings or args.thresholds:
            raise CommandError("--noise measures the packaged settings: not with "
                               "--save-settings or --thresholds")
        try:
            noise = (speech_noise.parse_noises(args.noise),
                     speech_noise.parse_snrs(args.snr or "20,10,5"))
        except ValueError as exc:
            raise CommandError(str(exc)) from None
        if names != ["speech"]:
            raise CommandError("--noise is an option of 'speech' alone")
    results: dict[str, object] = {}
    for name in names:
        module_name, what = BENCHMARKS[name]
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name != module_name:
                raise
            results[name] = {"available": False, "reason": f"{module_name} does not exist yet"}
            _progress(f"{name}: not available yet ({module_name} does not exist)")
            continue
        _progress(f"== bench {name}: {what}")
        if name == "speech" and noise is not None:
            from services.cli.bench_speech_noise import run_noise_bench
            try:
                results[name] = run_noise_bench(
                    _progress, noise[0], noise[1],
                    voices=[v for v in args.voices.split(",") if v] or None,
                    limit=args.limit or None)
            except ValueError as exc:
                raise CommandError(str(exc)) from None
            continue
        if name == "speech":
            options = {"save_settings": args.save_settings, "tune_settings": not args.no_tune,
                       "thresholds": args.thresholds,
                       "voices": [v for v in args.voices.split(",") if v] or None,
                       "limit": args.limit or None, "listen": not args.no_listen}
        elif name == "load":
            options = {"users": args.users, "cells": args.cells, "sweep": args.sweep,
                       "execute": not args.no_execute}
        else:
            options = synth_options if name == "synth" else {}
        try:
            results[name] = module.run_bench(out=_progress, **options)
        except RuntimeError as exc:  # web: no chromium, or no Playwright
            if name != "web":
                raise
            raise CommandError(str(exc)) from None
        except ValueError as exc:  # speech: a voice it does not know
            if name != "speech":
                raise
            raise CommandError(str(exc)) from None
        except FileNotFoundError as exc:  # a missing slugs binary or peer suite
            if name != "synth" or not options:
                raise
            raise CommandError(str(exc)) from None
        except LookupError as exc:
            from services.synth.bench import NoPeerSuite
            if not isinstance(exc, NoPeerSuite):
                raise
            # synth with no peer suite named (the project ships none): the others still run
            if len(names) == 1:
                raise CommandError(str(exc)) from None
            results[name] = {"available": False, "reason": str(exc)}
            _progress(f"{name}: not available ({exc})")
    if args.json:
        print_json(results)
    return 0
