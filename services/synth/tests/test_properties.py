"""Property tests: on random small specs the BDD solver agrees with the explicit-state one, and
what it extracts keeps (or, for the environment, defeats) the spec."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from common.spec import Conjunct, Spec, Variable
from services.synth.core import synthesize
from services.synth.tests.checks import check_controller, check_counterstrategy
from services.synth.tests.explicit_gr1 import ExplicitGame

INPUTS = ["a", "c"]
OUTPUTS = ["b", "d"]
# Which literals each section may read (slugs' rules).
READS = {
    "env_init": [(v, False) for v in INPUTS],
    "sys_init": [(v, False) for v in INPUTS + OUTPUTS],
    "env_trans": [(v, p) for v in INPUTS for p in (False, True)] + [(v, False) for v in OUTPUTS],
    "sys_trans": [(v, p) for v in INPUTS + OUTPUTS for p in (False, True)],
    "env_liveness": [(v, p) for v in INPUTS + OUTPUTS for p in (False, True)],
    "sys_liveness": [(v, p) for v in INPUTS + OUTPUTS for p in (False, True)],
}


def formulas(section: str, inputs: list[str]):
    names = [n + ("'" if p else "") for n, p in READS[section] if n in inputs or n in OUTPUTS]
    atoms = st.sampled_from(names)
    leaf = st.one_of(atoms, atoms.map(lambda a: f"!{a}"), st.just("TRUE"))
    return st.recursive(leaf, lambda inner: st.tuples(
        inner, st.sampled_from(["&", "|", "->", "<->", "^"]), inner).map(
            lambda t: f"({t[0]} {t[1]} {t[2]})"), max_leaves=4)


@st.composite
def small_specs(draw):
    inputs = INPUTS[:draw(st.integers(1, 2))]
    conjuncts = []
    for section, most in (("env_init", 1), ("sys_init", 1), ("env_trans", 2), ("sys_trans", 3),
                          ("env_liveness", 1), ("sys_liveness", 2)):
        for formula in draw(st.lists(formulas(section, inputs), max_size=most)):
            conjuncts.append(Conjunct(section=section, formula=formula,
                                      source=f"{section} {len(conjuncts)}"))
    return Spec(inputs=[Variable(name=v) for v in inputs],
                outputs=[Variable(name=v) for v in OUTPUTS], conjuncts=conjuncts)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_specs())
def test_verdict_agrees_with_the_explicit_solver(spec):
    assert synthesize(spec).verdict == ExplicitGame(spec).verdict()


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_specs())
def test_extracted_strategies_hold(spec):
    outcome = synthesize(spec, want_strategy=True, want_counterstrategy=True)
    if outcome.verdict == "realizable":
        check_controller(spec, outcome.controller)
    elif outcome.verdict == "unrealizable":
        check_counterstrategy(spec, outcome.counterstrategy)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_specs())
def test_cores_are_minimal(spec):
    outcome = synthesize(spec)
    if outcome.verdict == "realizable":
        return
    system = [c for c in spec.conjuncts if c.section.startswith("sys")]
    env = [c for c in spec.conjuncts if not c.section.startswith("sys")]
    assert all(any(c == d for d in system) for c in outcome.core)
    still = ExplicitGame(Spec(inputs=spec.inputs, outputs=spec.outputs,
                              conjuncts=env + outcome.core)).verdict()
    if outcome.verdict == "unsatisfiable":
        assert still == "unsatisfiable"
    else:
        assert still != "realizable"
    for dropped in outcome.core:
        rest = [c for c in outcome.core if c is not dropped]
        weaker = ExplicitGame(Spec(inputs=spec.inputs, outputs=spec.outputs,
                                   conjuncts=env + rest)).verdict()
        if outcome.verdict == "unsatisfiable":
            assert weaker != "unsatisfiable"
        else:
            assert weaker == "realizable"
