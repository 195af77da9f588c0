"""The command line starts cheaply: ``--help`` lists every command from the table without
importing any command module, and a command imports only its own module, never the solver,
Zenoh or the simulator before it runs."""

from __future__ import annotations

import argparse
import importlib
import json
import subprocess
import sys

from services.cli import COMMANDS, build_parser, command_modules

HEAVY = ("dd", "dd.cudd", "zenoh", "mujoco", "numpy", "cv2", "services.synth.core",
         "services.grounder.core", "common.scenes", "common.messages")


def _imported_after(argv: list[str]) -> dict:
    """The heavy modules and the command modules imported by building the parser for argv."""
    code = ("import json, sys\n"
            "from services.cli import build_parser\n"
            f"build_parser({argv!r})\n"
            f"print(json.dumps({{'heavy': [m for m in {HEAVY!r} if m in sys.modules],"
            " 'commands': sorted(m for m in sys.modules if m.endswith('_cmd'))}))\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=True)
    return json.loads(done.stdout)


def test_help_imports_no_command_module():
    assert _imported_after(["--help"]) == {"heavy": [], "commands": []}


def test_synth_imports_only_its_module_and_nothing_heavy():
    assert _imported_after(["synth", "spec.slugsin"]) == {
        "heavy": [], "commands": ["services.cli.synth_cmd"]}
    assert _imported_after(["--log-level", "DEBUG", "synth", "x"])["commands"] == [
        "services.cli.synth_cmd"]


def test_the_table_is_what_the_modules_register():
    registered = {}
    for module in command_modules():
        parser = argparse.ArgumentParser()
        subparsers = parser.add_subparsers()
        importlib.import_module(f"services.cli.{module}").add_parser(subparsers)
        for action in subparsers._choices_actions:
            registered[action.dest] = (module, action.help)
    assert registered == COMMANDS, "update COMMANDS in services/cli/__init__.py"


def test_help_lists_every_command():
    # without whitespace: argparse wraps lines after hyphens too ("espeak-" / "ng")
    text = "".join(build_parser(["--help"]).format_help().split())
    for name, (_, help_text) in COMMANDS.items():
        assert "".join(f"{name} {help_text}".split()) in text


def test_an_unknown_command_is_a_usage_error(capsys):
    from services.cli import main
    try:
        main(["frobnicate"])
    except SystemExit as exit_:
        assert exit_.code == 2
    assert "invalid choice: 'frobnicate'" in capsys.readouterr().err


def test_a_kept_parser_is_reused_and_parses_each_command_line_afresh(monkeypatch):
    import services.cli as cli
    monkeypatch.setattr(cli, "_KEPT", {})
    cli.keep_parser("synth")
    kept = build_parser(["synth", "a.slugsin"])
    assert build_parser(["synth", "b.slugsin", "--json"]) is kept
    first = kept.parse_args(["synth", "a.slugsin", "--jobs", "1", "--core"])
    second = kept.parse_args(["synth", "b.slugsin"])
    assert (first.file, first.jobs, first.core) == ("a.slugsin", 1, True)
    assert (second.file, second.jobs, second.core) == ("b.slugsin", None, False)
    # other commands, and global options before the command word, get a parser of their own
    assert build_parser(["--log-level", "DEBUG", "synth", "x"]) is not kept
    assert build_parser(["ground", "pick up the cube"]) is not kept
