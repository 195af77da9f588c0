"""The robot's lease and its line (``services/dialog/lease.py``): first come, first served,
places told when they change, a conversation holding the robot between its sessions, an idle
one warned then let go, and a grant saying when the robot's world is not the holder's own."""

from __future__ import annotations

import pytest

from services.dialog.lease import (cell_order, Expired, Granted, InLine, Lease, LeaseLimits, Lost, Warned,
                                   place_words)
from services.dialog.prompts import in_line, let_go


def one_cell(limits: LeaseLimits = LeaseLimits()) -> Lease:
    lease = Lease(limits)
    assert lease.add_cell("c1", 0.0) == []
    return lease


def test_the_first_gets_the_robot_and_the_next_are_told_their_place_in_order():
    lease = one_cell()
    assert lease.ask("a", 0.0) == [Granted("a", True, "c1")]
    assert lease.ask("b", 1.0) == [InLine("b", 2)]
    assert lease.ask("c", 2.0) == [InLine("c", 3)]
    assert lease.ask("b", 3.0) == [InLine("b", 2)]  # asked again: same place, not twice in line
    assert list(lease.line) == ["b", "c"]
    assert in_line(2) == "All robots are busy; you are second in line."


def test_the_holder_keeps_the_robot_between_its_sessions_and_its_world_stays_its_own():
    lease = one_cell()
    lease.ask("a", 0.0)
    assert lease.ask("a", 5.0) == [Granted("a", False, "c1")]
    assert lease.release("a", 6.0) == []
    assert lease.ask("a", 7.0) == [Granted("a", False, "c1")]  # nobody had it between


def test_a_release_serves_the_next_and_tells_the_others_their_new_place():
    lease = one_cell()
    for holder in "abc":
        lease.ask(holder, 0.0)
    assert lease.release("a", 1.0) == [Granted("b", True, "c1"), InLine("c", 2)]
    assert lease.holder_of("c1") == "b" and lease.place("c") == 2 and lease.place("a") == 0
    # a released robot comes back to "a" with another's world in it
    assert lease.ask("a", 2.0) == [InLine("a", 3)]
    lease.release("b", 3.0)
    assert lease.release("c", 4.0) == [Granted("a", True, "c1")]


def test_one_who_leaves_the_line_moves_only_those_behind_up():
    lease = one_cell()
    for holder in "abcd":
        lease.ask(holder, 0.0)
    assert lease.release("c", 1.0) == [InLine("d", 3)]
    assert lease.release("zz", 1.0) == []  # not there: nothing changes
    assert list(lease.line) == ["b", "d"] and lease.holder_of("c1") == "a"


def test_an_idle_holder_is_warned_then_let_go_and_the_next_served():
    lease = one_cell(LeaseLimits(idle_s=300.0, warn_s=30.0))
    lease.ask("a", 0.0)
    lease.ask("b", 10.0)
    assert lease.tick(200.0) == []
    lease.touch("a", 200.0)  # something happened: the idle time starts again
    assert lease.tick(469.0) == []
    assert lease.tick(471.0) == [Warned("a", 29.0)]
    assert lease.tick(480.0) == []  # warned once
    assert lease.tick(500.0) == [Expired("a", 300.0), Granted("b", True, "c1")]
    assert lease.holder_of("c1") == "b"
    assert let_go(300.0).startswith("I've let the robot go: nothing happened for 5 minutes.")


def test_a_warned_holder_that_speaks_keeps_the_robot():
    lease = one_cell(LeaseLimits(idle_s=10.0, warn_s=2.0))
    lease.ask("a", 0.0)
    assert lease.tick(8.5) == [Warned("a", 1.5)]
    lease.touch("a", 9.0)
    assert lease.tick(16.0) == []
    assert lease.tick(18.0) == [Warned("a", 1.0)]  # warned again after it spoke
    assert lease.tick(19.0) == [Expired("a", 10.0)]
    assert lease.holder_of("c1") is None


def test_someone_else_touching_does_not_keep_the_holders_lease_alive():
    lease = one_cell(LeaseLimits(idle_s=10.0, warn_s=0.0))
    lease.ask("a", 0.0)
    lease.ask("b", 1.0)
    lease.touch("b", 9.0)
    assert lease.tick(10.0) == [Expired("a", 10.0), Granted("b", True, "c1")]


@pytest.mark.parametrize("idle, warn", [(0.0, 0.0), (10.0, 10.0), (10.0, -1.0)])
def test_limits_that_cannot_work_are_refused(idle, warn):
    with pytest.raises(ValueError, match="idle_s"):
        LeaseLimits(idle_s=idle, warn_s=warn)


def test_places_in_words():
    assert [place_words(p) for p in (2, 3, 10, 11)] == [
        "second in line", "third in line", "tenth in line", "number 11 in line"]


def test_holders_get_a_free_cell_each_and_wait_when_none_is_free():
    lease = Lease()
    assert lease.ask("a", 0.0) == [InLine("a", 2)]  # no cell up yet
    assert lease.add_cell("c2", 1.0) == [Granted("a", True, "c2")]
    lease.add_cell("c1", 1.0)
    assert lease.ask("b", 2.0) == [Granted("b", True, "c1")]
    assert lease.ask("c", 2.0) == [InLine("c", 2)]
    assert lease.release("a", 3.0) == [Granted("c", True, "c2")]
    # a holder let go gets back the cell whose world is its own when that one is free
    lease.release("b", 4.0)
    lease.release("c", 4.0)
    assert lease.ask("b", 5.0) == [Granted("b", False, "c1")]


def test_a_lost_cell_tells_its_holder_only_and_is_not_leased_until_it_is_back():
    lease = Lease()
    lease.add_cell("c1", 0.0)
    lease.add_cell("c2", 0.0)
    lease.ask("a", 0.0)
    lease.ask("b", 0.0)
    lease.ask("c", 0.0)
    assert lease.lose_cell("c2", 1.0) == [Lost("b", "c2")]
    assert lease.place("b") == 0 and lease.holder_of("c1") == "a" and lease.place("c") == 2
    assert lease.release("a", 2.0) == [Granted("c", True, "c1")]
    assert lease.ask("b", 2.0) == [InLine("b", 2)]  # c2 lost: nothing for it
    assert lease.lose_cell("c2", 2.5) == []
    assert lease.add_cell("c2", 3.0) == [Granted("b", True, "c2")]
    assert "c2" not in lease.lost


def test_the_first_machine_s_cells_are_leased_first_then_a_joined_machine_s():
    """c2 before c10; a joined machine's cells (named by its credential: b-c1, b2-c1) after
    the first machine's, machine by machine (b2-c1's digits are not read as cell 21)."""
    lease = Lease()
    for cell in ("b2-c1", "b-c2", "c10", "b-c1", "c2"):
        lease.add_cell(cell, 0.0)
    assert [lease.ask(f"h{n}", 0.0)[0].cell for n in range(5)] == [
        "c2", "c10", "b-c1", "b-c2", "b2-c1"]
    assert sorted(["x", "b-c1", "c1"], key=cell_order) == ["c1", "b-c1", "x"]
