"""``specrepair speak TEXT --out F.wav [--voice V]`` and ``specrepair listen F.wav``: speech out
and in."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from services.cli.errors import CommandError
from services.cli.output import MAX_WAV_BYTES, print_json, read_input


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    speak = subparsers.add_parser(
        "speak", help="text to a WAV file (Piper when installed, else espeak-ng via pyttsx3)")
    speak.add_argument("text", metavar="TEXT")
    speak.add_argument("--out", required=True, metavar="F.wav")
    speak.add_argument("--voice", metavar="V", default=None,
                       help="auto (default: Piper when installed, else espeak-ng en-us), piper, "
                            "or an espeak-ng voice (en-us, en-us+f2, mb-us1 with mbrola-us1)")
    speak.add_argument("--json", action="store_true")
    speak.set_defaults(func=run_speak)

    listen = subparsers.add_parser(
        "listen", help="a WAV file to text (pocketsphinx with the packaged speech model, or "
                       "Vosk with VOSK_MODEL)")
    listen.add_argument("wav", metavar="F.wav")
    listen.add_argument("--expect", choices=["instruction", "answer", "which"],
                        default="instruction",
                        help="decode as an instruction (the trigram model, default), as a "
                             "yes/no answer (the answers' grammar first) or as the answer to a "
                             "which-question (that grammar first)")
    listen.add_argument("--recognizer", choices=["pocketsphinx", "whisper"], default=None,
                        help="pocketsphinx (default) or whisper (faster-whisper tiny.en, the "
                             "whisper extra; falls back to pocketsphinx when missing)")
    listen.add_argument("--json", action="store_true",
                        help="the whole hearing: text, n-best list, confidence, rejection")
    listen.set_defaults(func=run_listen)


def run_speak(args: argparse.Namespace) -> int:
    from common.files import OutputFileError, write_file
    from services.dialog.speech_out import SpeechError, resolve_voice, synthesize

    if not args.text.strip():
        raise CommandError("nothing to say: TEXT is empty")
    out = Path(args.out)
    if out.suffix.lower() != ".wav":
        raise CommandError(f"--out {args.out} must be a .wav file")
    try:
        voice = resolve_voice(args.voice)
        data = synthesize(args.text, voice=voice)
        write_file(out, data)
    except SpeechError as exc:
        raise CommandError(str(exc), status=1) from None
    except OutputFileError as exc:
        raise CommandError(str(exc)) from None
    except OSError as exc:
        raise CommandError(f"cannot write {out}: {exc}") from None
    if args.json:
        print_json({"out": str(out), "bytes": len(data), "voice": voice})
    return 0


def run_listen(args: argparse.Namespace) -> int:
    from services.dialog.audio import RecognitionError
    from services.dialog.speech_in import Recognizer

    data = read_input(args.wav, max_bytes=MAX_WAV_BYTES)
    try:
        recognizer = Recognizer(recognizer=args.recognizer)
        hearing = recognizer.recognize(data, args.expect)
    except RecognitionError as exc:
        raise CommandError(f"{args.wav}: {exc}") from None
    if args.json:
        print_json(hearing.to_json())
    elif hearing.text:
        print(hearing.text)
    if hearing.text:
        return 0
    # speech it would not take, or none: input not understood (2), the reason on stderr
    why = hearing.reason or ("rejected" if hearing.rejected else "no words in the recording")
    print(f"specrepair listen: nothing taken as said: {' '.join(why.split())}", file=sys.stderr)
    return 2
