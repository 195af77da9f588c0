"""dd's CUDD binding (``dd.cudd``), imported without networkx.

``dd`` imports networkx when it is installed (omega brings it) only for its graph export, which
synth never uses; that import alone costs 0.1-0.2 s, most of a ``specrepair synth`` start. While
``dd.cudd`` is first imported, ``networkx`` is marked missing so that dd's optional import of it
fails as if it were not installed; afterwards anyone may import networkx as usual. Every synth
module takes CUDD from here.
"""

from __future__ import annotations

import sys

if "dd.cudd" not in sys.modules and "networkx" not in sys.modules:
    sys.modules["networkx"] = None  # type: ignore[assignment]  # "import networkx" now fails
    try:
        import dd.cudd
    finally:
        del sys.modules["networkx"]

import dd.cudd as cudd  # noqa: E402

__all__ = ["cudd", "new_manager"]

# CUDD's computed table starts at this many entries and grows while it pays (CUDD resizes it
# by its hit rate). dd's default, 2**18, takes ~20 ms to fill, as long as slugs' whole run on a
# small spec; the solve's CPU time on specs of 1-10 s measured the same either way.
# (A manager made before a fork and used in the child is no shortcut: the child's solve of
# cinderella_stepmother_n6c1_15 took 54 s with it, 2.5 s with its own.)
INITIAL_CACHE = 2**14


# What CUDD is told to expect using, for a spec of at most SMALL_BITS bits (primed copies not
# counted). CUDD sizes its growth limits by it and sets a fixed share of it aside at once: dd's
# default, 1 GiB, costs ~4 ms to set up, a third of a small spec's whole solve; 128 MiB 0.5 ms.
# (Solve times on specs of 0.2-5 s measured the same with 256 MiB; larger specs keep the default.)
SMALL_BITS = 32
SMALL_MEMORY = 2**27


# How far CUDD's sifting lets the BDDs grow while it moves a variable one way before it turns
# back (its default 1.2): at 1.05 each dynamic reordering tries fewer positions. Over the 75 peer
# specs, building and solving (2026-12-17): factory_assembly_5x4_1_0errors 2.07 -> 0.61 s,
# 7x5_2_0errors 76 -> 30 s, amba_ahb_03 32 -> 20 s, the AMBA and genbuf specs 20-60 % faster,
# cinderella 5-50 %; slower on moving_obstacle_24x24 (2.6 -> 5.7 s, 6.2 -> 14.2 s: still well
# under slugs' 12 and 21 s) and by a few ms on a few small specs.
MAX_GROWTH = 1.05


def new_manager(bits: int | None = None) -> cudd.BDD:
    """A fresh CUDD manager (for a spec of ``bits`` bits, when known)."""
    if bits is not None and bits <= SMALL_BITS:
        bdd = cudd.BDD(memory_estimate=SMALL_MEMORY, initial_cache_size=INITIAL_CACHE)
    else:
        bdd = cudd.BDD(initial_cache_size=INITIAL_CACHE)
    bdd.configure(max_growth=MAX_GROWTH)
    return bdd
