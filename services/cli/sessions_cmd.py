"""``specrepair sessions [ID]``: the sessions in the dialog's store, or everything about one."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from services.cli.errors import CommandError
from services.cli.output import print_json, terminal_text
from services.dialog.store import SessionStore, StoreError, default_path


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "sessions", help="list the stored dialog sessions (or show one)",
        description=f"Sessions in the dialog's SQLite store (default {default_path()}).")
    parser.add_argument("id", nargs="?", metavar="ID", help="show this session in full")
    parser.add_argument("--store", metavar="FILE", help="another session store file")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--export", metavar="FILE", help="write every session as a row into "
                        "FILE.csv or FILE.jsonl (for a study: scene, instruction, questions, "
                        "answers, outcome, times, run id)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    path = args.store or default_path()
    if args.store and not args.store.endswith((".sqlite", ".db")):
        raise CommandError(f"--store {args.store} is not a .sqlite file")
    if args.export is not None:
        return _export(Path(path), args.export, args.json)
    if not Path(path).exists():
        if args.id:
            raise CommandError(f"no session {args.id!r}: there is no session store {path}")
        if args.json:
            print_json({"store": str(path), "sessions": []})
        else:
            print(f"no sessions in {path}")
        return 0
    try:
        with SessionStore(path) as store:
            if args.id:
                found = store.session(args.id)
                if found is None:
                    raise CommandError(f"no session {args.id!r} in {path}")
                _show(found, args.json)
                return 0
            listed = store.sessions()
    except StoreError as exc:
        raise CommandError(str(exc), status=1) from None
    if args.json:
        print_json({"store": str(path), "sessions": listed})
        return 0
    if not listed:
        print(f"no sessions in {path}")
    for s in listed:
        when = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(s["started_at"]))
        outcome = ("complete" if s["task_complete"] else "executed" if s["executed"]
                   else s["verdict"] or s["state"])
        print(terminal_text(f"{s['id']}  {when}  {s['scene'] or '-':12}  {outcome:13}  "
                            f"{s['instruction']}", one_line=True))
    return 0


def _show(session: dict, as_json: bool) -> None:
    if as_json:
        print_json(session)
        return
    def show(line: str) -> None:  # the store is shared: its text is shown, never obeyed
        print(terminal_text(line, one_line=True))
    show(f"session {session['id']}: {session['state']}, verdict {session['verdict']}, "
         f"executed {session['executed']}, task complete {session['task_complete']}")
    for line in session["transcript"]:
        show(f"  {line['speaker']}: {line['text']}")
    for asked in session.get("clarifications", []):
        answer = f"answered {asked['answer']!r}" if asked["answer"] else "not answered"
        chosen = f", chose {asked['chosen']}" if asked["chosen"] else ""
        show(f"  which {asked['phrase']!r} ({', '.join(asked['candidates'])}): {answer}{chosen}")


def _export(path: Path, target: str, as_json: bool) -> int:
    """``--export FILE``: one row per session (``common.session_rows``), written whole or not
    at all."""
    from common.files import OutputFileError, write_file
    from common.session_rows import FORMATS, row_of, write_rows

    suffix = Path(target).suffix.lower()
    if suffix not in FORMATS:
        raise CommandError(f"--export {target}: the file must end in .csv or .jsonl")
    rows = []
    if path.exists():
        try:
            with SessionStore(path) as store:
                for listed in reversed(store.sessions(limit=1_000_000)):  # oldest first
                    found = store.session(listed["id"])
                    if found is not None:
                        rows.append(row_of(found))
        except StoreError as exc:
            raise CommandError(str(exc), status=1) from None
    try:
        write_file(Path(target), write_rows(rows, suffix))
    except OutputFileError as exc:
        raise CommandError(f"--export {target}: {exc}", status=1) from None
    if as_json:
        print_json({"store": str(path), "export": target, "sessions": len(rows)})
    else:
        print(terminal_text(f"wrote {len(rows)} sessions to {target}", one_line=True))
    return 0
