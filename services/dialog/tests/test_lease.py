"""The robot's lease and its line (``services/dialog/lease.py``): first come, first served,
places told when they change, a conversation holding the robot between its sessions, an idle
one warned then let go, and a grant saying when the robot's world is not the holder's own."""

from __future__ import annotations

import pytest

from services.dialog.lease import (Expired, Granted, InLine, Lease, LeaseLimits, Warned,
                                   place_words)
from services.dialog.prompts import in_line, let_go


def test_the_first_gets_the_robot_and_the_next_are_told_their_place_in_order():
    lease = Lease()
    assert lease.ask("a", 0.0) == [Granted("a", fresh=True)]
    assert lease.ask("b", 1.0) == [InLine("b", 2)]
    assert lease.ask("c", 2.0) == [InLine("c", 3)]
    assert lease.ask("b", 3.0) == [InLine("b", 2)]  # asked again: same place, not twice in line
    assert list(lease.line) == ["b", "c"]
    assert in_line(2) == "All robots are busy; you are second in line."


def test_the_holder_keeps_the_robot_between_its_sessions_and_its_world_stays_its_own():
    lease = Lease()
    lease.ask("a", 0.0)
    assert lease.ask("a", 5.0) == [Granted("a", fresh=False)]
    assert lease.release("a", 6.0) == []
    assert lease.ask("a", 7.0) == [Granted("a", fresh=False)]  # nobody had it between


def test_a_release_serves_the_next_and_tells_the_others_their_new_place():
    lease = Lease()
    for holder in "abc":
        lease.ask(holder, 0.0)
    assert lease.release("a", 1.0) == [Granted("b", fresh=True), InLine("c", 2)]
    assert lease.holder == "b" and lease.place("c") == 2 and lease.place("a") == 0
    # a released robot comes back to "a" with another's world in it
    assert lease.ask("a", 2.0) == [InLine("a", 3)]
    lease.release("b", 3.0)
    assert lease.release("c", 4.0) == [Granted("a", fresh=True)]


def test_one_who_leaves_the_line_moves_only_those_behind_up():
    lease = Lease()
    for holder in "abcd":
        lease.ask(holder, 0.0)
    assert lease.release("c", 1.0) == [InLine("d", 3)]
    assert lease.release("zz", 1.0) == []  # not there: nothing changes
    assert list(lease.line) == ["b", "d"] and lease.holder == "a"


def test_an_idle_holder_is_warned_then_let_go_and_the_next_served():
    lease = Lease(LeaseLimits(idle_s=300.0, warn_s=30.0))
    lease.ask("a", 0.0)
    lease.ask("b", 10.0)
    assert lease.tick(200.0) == []
    lease.touch("a", 200.0)  # something happened: the idle time starts again
    assert lease.tick(469.0) == []
    assert lease.tick(471.0) == [Warned("a", 29.0)]
    assert lease.tick(480.0) == []  # warned once
    assert lease.tick(500.0) == [Expired("a", 300.0), Granted("b", fresh=True)]
    assert lease.holder == "b"
    assert let_go(300.0).startswith("I've let the robot go: nothing happened for 5 minutes.")


def test_a_warned_holder_that_speaks_keeps_the_robot():
    lease = Lease(LeaseLimits(idle_s=10.0, warn_s=2.0))
    lease.ask("a", 0.0)
    assert lease.tick(8.5) == [Warned("a", 1.5)]
    lease.touch("a", 9.0)
    assert lease.tick(16.0) == []
    assert lease.tick(18.0) == [Warned("a", 1.0)]  # warned again after it spoke
    assert lease.tick(19.0) == [Expired("a", 10.0)]
    assert lease.holder is None


def test_someone_else_touching_does_not_keep_the_holders_lease_alive():
    lease = Lease(LeaseLimits(idle_s=10.0, warn_s=0.0))
    lease.ask("a", 0.0)
    lease.ask("b", 1.0)
    lease.touch("b", 9.0)
    assert lease.tick(10.0) == [Expired("a", 10.0), Granted("b", fresh=True)]


@pytest.mark.parametrize("idle, warn", [(0.0, 0.0), (10.0, 10.0), (10.0, -1.0)])
def test_limits_that_cannot_work_are_refused(idle, warn):
    with pytest.raises(ValueError, match="idle_s"):
        LeaseLimits(idle_s=idle, warn_s=warn)


def test_places_in_words():
    assert [place_words(p) for p in (2, 3, 10, 11)] == [
        "second in line", "third in line", "tenth in line", "number 11 in line"]
