"""Explicit strategies that synth produces and the robot executes.

A controller is a Mealy machine in slugs' explicit form: each state carries the full valuation of
inputs and outputs it was entered with and the index of the system goal it is working towards.
From a state, the environment picks the next inputs; the controller moves to the successor whose
inputs match them, and that successor's outputs are the robot's next actions.

A counter-strategy is the environment's winning strategy in the same shape, seen from the other
side: from each state the system may pick any move its safety allows, and the environment answers
so that some system goal is never reached again (``blocked_goal``) while it keeps its own
liveness assumptions.
"""

from __future__ import annotations

from typing import Annotated

import msgspec
from msgspec import Meta

from common.spec import Name

MAX_STATES = 50_000
StateId = Annotated[int, Meta(ge=0, lt=MAX_STATES)]


class StrategyState(msgspec.Struct, frozen=True, kw_only=True):
    """One state: the valuation it stands for, its goal counter and its successors."""

    id: StateId
    inputs: dict[Name, bool]
    outputs: dict[Name, bool]
    goal: Annotated[int, Meta(ge=0)] = 0
    # For a counter-strategy: the system goal the environment keeps from being reached.
    blocked_goal: Annotated[int, Meta(ge=-1)] = -1
    # For a controller: the system goal that the move into this state meets (-1: none). With a
    # single goal the counter never changes, so this, not the counter, tells when it is met.
    meets_goal: Annotated[int, Meta(ge=-1)] = -1
    successors: Annotated[list[StateId], Meta(max_length=MAX_STATES)] = []


class Controller(msgspec.Struct, frozen=True, kw_only=True):
    """The system's winning strategy: states, the initial ones, and the variable names."""

    inputs: Annotated[list[Name], Meta(max_length=4_096)]
    outputs: Annotated[list[Name], Meta(max_length=4_096)]
    states: Annotated[list[StrategyState], Meta(max_length=MAX_STATES)]
    initial: Annotated[list[StateId], Meta(max_length=MAX_STATES)]
    goals: Annotated[int, Meta(ge=0)] = 1


class CounterStrategy(msgspec.Struct, frozen=True, kw_only=True):
    """The environment's winning strategy from the initial states."""

    inputs: Annotated[list[Name], Meta(max_length=4_096)]
    outputs: Annotated[list[Name], Meta(max_length=4_096)]
    states: Annotated[list[StrategyState], Meta(max_length=MAX_STATES)]
    initial: Annotated[list[StateId], Meta(max_length=MAX_STATES)]
