"""The grounder's steps for an instruction, as the tests compare them: [action, arm, object]."""

from __future__ import annotations

from services.grounder.core import analyze


def steps_of(text, world, model):
    """The steps of ``text`` in ``world`` as lists, and the whole analysis."""
    result = analyze(text, world, model)
    return [[s.action, s.arm, s.object] for s in result.steps], result
