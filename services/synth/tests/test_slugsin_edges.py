"""Edges of slugs' formats (issue 29, finding 12), through ``specrepair synth``: a memory
buffer of no formula is refused for what it is ("$ 0" said "fewer than 0 formulas"); the
one counter-strategy state that cannot carry a full valuation — no system start allowed at
all — is the documented one (docs/messages.md, CounterStrategy); and a ``.slugsin`` file's
names are every token slugs takes (``common/slugs_files.py``)."""

from __future__ import annotations

import json

import pytest

from services.cli import main


def test_a_memory_buffer_of_no_formula_is_refused_for_what_it_is(tmp_path, capsys):
    spec = tmp_path / "empty_buffer.slugsin"
    spec.write_text("[INPUT]\na\n[OUTPUT]\nb\n[SYS_TRANS]\n$ 0\n")
    assert main(["synth", str(spec)]) == 2
    err = capsys.readouterr().err
    assert "'$ 0' holds no formula" in err and "fewer than 0" not in err


def test_a_system_with_no_start_gets_the_documented_placeholder_state(tmp_path, capsys):
    spec = tmp_path / "no_start.slugsin"
    # with a true there is no system start at all (with a false, any)
    spec.write_text("[INPUT]\na\n[OUTPUT]\nb\n[SYS_INIT]\n| ! a & b ! b\n[SYS_LIVENESS]\nb\n")
    out = tmp_path / "counter.json"
    assert main(["synth", str(spec), "--counterstrategy", str(out)]) == 0  # (decided)
    counter = json.loads(out.read_text())
    (start,) = [counter["states"][k] for k in counter["initial"]]
    assert start["outputs"] == {} and start.get("blocked_goal", -1) == -1
    assert not start.get("successors") and start["inputs"] == {"a": True}


# Names that slugs takes in a .slugsin file (any token without whitespace; the keywords are the
# structured format's only), each tried as an input and as an output of a spec whose verdict
# turns on reading it: unrealizable as it stands, realizable once the environment promises it.
# Every verdict here is slugs' own: a slugs binary built from VerifiableRobotics/slugs (a188d83)
# gave the same 84 verdicts and refusals on these files on 2026-12-23. Before, each of these
# names was refused ("bad variable name", status 2).
SLUGS_NAMES = ["X", "F", "G", "U", "W", "next", "TRUE", "FALSE", "1a", "9", "a-b", "x:y", "@a",
               "é", "名前", "a'", "!x", "(", "a#", "0x"]


def _name_spec(name: str, role: str, promised: bool) -> str:
    if role == "input":
        text = f"[INPUT]\n{name}\n[OUTPUT]\no\n[SYS_TRANS]\n| ! o' {name}'\n[SYS_LIVENESS]\no\n"
        return text + (f"[ENV_LIVENESS]\n{name}\n" if promised else "")
    text = f"[INPUT]\ni\n[OUTPUT]\n{name}\n[SYS_TRANS]\n| ! {name}' i'\n[SYS_LIVENESS]\n{name}\n"
    return text + ("[ENV_LIVENESS]\ni\n" if promised else "")


@pytest.mark.parametrize("name", SLUGS_NAMES)
def test_every_name_slugs_takes_is_decided(name, tmp_path, capsys):
    for role in ("input", "output"):
        for promised, verdict in ((False, "unrealizable"), (True, "realizable")):
            spec = tmp_path / f"{role}-{int(promised)}.slugsin"
            spec.write_text(_name_spec(name, role, promised), encoding="utf-8")
            assert main(["synth", str(spec), "--json"]) == 0, capsys.readouterr().err
            assert json.loads(capsys.readouterr().out)["verdict"] == verdict, (role, promised)


def test_odd_names_reach_the_strategy_and_the_repair_as_they_were_written(tmp_path, capsys):
    spec = tmp_path / "odd.slugsin"
    spec.write_text("[INPUT]\nX\nnext\n[OUTPUT]\nG\n[SYS_TRANS]\n| ! G' X'\n[SYS_LIVENESS]\nG\n")
    assert main(["synth", str(spec), "--json", "--repair", "--strategy",
                 str(tmp_path / "s.json")]) == 0
    document = json.loads(capsys.readouterr().out)
    assert document["verdict"] == "unrealizable" and document["repaired_verdict"] == "realizable"
    assert [a["literals"] for a in document["assumptions"]] == [{"X": True}]
    controller = json.loads((tmp_path / "s.json").read_text())
    assert "X" in controller["inputs"] and controller["outputs"] == ["G"]
    assert all(set(s["inputs"]) == set(controller["inputs"]) and set(s["outputs"]) == {"G"}
               for s in controller["states"])


@pytest.mark.parametrize("declared, reason", [
    # as in slugs: a line that begins with '[' is a section ("Didn't recognize category")
    ("[]", "unknown section '[]'"),
    # as in slugs: a line that begins with '#' is a comment, so '#x' is never declared
    ("#x", "unknown variable \"#x'\""),
    # as in slugs: a' is the next value of a ("some variable name has been used twice")
    ("a\na'", "next value of the variable 'a'"),
    # slugs takes the declaration but no formula can name it (this one's formula is refused:
    # "The variable a has not been found"); we refuse the declaration itself (docs/cli.md)
    ("a b", "has whitespace in it"),
])
def test_names_slugs_refuses_are_refused_in_one_line(declared, reason, tmp_path, capsys):
    spec = tmp_path / "refused.slugsin"
    first = declared.split("\n")[0]
    spec.write_text(f"[INPUT]\n{declared}\n[OUTPUT]\no\n[SYS_TRANS]\n| ! o' {first}'\n")
    assert main(["synth", str(spec)]) == 2
    err = capsys.readouterr().err
    assert reason in err and len(err.strip().splitlines()) == 1, err
