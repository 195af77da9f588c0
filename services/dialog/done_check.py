"""Whether perception's world shows a run done: the robot's word alone does not end a run as
complete (defence in depth).

The robot reports ``done`` when its controller has met every goal; on one machine, whoever holds
the robot's credential can report that too. So the dialog asks perception for the world once the
robot says ``done`` (a frame of that moment or later, polled a few times) and ends the run as
complete only when that world shows where the steps leave each cube (``common.tasks``'
``step_goals``): in its bin after a drop, on its cube after a stack, and off the table after a
pickup alone (perception sees a cube in a gripper as lifted: kept, unobserved; it cannot tell
the hand). Otherwise the session ends as a failure that says what is not seen. Pure: the loop
(``services.dialog.loop``) calls it with the world perception answered.
"""

from __future__ import annotations

from common import tasks
from common.grounding import Scope
from common.messages import ActionBinding, WorldState
from services.dialog import prompts


def unseen(steps: list[ActionBinding], state: WorldState) -> list[str]:
    """What of the steps' goals ``state`` does not show, in words; [] when it shows them all."""
    world = state.world
    scopes = [Scope(action=b.primitive, gripper=b.gripper, object=b.object) for b in steps]
    try:
        goals = tasks.get(world.task).step_goals(scopes)
    except ValueError as exc:   # a step the task has no template for: nothing to see it by
        return [str(exc)]
    objects = {o.id: o for o in world.objects}
    missing = []
    for cube, (goal, where, _) in goals.items():
        obj = objects.get(cube)
        if goal == "held":   # lifted: not seen on the table, in a bin or on a cube
            shown = obj is None or (cube in state.unobserved and obj.in_ is None)
        elif goal == "in":
            shown = obj is not None and obj.in_ == where
        else:
            shown = obj is not None and obj.on == where
        if not shown:
            place = {"held": "in my hand", "in": f"in {prompts.default_phrase(where, world)}",
                     "on": f"on {prompts.default_phrase(where, world)}"}[goal]
            missing.append(f"{prompts.default_phrase(cube, world)} is not {place}")
    return missing


def not_seen(missing: list[str]) -> str:
    """The session's last words when the robot says done and perception does not show it."""
    return prompts.sentence("The robot reported the task done, but I don't see it done: "
                            + "; ".join(missing))
