"""What the dialog's loop reads off the services' replies: which object a grounding chose
for a phrase, the bindings of its actions for the robot, and whether perception's world shows
the scene just loaded. Pure functions."""

from __future__ import annotations

from common.messages import ActionBinding, GroundReply, WorldState
from common.scenes import Scene
from common.strategy import Controller


def chosen_object(reply: GroundReply, span: tuple[int, int], candidates: list[str]) -> str | None:
    """The one of ``candidates`` that a grounding grounds the phrase at ``span`` (token start,
    end) to: an object symbol of that phrase, else of a phrase inside it, else the only
    candidate grounded at all; None when the grounding does not tell. (A phrase around it is
    no evidence: "the blue cube on the other blue cube" is a blue cube too.)"""
    start, end = span
    offered = set(candidates)
    objects = [o for o in reply.grounding.objects if o.span is not None and o.id in offered]
    tests = (lambda s: (s.start, s.end) == (start, end),
             lambda s: start <= s.start and s.end <= end)
    for fits in tests:
        found = {o.id for o in objects if fits(o.span)}
        if len(found) == 1:
            return found.pop()
        if found:
            return None
    grounded = set(reply.references) | {s.object for s in reply.scopes} \
        | {o.id for o in reply.grounding.objects}
    found = offered & grounded
    return found.pop() if len(found) == 1 else None


def shows(state: WorldState, scene: Scene, epoch: int) -> bool:
    """Does perception's world show the freshly loaded ``scene``: a frame of its scene epoch or
    a later one (or, from a robot that counts no epochs, the same name, or the same task and
    objects)?"""
    if epoch > 0:
        return state.scene_epoch >= epoch
    world = state.world
    if world.name == scene.name:
        return True
    return world.task == scene.task and {o.id for o in world.objects} == {o.id for o in scene.objects}


def bindings(grounded: GroundReply | None, controller: Controller | None) -> list[ActionBinding]:
    """Each action symbol of the grounding scopes as the primitive the robot runs: its
    proposition, primitive, arm and object. Memory propositions are not action symbols and stay
    unbound; a proposition the controller does not drive is left out."""
    if grounded is None:
        return []
    outputs = set(controller.outputs) if controller is not None else None
    found: list[ActionBinding] = []
    seen: set[tuple[str, str]] = set()
    for symbol in grounded.grounding.scopes:
        action = symbol.action
        target = symbol.scope.object or (action.objects[0] if action.objects else "")
        if not target or (outputs is not None and action.proposition not in outputs):
            continue
        if (action.proposition, target) in seen:
            continue
        seen.add((action.proposition, target))
        found.append(ActionBinding(proposition=action.proposition, primitive=action.type,
                                   gripper=action.gripper, object=target))
    return found
