"""Encoding of a ``Spec`` into a GR(1) game on BDDs (``dd.cudd``).

Bounded integers are bit-blasted as slugs' structured compiler does it: ``x: low...high`` is
``value - low`` in the fewest bits that hold ``high - low``, little-endian, the bits named
``x@0.low.high, x@1, ...``; when the bits can hold more than the range, the limit is added to the
owner's init (unprimed) and safety (primed), as slugs does by default. Sums and products grow as
wide as they need, so they never overflow. Each variable's current and next bit are neighbours in
the order, inputs first, as slugs declares them; CUDD's dynamic reordering stays on, in the
process's style (``cudd.use_ordering``).

Every conjunct is compiled alone (a ``Part``) so that the cores can drop some of them and rebuild
the game on the same manager.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from services.synth.cudd import cudd, enable_reordering, new_manager

from common.slugs_format import Node, Roles, check_conjunct
from common.spec import Conjunct, Section, Spec, SpecError, Variable
from services.synth.errors import SpecTooLarge

MAX_BITS = 512  # Boolean variables (unprimed) after bit-blasting.

Check = Callable[[str], None]


@dataclass(frozen=True)
class Part:
    """One compiled conjunct, or (conjunct None) a range limit of an integer."""

    section: Section
    bdd: cudd.Function
    conjunct: Conjunct | None = None
    note: str = ""


@dataclass
class Game:
    """A GR(1) game: the manager, the bit names and the aggregated sections."""

    bdd: cudd.BDD
    spec: Spec
    inputs: list[str]
    outputs: list[str]
    bits: dict[str, list[str]]
    parts: list[Part]
    env_init: cudd.Function = None
    sys_init: cudd.Function = None
    env_trans: cudd.Function = None
    sys_trans: cudd.Function = None
    env_liveness: list[cudd.Function] = field(default_factory=list)
    sys_liveness: list[cudd.Function] = field(default_factory=list)
    # The conjuncts behind each goal / assumption (None for the TRUE added when there is none).
    goal_parts: list[Part | None] = field(default_factory=list)
    assumption_parts: list[Part | None] = field(default_factory=list)
    # Called between BDD operations while the game is built; raises to stop (a deadline).
    check: Check | None = field(default=None, repr=False)

    @property
    def inputs_next(self) -> list[str]:
        return [b + "'" for b in self.inputs]

    @property
    def outputs_next(self) -> list[str]:
        return [b + "'" for b in self.outputs]

    def prime(self, u: cudd.Function) -> cudd.Function:
        """``u`` with every variable replaced by its next copy."""
        return let(self.bdd, self._priming, u)

    def __post_init__(self):
        # Priming renames by names, which dd turns into a vector of the variables' BDDs on every
        # call. Making that vector once (a dict of BDDs) would save ~3 ms on a small spec but
        # shifts when CUDD reorders, slower on some peer specs (docs/benchmarks.md).
        names = self.inputs + self.outputs
        self._priming = {b: b + "'" for b in names}
        if self.env_init is None:
            self._aggregate()

    def _aggregate(self) -> None:
        true = self.bdd.true
        sections: dict[str, list[cudd.Function]] = {
            s: [] for s in ("env_init", "sys_init", "env_trans", "sys_trans")}
        goals: list[Part] = []
        assumptions: list[Part] = []
        for part in self.parts:
            if part.section == "sys_liveness":
                goals.append(part)
            elif part.section == "env_liveness":
                assumptions.append(part)
            else:
                sections[part.section].append(part.bdd)
        env_init, sys_init, env_trans, sys_trans = (
            conjoin(self.bdd, sections[s], self.check)
            for s in ("env_init", "sys_init", "env_trans", "sys_trans"))
        self.env_init, self.sys_init = env_init, sys_init
        self.env_trans, self.sys_trans = env_trans, sys_trans
        # slugs adds TRUE when a liveness list is empty; the fixpoints need one of each.
        self.sys_liveness = [p.bdd for p in goals] or [true]
        self.goal_parts = list(goals) or [None]
        self.env_liveness = [p.bdd for p in assumptions] or [true]
        self.assumption_parts = list(assumptions) or [None]

    def with_parts(self, parts: list[Part]) -> "Game":
        """The game of the same variables with other conjuncts (same manager)."""
        return Game(bdd=self.bdd, spec=self.spec, inputs=self.inputs, outputs=self.outputs,
                    bits=self.bits, parts=list(parts), check=self.check)

    def with_assumptions(self, extra: list[cudd.Function]) -> "Game":
        """The game with extra env liveness assumptions (BDDs), same manager."""
        parts = [*self.parts, *(Part(section="env_liveness", bdd=u, note="candidate")
                                for u in extra)]
        return self.with_parts(parts)

    def with_env_init(self, extra: cudd.Function, note: str = "initial state") -> "Game":
        return self.with_parts([*self.parts, Part(section="env_init", bdd=extra, note=note)])

    def system_parts(self) -> list[int]:
        """Indices of the parts that are the system's conjuncts (no range limits)."""
        return [k for k, p in enumerate(self.parts)
                if p.conjunct is not None and p.section.startswith("sys")]


def let(bdd: cudd.BDD, values: dict, u: cudd.Function) -> cudd.Function:
    """``bdd.let(values, u)``; ``u`` itself when there is nothing to substitute (a spec without
    inputs, a state without outputs), where dd would log a warning on every call."""
    return bdd.let(values, u) if values else u


def conjoin(bdd: cudd.BDD, conjuncts: list[cudd.Function], check: Check | None = None
            ) -> cudd.Function:
    """The conjunction of ``conjuncts`` as a balanced tree: neighbours in file order first.

    Neighbouring conjuncts tend to share variables, and pairing them keeps the intermediate
    BDDs small: on the factory-assembly specs this builds the environment's safety in half the
    time that conjoining in file order takes (nearly all of it CUDD's reordering), and the
    result is half as large. (Always conjoining the two smallest BDDs is faster still on some
    of them but an order of magnitude slower on ``factory_assembly_7x5``.)
    """
    layer = list(conjuncts) or [bdd.true]
    while len(layer) > 1:
        paired = []
        for k in range(0, len(layer) - 1, 2):
            if check is not None:
                check("building the BDDs")
            paired.append(layer[k] & layer[k + 1])
        if len(layer) % 2:
            paired.append(layer[-1])
        layer = paired
    return layer[0]


def encode(spec: Spec, *, max_bits: int = MAX_BITS, bdd: cudd.BDD | None = None,
           check: Check | None = None) -> Game:
    """Compile ``spec`` into a game; raises ``SpecError`` or ``SpecTooLarge``.

    ``check`` is called between conjuncts and BDD operations (a deadline raises from it).
    """
    bits: dict[str, list[str]] = {}
    inputs: list[str] = []
    outputs: list[str] = []
    for variable, owner in [(v, inputs) for v in spec.inputs] + [(v, outputs) for v in spec.outputs]:
        names = bit_names(variable)
        bits[variable.name] = names
        owner.extend(names)
    total = len(inputs) + len(outputs)
    if total > max_bits:
        raise SpecTooLarge(total, max_bits)
    bdd = bdd if bdd is not None else new_manager(total)
    for name in inputs + outputs:
        bdd.declare(name, name + "'")
    enable_reordering(bdd, [(name, name + "'") for name in inputs + outputs])
    compiler = _Compiler(bdd, spec, bits, check)
    parts = [Part(section=s, bdd=u, note=note) for s, u, note in compiler.range_limits()]
    roles = Roles(spec)
    for conjunct in spec.conjuncts:
        if check is not None:
            check("parsing the spec")
        node = check_conjunct(spec, conjunct, roles=roles)
        parts.append(Part(section=conjunct.section, bdd=compiler.formula(node, conjunct),
                          conjunct=conjunct))
    return Game(bdd=bdd, spec=spec, inputs=inputs, outputs=outputs, bits=bits, parts=parts,
                check=check)


def bit_names(variable: Variable) -> list[str]:
    """Slugs' names of the bits of a variable (the variable's own name if Boolean)."""
    if variable.kind == "bool":
        return [variable.name]
    count = bit_count(variable)
    return [f"{variable.name}@{k}" + (f".{variable.low}.{variable.high}" if k == 0 else "")
            for k in range(count)]


def bit_count(variable: Variable) -> int:
    """The fewest bits that hold ``high - low`` (0 for a one-value range)."""
    count = 0
    while 2 ** count <= variable.high - variable.low:
        count += 1
    return count


class _Compiler:
    """Formula trees to BDDs; integers to little-endian vectors of BDDs."""

    def __init__(self, bdd: cudd.BDD, spec: Spec, bits: dict[str, list[str]],
                 check: Check | None = None):
        self.bdd = bdd
        self.bits = bits
        self.check = check
        self.steps = 0
        self.variables = {v.name: v for v in spec.inputs + spec.outputs}
        self.inputs = {v.name for v in spec.inputs}

    def range_limits(self) -> list[tuple[Section, cudd.Function, str]]:
        """slugs' limits ``value <= high`` for integers whose bits can hold more."""
        limits = []
        for name, variable in self.variables.items():
            count = bit_count(variable)
            if variable.kind != "int" or 2 ** count == variable.high - variable.low + 1:
                continue
            owner = "env" if name in self.inputs else "sys"
            bound = self._constant(variable.high - variable.low)
            for primed, section in ((False, "init"), (True, "trans")):
                vector = [self._bit(b, primed) for b in self.bits[name]]
                limits.append((f"{owner}_{section}", self._less_equal(vector, bound),
                               f"range of {name}"))
        return limits

    def formula(self, node: Node, conjunct: Conjunct) -> cudd.Function:
        try:
            return self._bool(node, False, [])
        except SpecError as error:
            raise SpecError(error.reason, conjunct.line, conjunct.source) from None

    def _bit(self, name: str, primed: bool) -> cudd.Function:
        return self.bdd.var(name + "'" if primed else name)

    def _tick(self) -> None:
        """Count one step of building; every 64th asks ``check`` whether to go on."""
        self.steps += 1
        if self.check is not None and self.steps % 64 == 0:
            self.check("building the BDDs")

    def _bool(self, node: Node, primed: bool, memory: list) -> cudd.Function:
        self._tick()
        kind = node[0]
        if kind == "var":
            return self._bit(node[1], primed or node[2])
        if kind == "const":
            return self.bdd.true if node[1] else self.bdd.false
        if kind == "not":
            return ~self._bool(node[1], primed, memory)
        if kind in ("and", "or", "xor", "imp", "iff"):
            a = self._bool(node[1], primed, memory)
            b = self._bool(node[2], primed, memory)
            if kind == "and":
                return a & b
            if kind == "or":
                return a | b
            if kind == "xor":
                return self._xor(a, b)
            if kind == "imp":
                return ~a | b
            return ~self._xor(a, b)
        if kind == "next":
            if primed:
                raise SpecError("nested next")
            return self._bool(node[1], True, memory)
        if kind == "mem":
            buffer: list[cudd.Function] = []
            for part in node[1]:
                buffer.append(self._bool(part, primed, buffer))
            return buffer[-1]
        if kind == "ref":
            if node[1] >= len(memory):
                raise SpecError(f"'? {node[1]}' recalls a memory element not stored yet")
            return memory[node[1]]
        if kind == "cmp":
            return self._compare(node[1], self._vector(node[2], primed),
                                 self._vector(node[3], primed))
        raise SpecError(f"{kind!r} is not a Boolean formula")

    def _vector(self, node: Node, primed: bool) -> list[cudd.Function]:
        kind = node[0]
        if kind == "num":
            return self._constant(node[1])
        if kind == "int":
            if node[2] and primed:
                raise SpecError(f"{node[1]!r} primed inside a next")
            variable = self.variables[node[1]]
            vector = [self._bit(b, primed or node[2]) for b in self.bits[node[1]]]
            return self._add(vector, self._constant(variable.low))
        if kind == "add":
            return self._add(self._vector(node[1], primed), self._vector(node[2], primed))
        if kind == "mul":
            return self._multiply(self._vector(node[1], primed), self._vector(node[2], primed))
        raise SpecError(f"{kind!r} is not an integer expression")

    def _xor(self, a: cudd.Function, b: cudd.Function) -> cudd.Function:
        return self.bdd.apply("xor", a, b)

    def _constant(self, value: int) -> list[cudd.Function]:
        vector = []
        while value:
            vector.append(self.bdd.true if value & 1 else self.bdd.false)
            value >>= 1
        return vector

    def _add(self, a: list, b: list) -> list:
        if not a:
            return b
        if not b:
            return a
        false = self.bdd.false
        carry = false
        out = []
        for k in range(max(len(a), len(b))):
            self._tick()
            x = a[k] if k < len(a) else false
            y = b[k] if k < len(b) else false
            out.append(self._xor(self._xor(x, y), carry))
            carry = (x & y) | (carry & self._xor(x, y))
        if carry != false:
            out.append(carry)
        return out

    def _multiply(self, a: list, b: list) -> list:
        result: list = []
        for k, bit in enumerate(b):
            result = self._add(result, [self.bdd.false] * k + [bit & x for x in a])
        return result

    def _pad(self, a: list, b: list) -> tuple[list, list]:
        n = max(len(a), len(b))
        false = self.bdd.false
        return a + [false] * (n - len(a)), b + [false] * (n - len(b))

    def _less(self, a: list, b: list) -> cudd.Function:
        a, b = self._pad(a, b)
        less = self.bdd.false
        for x, y in zip(a, b):  # least significant first; a higher bit decides
            less = (~x & y) | (~self._xor(x, y) & less)
        return less

    def _less_equal(self, a: list, b: list) -> cudd.Function:
        return ~self._less(b, a)

    def _equal(self, a: list, b: list) -> cudd.Function:
        a, b = self._pad(a, b)
        equal = self.bdd.true
        for x, y in zip(a, b):
            equal &= ~self._xor(x, y)
        return equal

    def _compare(self, op: str, a: list, b: list) -> cudd.Function:
        if op == "=":
            return self._equal(a, b)
        if op == "!=":
            return ~self._equal(a, b)
        if op == "<":
            return self._less(a, b)
        if op == "<=":
            return self._less_equal(a, b)
        if op == ">":
            return self._less(b, a)
        return self._less_equal(b, a)

