"""What every stand-in robot of the tests shares with the real one: it answers its cell's lease
key as the robot does (``services/robot/cell_lease.py``), so that the dialog can tell it which
conversation holds the cell before it loads a scene or runs there."""

from __future__ import annotations

from common import keys
from common.messages import LeaseReply, LeaseRequest
from common.runner import Service
from services.robot.cell_lease import CellLease


def answer_leases(robot: Service) -> CellLease:
    """The lease the stand-in ``robot`` is under, kept as the dialog says; its handlers may
    check a request against it (``CellLease.refusal``)."""
    lease = CellLease(robot.instance)

    @robot.queryable(keys.LEASE)
    def on_lease(request: LeaseRequest) -> LeaseReply:
        return LeaseReply(lease=lease.grant(request.lease))
    return lease
