"""Two people, each at a ``specrepair chat`` of their own (real processes, stdin scripted), on a
real stack of two cells on loopback: both have a robot at once, nobody is told to wait, and both
finish their task. (On one cell the second waits in line: ``test_end_to_end``.)"""

from __future__ import annotations

import pytest

from tests.chats import chats
from tests.stacks import detached_stack

PICK = "Pick up the blue cube with your right hand"


@pytest.fixture(scope="module")
def two_cells(tmp_path_factory):
    with detached_stack(tmp_path_factory.mktemp("two-cells"), extra=["--cells", "2"]) as up:
        yield up


def test_two_chats_on_two_cells_each_finish_their_task_at_once(two_cells):
    with chats(two_cells.endpoint, two_cells.env) as start:
        one, two = start("sorting-01"), start("sorting-02")
        # both are shown their own table before either says anything: a robot each, and
        # each its own scene (sorting-02 has a red cube, sorting-01 none)
        assert "red" not in one.until("I see ")
        assert "red cube" in two.until("I see ")
        for person in (one, two):
            person.say(PICK, "yes", "")
        for person in (one, two):
            person.until("Done: the task is complete.")
            status, err = person.finish()
            assert status == 0, err
        for person in (one, two):
            assert not [line for line in person.lines if "in line" in line or "busy" in line]
