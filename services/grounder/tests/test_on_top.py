"""A bare "on top" is on the cube the last put left on top (it was read as the cube being moved:
"I can't put the blue cube on itself")."""

from __future__ import annotations

import pytest

from services.grounder.evaluation import scopes_match
from services.grounder.tests.steps import steps_of

R, G, B = "cube_red_1", "cube_green_1", "cube_blue_1"
TOWER = [["pickup", "*a", R], ["stack", "*a", G], ["pickup", "*b", B], ["stack", "*b", R]]


@pytest.mark.parametrize("text", [
    "Put the red cube on the green cube and then put the blue cube on top.",
    "Put the red cube on the green cube, and the blue one on top of that.",
    "Stack the red cube on the green one. Put the blue cube on top.",
    "Put the red cube on top of the green cube, then the blue cube on top.",
    "Put the red cube on the green cube, then put the blue cube on top of the red cube.",
])
def test_on_top_of_the_last_put(text, scenes, model):
    got, result = steps_of(text, scenes("stacking-02"), model)
    assert scopes_match(got, TOWER), (got, result.problems)
