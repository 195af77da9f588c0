"""``specrepair ground``: ground an instruction in a scene, without a running stack."""

from __future__ import annotations

import argparse
import sys

import msgspec

from common.scenes import SceneError, load_scene
from services.cli.errors import CommandError
from services.cli.output import (MAX_BATCH_BYTES, MAX_MODEL_BYTES, print_json, read_input,
                                 read_input_text, terminal_text)


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "ground", help="ground an instruction to a GR(1) spec",
        description="Ground TEXT in --scene S, or every line of --batch F.jsonl "
                    '({"scene": PATH, "text": TEXT} per line).')
    parser.add_argument("text", nargs="*", metavar="TEXT", help="the instruction")
    parser.add_argument("--scene", metavar="S", help="built-in scene name or scene file path")
    parser.add_argument("--batch", metavar="F.jsonl", help="ground every line of this file")
    parser.add_argument("--json", action="store_true", help="print JSON (one line per batch item)")
    parser.add_argument("--model", metavar="FILE", help="a model file (default: the packaged one)")
    parser.set_defaults(func=run)


def result_document(reply) -> dict:
    """The JSON of docs/cli.md: task, scopes, formulas, spec (structured slugs), plus what else we know."""
    return {"task": reply.task,
            "scopes": [msgspec.to_builtins(s) for s in reply.scopes],
            "formulas": [msgspec.to_builtins(c) for c in reply.formulas],
            "spec": reply.spec_text,
            "references": dict(reply.references),
            "problems": list(reply.problems),
            "clarifications": [msgspec.to_builtins(c) for c in reply.clarifications],
            "plan": reply.plan, "nothing_to_do": reply.nothing_to_do,
            "grounding": msgspec.to_builtins(reply.grounding)}


def _model(args):
    if not args.model:
        return None
    from services.grounder.model import DCGModel
    data = read_input(args.model, max_bytes=MAX_MODEL_BYTES)
    try:
        return DCGModel.from_bytes(data)
    except (OSError, ValueError) as exc:
        raise CommandError(f"cannot load model {args.model}: {exc}") from None


def _print_human(reply, out=None) -> None:
    out = sys.stdout if out is None else out  # (the stdout of now, not of the import)
    if reply.plan:
        print(terminal_text(f"# {reply.plan}", one_line=True), file=out)
    for scope in reply.scopes:
        print(f"{scope.action:<7} {scope.gripper:<6} {scope.object}", file=out)
    for problem in reply.problems:  # (they quote the instruction's words)
        print(terminal_text(f"! {problem}", one_line=True), file=out)
    for clarification in reply.clarifications:
        options = " | ".join(f"{c.object} ({c.distinct})" for c in clarification.candidates)
        print(terminal_text(f"? {clarification.reason} {clarification.span.words!r}: {options}",
                            one_line=True), file=out)
    if reply.spec_text:
        print(file=out)
        print(terminal_text(reply.spec_text), file=out)


def run(args: argparse.Namespace) -> int:
    from services.grounder.core import GroundingFailed
    try:
        return _run(args)
    except GroundingFailed as exc:  # the grounder's own failure: the system's, status 1
        raise CommandError(str(exc), status=1) from None


def _run(args: argparse.Namespace) -> int:
    from services.grounder.core import ground
    model = _model(args)
    if args.batch:
        if args.text or args.scene:
            raise CommandError("--batch takes no TEXT and no --scene (each line names its scene)")
        lines = read_input_text(args.batch, max_bytes=MAX_BATCH_BYTES).splitlines()
        scenes = {}
        items = []
        for number, line in enumerate(lines, 1):
            if not line.strip():
                continue
            try:
                item = msgspec.json.decode(line)
                scene_name, text = item["scene"], item["text"]
                if not isinstance(scene_name, str) or not isinstance(text, str):
                    raise TypeError
                if scene_name not in scenes:
                    scenes[scene_name] = load_scene(scene_name)
            except SceneError as exc:
                raise CommandError(f"{args.batch}:{number}: {exc}") from None
            except (msgspec.DecodeError, KeyError, TypeError):
                raise CommandError(f'{args.batch}:{number}: not a {{"scene": ..., "text": ...}} '
                                   f"JSON line") from None
            items.append((scenes[scene_name], text))
        for scene, text in items:
            reply = ground(text, scene, model)
            if args.json:
                print_json(result_document(reply))
            else:
                print(terminal_text(f"# {scene.name}: {text}", one_line=True))
                _print_human(reply)
        return 0
    if not args.scene:
        raise CommandError("--scene S is required (or --batch F.jsonl)")
    text = " ".join(args.text)
    if not text.strip():
        raise CommandError("no instruction TEXT given")
    try:
        scene = load_scene(args.scene)
    except SceneError as exc:
        raise CommandError(str(exc)) from None
    reply = ground(text, scene, model)
    if args.json:
        print_json(result_document(reply))
    else:
        _print_human(reply)
    # as for `session`: 2 for an instruction it could not understand (nothing to do and nothing
    # to ask about), with the reason on stderr; a phrase to ask about is understood so far
    if reply.scopes or reply.clarifications or reply.nothing_to_do:
        return 0
    reason = reply.problems[0] if reply.problems else "nothing to pick up, drop or stack"
    print(f"specrepair ground: not understood: {terminal_text(reason, one_line=True)}",
          file=sys.stderr)
    return 2
