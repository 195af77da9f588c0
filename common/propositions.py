"""The sensor propositions (docs/propositions.md), computed from a scene.

- ``observed_<o>``: object ``<o>`` is on the table within reach (a cube in a bin is not);
- ``understack_<o>``: something rests on ``<o>``;
- ``left_bin_clear`` / ``right_bin_clear``: that bin's lid is open.

Action propositions are named by the grounder; what each one does comes with the controller,
in its ``ActionBinding`` (primitive, arm, object), and ``action_words`` says it in English.

``<o>`` is ``cube_<color>`` when the scene has one cube of that color, the object's id otherwise.
"""

from __future__ import annotations

import re

from common import tasks
from common.messages import ActionBinding
from common.scenes import Scene


def object_token(scene: Scene, object_id: str) -> str:
    """The name an object goes by in propositions: ``cube_red`` if it is the only red cube."""
    obj = scene.get(object_id)
    if obj.type != "cube":
        return obj.id
    same_color = [c for c in scene.cubes if c.color == obj.color]
    return f"cube_{obj.color}" if len(same_color) == 1 else obj.id


def token_to_object(scene: Scene, token: str) -> str:
    """The object id behind a proposition token; KeyError if the scene has no such object."""
    for obj in scene.objects:
        if object_token(scene, obj.id) == token:
            return obj.id
    raise KeyError(f"no object named {token!r} in scene {scene.name!r}")


def observed(token: str) -> str:
    return f"observed_{token}"


def understack(token: str) -> str:
    return f"understack_{token}"


def bin_clear(side: str) -> str:
    return f"{side}_bin_clear"


def sensor_names(scene: Scene) -> list[str]:
    """Every sensor proposition of the scene's task, in a stable order."""
    families = tasks.get(scene.task).sensors
    names: list[str] = []
    for cube in scene.cubes:
        token = object_token(scene, cube.id)
        if "observed" in families:
            names.append(observed(token))
        if "understack" in families:
            names.append(understack(token))
    if "bin_clear" in families:
        names += [bin_clear("left"), bin_clear("right")]
    return names


def sensor_valuation(scene: Scene, *, unobserved: frozenset[str] = frozenset()) -> dict[str, bool]:
    """The truth of every sensor proposition in ``scene``.

    ``unobserved`` holds cube ids that the camera cannot see now (occluded): they are kept in
    the world but are not observed.
    """
    families = tasks.get(scene.task).sensors
    values: dict[str, bool] = {}
    for cube in scene.cubes:
        token = object_token(scene, cube.id)
        if "observed" in families:
            on_table = scene.table_position(cube.id) is not None
            values[observed(token)] = on_table and cube.id not in unobserved
        if "understack" in families:
            values[understack(token)] = scene.resting_on(cube.id) is not None
    if "bin_clear" in families:
        for side in ("left", "right"):
            bin_ = scene.bin_on_side(side)
            values[bin_clear(side)] = bin_ is not None and not bin_.lid
    return values


def initial_state_formula(valuation: dict[str, bool]) -> str:
    """The env initial-state conjunct (slugs infix) for a sensor valuation, as in paper step 2."""
    if not valuation:
        return "TRUE"
    return " & ".join(name if value else f"!{name}" for name, value in sorted(valuation.items()))


# --- action propositions in words (for captions) ---------------------------------------------

_CUBE_ID = re.compile(r"^cube_([a-z]+)_(\d+)$")


def object_words(scene: Scene, object_id: str) -> str:
    """How a caption names an object: ``the red cube`` when it is the only red one, ``red
    cube 2`` among several, ``the left bin``; a cube an event adds later goes by its id."""
    obj = next((o for o in scene.objects if o.id == object_id), None)
    if obj is None:
        match = _CUBE_ID.match(object_id)
        return f"{match[1]} cube {match[2]}" if match else object_id.replace("_", " ")
    if obj.type == "bin":
        return f"the {obj.side} bin" if obj.side else obj.id.replace("_", " ")
    token = object_token(scene, object_id)
    if token == f"cube_{obj.color}":
        return f"the {obj.color} cube"
    match = _CUBE_ID.match(object_id)
    return f"{obj.color} cube {match[2]}" if match else f"the {obj.color} cube {object_id}"


def action_words(scene: Scene, binding: ActionBinding, holding: str | None = None) -> str:
    """What a bound action proposition does, as a caption says it: ``picking up the red cube
    with the right arm``; ``holding`` is the cube the arm holds, for a drop or a stack."""
    target = object_words(scene, binding.object)
    arm = f"with the {binding.gripper} arm"
    words = tasks.get(scene.task).step(binding.primitive).words
    if "{held}" not in words:
        return f"{words.format(target=target)} {arm}"
    if holding is not None:
        return words.format(held=object_words(scene, holding), target=target)
    # "dropping {held} into {target}" with nothing known in the hand: "dropping into ..."
    return f"{words.replace(' {held}', '').format(target=target)} {arm}"
