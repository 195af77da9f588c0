"""A small satisfiability check of GR(1) specs with BDDs (dd), for the grounder's tests.

Satisfiable: some run of environment and robot together meets the initial conditions, every
transition rule, and every liveness of both players infinitely often (a fair cycle reachable from
an initial state): Z = nu Z. AND_J pre(E[Z U (Z & J)]), then init & Z != FALSE.
"""

from __future__ import annotations

from dd.autoref import BDD

from common.spec import Spec


def satisfiable(spec: Spec) -> bool:
    bdd = BDD()
    names = [v.name for v in spec.inputs + spec.outputs]
    for name in names:
        bdd.declare(name, f"{name}'")
    primed = [f"{n}'" for n in names]
    rename = {n: f"{n}'" for n in names}

    def conj(section: str):
        u = bdd.true
        for c in spec.section(section):
            u &= bdd.add_expr(c.formula)
        return u

    init = conj("env_init") & conj("sys_init")
    trans = conj("env_trans") & conj("sys_trans")
    goals = [bdd.add_expr(c.formula) for c in spec.section("env_liveness")
             + spec.section("sys_liveness")] or [bdd.true]

    def pre(x):
        return bdd.exist(primed, trans & bdd.let(rename, x))

    z = bdd.true
    while True:
        new_z = z
        for goal in goals:
            y = bdd.false
            while True:
                new_y = (z & goal) | (z & pre(y))
                if new_y == y:
                    break
                y = new_y
            new_z &= pre(y)
        if new_z == z:
            break
        z = new_z
    return (init & z) != bdd.false
