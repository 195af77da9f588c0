"""GR(1) specification types shared by the grounder, synth, dialog and robot.

A specification is a list of variables and a list of conjuncts. Every conjunct is one formula in
slugs' structured infix syntax (``! & | -> <-> ^``, ``'`` for next, ``TRUE``/``FALSE``, bounded
integer comparisons), placed in one of the six GR(1) sections, and tagged with where it came from
(a phrase of the instruction, a scope, an accepted assumption, a line of a file), so that a core
found by synth can be explained in the user's words.
"""

from __future__ import annotations

from typing import Annotated, Literal

import msgspec
from msgspec import Meta

Name = Annotated[str, Meta(min_length=1, max_length=128, pattern=r"^[A-Za-z_][A-Za-z0-9_@.]*$")]
Formula = Annotated[str, Meta(min_length=1, max_length=100_000)]
Provenance = Annotated[str, Meta(max_length=2_000)]

Section = Literal["env_init", "sys_init", "env_trans", "sys_trans", "env_liveness", "sys_liveness"]
SECTIONS: tuple[Section, ...] = (
    "env_init", "sys_init", "env_trans", "sys_trans", "env_liveness", "sys_liveness")

# What a variable stands for in the robot's world; "other" for specs that are not the robot's.
Role = Literal["sensor", "action", "memory", "other"]


class Variable(msgspec.Struct, frozen=True, kw_only=True):
    """One proposition, or a bounded integer ``low...high`` (bit-blasted by the solver)."""

    name: Name
    kind: Literal["bool", "int"] = "bool"
    low: int = 0
    high: int = 1
    role: Role = "other"


class Conjunct(msgspec.Struct, frozen=True, kw_only=True):
    """One conjunct of one section, with its provenance tag.

    ``formula`` is one line of slugs' structured format: infix, or (as slugs' own compiler
    accepts) a line already in slugs' prefix notation. A liveness may be written with or without
    its ``[]<>``, a safety with or without its ``[]``. ``line`` is the line of the file it was
    read from, 0 when it was not read from a file.
    """

    section: Section
    formula: Formula
    source: Provenance = ""
    line: Annotated[int, Meta(ge=0)] = 0


class Spec(msgspec.Struct, frozen=True, kw_only=True):
    """A GR(1) specification: inputs are the environment's, outputs the system's."""

    inputs: Annotated[list[Variable], Meta(max_length=4_096)] = []
    outputs: Annotated[list[Variable], Meta(max_length=4_096)] = []
    conjuncts: Annotated[list[Conjunct], Meta(max_length=100_000)] = []
    name: Annotated[str, Meta(max_length=256)] = ""

    def section(self, section: Section) -> list[Conjunct]:
        """The conjuncts of one section, in order."""
        return [c for c in self.conjuncts if c.section == section]

    def with_conjuncts(self, extra: list[Conjunct]) -> "Spec":
        """A copy of this spec with ``extra`` appended."""
        return msgspec.structs.replace(self, conjuncts=[*self.conjuncts, *extra])


class SpecError(ValueError):
    """A specification that cannot be read or encoded: names the line (0 if none) and the reason."""

    def __init__(self, reason: str, line: int = 0, source: str = ""):
        self.reason = reason
        self.line = line
        self.source = source
        where = f"line {line}: " if line else (f"{source}: " if source else "")
        super().__init__(f"{where}{reason}")

    def __reduce__(self):  # pickled whole, e.g. from a solver process to its caller
        return (type(self), (self.reason, self.line, self.source))


class Assumption(msgspec.Struct, frozen=True, kw_only=True):
    """A candidate environment liveness ``[]<>(l1 & ... & lk)`` over sensor literals."""

    formula: Formula
    literals: Annotated[dict[Name, bool], Meta(min_length=1, max_length=64)]
    # The system goal (its provenance tag) that the counter-strategy kept from being met.
    blocked_goal: Provenance = ""

    def conjunct(self) -> Conjunct:
        """This assumption as an env liveness conjunct, tagged as an accepted assumption."""
        return Conjunct(section="env_liveness", formula=self.formula,
                        source=f"assumption: {self.formula}")
