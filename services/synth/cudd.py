"""dd's CUDD binding (``dd.cudd``), imported without networkx.

``dd`` imports networkx when it is installed (omega brings it) only for its graph export, which
synth never uses; that import alone costs 0.1-0.2 s, most of a ``specrepair synth`` start. While
``dd.cudd`` is first imported, ``networkx`` is marked missing so that dd's optional import of it
fails as if it were not installed; afterwards anyone may import networkx as usual. Every synth
module takes CUDD from here, and the style of its variable reordering (``use_ordering``).
"""

from __future__ import annotations

import ctypes
import sys

if "dd.cudd" not in sys.modules and "networkx" not in sys.modules:
    sys.modules["networkx"] = None  # type: ignore[assignment]  # "import networkx" now fails
    try:
        import dd.cudd
    finally:
        del sys.modules["networkx"]

import dd  # noqa: E402
import dd.cudd as cudd  # noqa: E402

__all__ = ["ORDERINGS", "cudd", "enable_reordering", "new_manager", "ordering",
           "reordering_method", "use_ordering"]

# CUDD's computed table starts at this many entries and grows while it pays (CUDD resizes it
# by its hit rate). dd's default, 2**18, takes ~20 ms to fill, as long as slugs' whole run on a
# small spec; the solve's CPU time on specs of 1-10 s measured the same either way. (A manager
# made before a fork and used in the child is no shortcut: docs/benchmarks.md.)
INITIAL_CACHE = 2**14


# What CUDD is told to expect using, for a spec of at most SMALL_BITS bits (primed copies not
# counted). CUDD sizes its growth limits by it and sets a fixed share of it aside at once: dd's
# default, 1 GiB, costs ~4 ms to set up, a third of a small spec's whole solve; 128 MiB 0.5 ms.
# (Solve times on specs of 0.2-5 s measured the same with 256 MiB; larger specs keep the default.)
SMALL_BITS = 32
SMALL_MEMORY = 2**27


# How far CUDD's sifting lets the BDDs grow while it moves a variable one way before it turns
# back (its default 1.2): at 1.05 each dynamic reordering tries fewer positions, which was faster
# on most of the 75 peer specs and slower on a few (docs/benchmarks.md, "CUDD's settings").
MAX_GROWTH = 1.05


def new_manager(bits: int | None = None) -> cudd.BDD:
    """A fresh CUDD manager (for a spec of ``bits`` bits, when known)."""
    if bits is not None and bits <= SMALL_BITS:
        bdd = cudd.BDD(memory_estimate=SMALL_MEMORY, initial_cache_size=INITIAL_CACHE)
    else:
        bdd = cudd.BDD(initial_cache_size=INITIAL_CACHE)
    bdd.configure(max_growth=MAX_GROWTH)
    return bdd


# --- how CUDD reorders the variables --------------------------------------------------------
#
# The order CUDD's dynamic reordering arrives at decides most of a solve's time, and no one
# heuristic suits every spec (the measurements over the 75 peer specs: docs/benchmarks.md,
# "CUDD's settings"):
# - GROUP: CUDD's group sifting, which binds variables together as it finds them related
#   (dd's own setting). Best on the factory-assembly specs.
# - PAIRED: CUDD's plain sifting, each bit moved together with its next copy as one block (the
#   pairing of model checkers such as NuSMV). Faster over the whole suite; slower on some AMBA
#   and cinderella specs.
# Even one heuristic's time varies from run to run: CUDD's hash tables key on node addresses,
# which differ between processes. ``specrepair synth`` therefore runs both at once when it may
# use two CPUs and takes the first answer (worker.py).
GROUP, PAIRED = "group", "paired"
ORDERINGS = (GROUP, PAIRED)
_ordering = GROUP
_CUDD_REORDER_SIFT = 4
_DD_LAYOUT_VERSION = "0.6.0"  # the dd whose BDD object layout _manager reads (pyproject pins it)


def use_ordering(name: str) -> None:
    """The reordering style of the managers this process builds games on from now on."""
    global _ordering
    if name not in ORDERINGS:
        raise ValueError(f"no variable ordering {name!r}: one of {', '.join(ORDERINGS)}")
    _ordering = name


def ordering() -> str:
    return _ordering


def enable_reordering(bdd: cudd.BDD, pairs: list[tuple[str, str]]) -> None:
    """Turn dynamic reordering on in this process's style; ``pairs`` are each bit and its next
    copy, declared one after the other on a fresh manager (and so neighbours)."""
    bdd.configure(reordering=True)
    if _ordering != PAIRED or not pairs or not _sift_plainly(bdd):
        return
    bdd.group({current: 2 for current, next_ in pairs
               if bdd.level_of_var(current) + 1 == bdd.level_of_var(next_)})


def _sift_plainly(bdd: cudd.BDD) -> bool:
    """Have CUDD reorder ``bdd`` by plain sifting (its ``CUDD_REORDER_SIFT``); False when that
    cannot be done here (dd sets group sifting and offers no other method)."""
    manager = _manager(bdd)
    if manager is None:
        return False
    _cudd_capi().Cudd_AutodynEnable(manager, _CUDD_REORDER_SIFT)
    return reordering_method(bdd) == _CUDD_REORDER_SIFT


def reordering_method(bdd: cudd.BDD) -> int | None:
    """CUDD's dynamic reordering method of ``bdd`` (``Cudd_ReorderingType``: 4 sifting, 14 group
    sifting), None when it is off or cannot be read here."""
    manager = _manager(bdd)
    method = ctypes.c_int()
    if manager is None or not _cudd_capi().Cudd_ReorderingStatus(manager, ctypes.byref(method)):
        return None
    return method.value


def _manager(bdd: cudd.BDD) -> int | None:
    """The address of ``bdd``'s ``DdManager``, None where it cannot be read safely.

    dd keeps it in a C field of its ``BDD`` object that Python cannot read. In the dd version
    the project pins, the field follows the object header and the method table, and the
    object's size says that layout is there; the manager found must also hold ``bdd.true``'s
    node (dd's ``int`` of a node is its address + 2). Where any of that differs, nothing is read.
    """
    capi = _cudd_capi()
    word = ctypes.sizeof(ctypes.c_void_p)
    if capi is None or getattr(dd, "__version__", None) != _DD_LAYOUT_VERSION or \
            type(bdd).__basicsize__ != 7 * word:
        return None
    manager = ctypes.c_void_p.from_address(id(bdd) + 3 * word).value
    if not manager or capi.Cudd_ReadOne(manager) != int(bdd.true) - 2:
        return None
    return manager


def _cudd_capi():
    """CUDD's C functions in dd's own extension module (where dd's CUDD is linked in)."""
    global _capi
    if _capi is False:
        try:
            library = ctypes.CDLL(dd.cudd.__file__)
            pointer, integer = ctypes.c_void_p, ctypes.c_int
            for name, result, arguments in (
                    ("Cudd_ReadOne", pointer, [pointer]),
                    ("Cudd_AutodynEnable", None, [pointer, integer]),
                    ("Cudd_ReorderingStatus", integer, [pointer, ctypes.POINTER(integer)])):
                function = getattr(library, name)
                function.restype, function.argtypes = result, arguments
            _capi = library
        except (OSError, AttributeError):
            _capi = None
    return _capi


_capi = False  # not looked for yet
