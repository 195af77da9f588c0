"""Two edges of slugs' formats (issue 29, finding 12), through ``specrepair synth``: a memory
buffer of no formula is refused for what it is ("$ 0" said "fewer than 0 formulas"), and the
one counter-strategy state that cannot carry a full valuation — no system start allowed at
all — is the documented one (docs/messages.md, CounterStrategy)."""

from __future__ import annotations

import json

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
