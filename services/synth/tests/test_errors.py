"""Bad input gets a typed error naming the reason; a runaway solve is stopped by its limit."""

from __future__ import annotations

import pytest

from common.slugs_files import parse_structuredslugs, read_spec
from common.spec import Conjunct, Spec, SpecError, Variable
from services.synth.bench import peer_specs_dir
from services.synth.core import synthesize
from services.synth.errors import SolveTimeout, SpecTooLarge, StrategyTooLarge

PEER = peer_specs_dir()


def test_unknown_variable_in_a_spec_message():
    spec = Spec(inputs=[Variable(name="a")], outputs=[Variable(name="b")],
                conjuncts=[Conjunct(section="sys_trans", formula="b' <-> ghost'", source="p1")])
    with pytest.raises(SpecError, match="unknown variable 'ghost'") as error:
        synthesize(spec)
    assert error.value.source == "p1"


def test_unknown_name_in_initial_state():
    spec = parse_structuredslugs("[INPUT]\na\n[OUTPUT]\nb\n")
    with pytest.raises(SpecError, match="'b', which is an output"):
        synthesize(spec, init_state={"b": True})
    with pytest.raises(SpecError, match="'zz', which is unknown"):
        synthesize(spec, init_state={"zz": True})


def test_spec_past_the_size_bound():
    spec = parse_structuredslugs("[INPUT]\nx: 0...1000\n[OUTPUT]\nb\n")
    with pytest.raises(SpecTooLarge, match="11 Boolean variables"):
        synthesize(spec, max_bits=8)


def test_controller_past_the_state_bound():
    spec = parse_structuredslugs("[INPUT]\na\nc\n[OUTPUT]\nb\n[SYS_TRANS]\nb' <-> a'\n")
    with pytest.raises(StrategyTooLarge, match="more than 2 states"):
        synthesize(spec, want_strategy=True, max_states=2)


@pytest.mark.skipif(not PEER.is_dir(), reason="peer specs not present")
def test_runaway_solve_is_stopped_by_its_time_limit():
    spec = read_spec(PEER / "amba-genbuf__amba_ahb_03.slugsin")  # about 9 s to solve
    with pytest.raises(SolveTimeout, match="time limit of 0.3 s"):
        synthesize(spec, time_limit_s=0.3)
