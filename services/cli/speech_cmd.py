"""``specrepair speak TEXT --out F.wav`` and ``specrepair listen F.wav``: speech out and in."""

from __future__ import annotations

import argparse
from pathlib import Path

from services.cli.errors import CommandError
from services.cli.output import print_json


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    speak = subparsers.add_parser("speak", help="text to a WAV file (espeak-ng via pyttsx3)")
    speak.add_argument("text", metavar="TEXT")
    speak.add_argument("--out", required=True, metavar="F.wav")
    speak.add_argument("--json", action="store_true")
    speak.set_defaults(func=run_speak)

    listen = subparsers.add_parser(
        "listen", help="a WAV file to text (pocketsphinx with the grammar, or Vosk with "
                       "VOSK_MODEL)")
    listen.add_argument("wav", metavar="F.wav")
    listen.add_argument("--json", action="store_true")
    listen.set_defaults(func=run_listen)


def run_speak(args: argparse.Namespace) -> int:
    from services.dialog.speech_out import SpeechError, synthesize

    if not args.text.strip():
        raise CommandError("nothing to say: TEXT is empty")
    out = Path(args.out)
    if out.suffix.lower() != ".wav":
        raise CommandError(f"--out {args.out} must be a .wav file")
    try:
        data = synthesize(args.text)
        out.write_bytes(data)
    except SpeechError as exc:
        raise CommandError(str(exc), status=1) from None
    except OSError as exc:
        raise CommandError(f"cannot write {out}: {exc}") from None
    if args.json:
        print_json({"out": str(out), "bytes": len(data)})
    return 0


def run_listen(args: argparse.Namespace) -> int:
    from services.dialog.speech_in import Recognizer, RecognitionError

    try:
        data = Path(args.wav).read_bytes()
    except OSError as exc:
        raise CommandError(f"cannot read {args.wav}: {exc.strerror or exc}") from None
    recognizer = Recognizer()
    try:
        text = recognizer.transcribe(data)
    except RecognitionError as exc:
        raise CommandError(f"{args.wav}: {exc}") from None
    if args.json:
        print_json({"text": text, "engine": recognizer.engine})
    else:
        print(text)
    return 0
