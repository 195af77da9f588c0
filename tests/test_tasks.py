"""A task is defined once (common/tasks.py) and every other module asks it.

Two checks: no module outside ``common/tasks.py`` (and the scene files, which are JSON) names a
task to branch on it; and a third task, defined only here — its definition and its templates —
grounds, gives a specification that synthesizes, and has a goal check that runs, with no other
module changed.
"""

from __future__ import annotations

import ast
import io
import tokenize
from pathlib import Path

import pytest

from common import tasks
from common.grounding import Scope
from common.propositions import sensor_names, sensor_valuation
from common.scenes import Scene, SceneError, SceneObject
from services.grounder.core import ground
from services.synth.core import repair

ROOT = Path(__file__).resolve().parent.parent
DEFINITION = ROOT / "common" / "tasks.py"


def _sources() -> list[Path]:
    """Every Python module of the project but the tests: services/ and common/, without the
    ``tests`` folders (a test may well name a task) and without common/tasks.py itself."""
    out = []
    for top in ("services", "common"):
        for path in sorted((ROOT / top).rglob("*.py")):
            if "tests" in path.relative_to(ROOT).parts or path == DEFINITION:
                continue
            out.append(path)
    return out


def task_name_uses(path: Path, names: tuple[str, ...]) -> list[str]:
    """Where a module names a task, as ``file:line: token``.

    What counts (the "grep" of the issue, made exact with Python's own tokenizer so that prose
    does not): a string literal whose whole value is a task's name (``"sorting"``,
    ``'stacking'``, also as a dict key or in a tuple), and a name spelled as a task's
    definition (``SORTING``, ``STACKING``), which would branch on the task by identity. Not
    counted: comments and docstrings that mention a task in words, scene names
    (``"sorting-01"``), and f-strings that only contain a task name among other text.
    """
    found = []
    where = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path.name
    text = path.read_text()
    constants = {n.upper() for n in names}
    for token in tokenize.generate_tokens(io.StringIO(text).readline):
        if token.type == tokenize.STRING:
            try:
                value = ast.literal_eval(token.string)
            except (ValueError, SyntaxError):
                continue   # an f-string: not one name on its own
            if isinstance(value, str) and value in names:
                found.append(f"{where}:{token.start[0]}: {token.string}")
        elif token.type == tokenize.NAME and token.string in constants:
            found.append(f"{where}:{token.start[0]}: {token.string}")
    return found


def test_nothing_outside_the_definition_names_a_task():
    names = tasks.names()
    assert names == ("sorting", "stacking")
    found = [hit for path in _sources() for hit in task_name_uses(path, names)]
    assert not found, "modules that name a task (ask common.tasks instead):\n" + "\n".join(found)


def test_the_check_catches_a_branch(tmp_path):
    """The check is not vacuous: a branch on a task's name, in either spelling, is found."""
    module = tmp_path / "branchy.py"
    module.write_text('"""About sorting."""\n# stacking, in a comment\n'
                      'if scene.task == "sorting":\n    x = {\'stacking\': 1}\n'
                      'y = f"{scene.task}-01"\nz = task is SORTING\nw = "sorting-01"\n')
    hits = task_name_uses(module, ("sorting", "stacking"))
    assert [h.split(": ", 1)[1] for h in hits] == ['"sorting"', "'stacking'", "SORTING"]


# ---- a third task, defined only here ---------------------------------------------------------

# "Piling": green and blue cubes, no bins; a cube goes on another whether or not something is on
# it already, so the task reads only whether a cube is on the table within reach.
PILING = tasks.Task(
    name="piling",
    colors=("green", "blue"),
    bins=False,
    sensors=("observed",),
    steps=(
        tasks.StepTemplate(action="pickup", target="cube", takes=True,
                           blocked=("!{observed}'", "{gripper}"),
                           effects=("{act} -> !{observed}'",),
                           goal="held", words="lifting {target}"),
        tasks.StepTemplate(action="stack", target="cube", takes=False,
                           blocked=("!{observed}'", "!{holder}"),
                           goal="on", words="piling {held} on {target}"),
    ),
    scene_family="piling",
    summary="pile green and blue cubes on one another",
    where="which cube it goes on",
    refusals={"bin": "I can't use bins when piling"},
)


@pytest.fixture
def piling():
    tasks.define(PILING)
    try:
        yield PILING
    finally:
        tasks.forget(PILING.name)


def _table(piling_task: tasks.Task) -> Scene:
    return Scene(name="piling-test", task=piling_task.name, objects=[
        SceneObject(id="cube_green_1", type="cube", color="green", position=(0.62, 0.15)),
        SceneObject(id="cube_blue_1", type="cube", color="blue", position=(0.60, -0.15))])


def test_a_third_task_grounds_synthesizes_and_checks_its_goal(piling):
    scene = _table(piling)
    assert sensor_names(scene) == ["observed_cube_green", "observed_cube_blue"]
    assert sensor_valuation(scene) == {"observed_cube_green": True, "observed_cube_blue": True}

    reply = ground("Put the green cube on the blue cube", scene)
    assert reply.task == "piling"
    assert [(s.action, s.object) for s in reply.scopes] == [("pickup", "cube_green_1"),
                                                           ("stack", "cube_blue_1")]
    formulas = {c.formula for c in reply.spec.conjuncts}
    # the task's own templates: the stack waits only for its target to be on the table
    assert any("!observed_cube_blue'" in f and "-> !stack_" in f and "understack" not in f
               for f in formulas), formulas
    outcome = repair(reply.spec)
    assert outcome.verdict == "unrealizable"   # the environment might hide a cube for ever
    assert outcome.repaired_verdict == "realizable", [a.formula for a in outcome.assumptions]

    arm = reply.scopes[1].gripper
    done = Scene(name="piling-done", task="piling", objects=[
        SceneObject(id="cube_blue_1", type="cube", color="blue", position=(0.60, -0.15)),
        SceneObject(id="cube_green_1", type="cube", color="green", on="cube_blue_1")])
    assert piling.goal_unmet(reply.scopes, done) == []
    assert piling.goal_unmet(reply.scopes, scene) == [
        "cube_green_1 is not on cube_blue_1 (stack)"]
    held = [Scope(action="pickup", gripper=arm, object="cube_green_1")]
    assert piling.goal_unmet(held, scene) == [f"cube_green_1 is not in the {arm} hand (pickup)"]


def test_a_third_tasks_scenes_keep_its_rules(piling):
    with pytest.raises(SceneError, match="a piling scene has green/blue cubes, not red"):
        Scene(name="bad", task="piling", objects=[
            SceneObject(id="c", type="cube", color="red", position=(0.6, 0.0))])
    with pytest.raises(SceneError, match="a piling scene has no bins"):
        Scene(name="bad", task="piling", objects=[
            SceneObject(id="b", type="bin", side="left", position=(0.45, 0.55))])


def test_an_unknown_task_is_one_line():
    with pytest.raises(SceneError, match="unknown task 'juggling' \\(known: sorting, stacking\\)"):
        Scene(name="bad", task="juggling", objects=[])


def test_a_definition_is_checked_when_made():
    with pytest.raises(ValueError, match="unknown placeholder"):
        tasks.Task(name="bad", colors=("red",), bins=False, sensors=("observed",),
                   steps=(tasks.StepTemplate(action="pickup", target="cube", takes=True,
                                             blocked=("{nothing}",)),),
                   scene_family="bad", summary="", where="")
    with pytest.raises(ValueError, match="reads understack, which the task does not have"):
        tasks.Task(name="bad", colors=("red",), bins=False, sensors=("observed",),
                   steps=(tasks.StepTemplate(action="pickup", target="cube", takes=True,
                                             blocked=("{understack}'",)),),
                   scene_family="bad", summary="", where="")


@pytest.mark.parametrize("name", ["sorting", "stacking"])
def test_the_two_tasks_goal_checks(name):
    """Each built-in task's goal check on a world where its two steps are done and one where
    they are not."""
    from common.scenes import load_scene
    task = tasks.get(name)
    scene = load_scene(f"{task.scene_family}-02")
    cube = scene.cubes[0]
    if task.bins:
        target = scene.bin_on_side("left")
        placed = SceneObject(id=cube.id, type="cube", color=cube.color, in_=target.id)
    else:
        target = next(c for c in scene.cubes if c.id != cube.id and scene.resting_on(c.id) is None
                      and c.on is None)
        placed = SceneObject(id=cube.id, type="cube", color=cube.color, on=target.id)
    release = next(s.action for s in task.steps if not s.takes)
    scopes = [Scope(action="pickup", gripper="left", object=cube.id),
              Scope(action=release, gripper="left", object=target.id)]
    others = [o for o in scene.objects if o.id != cube.id and o.on != cube.id]
    done = Scene(name="done", task=name, objects=others + [placed])
    assert task.goal_unmet(scopes, done) == []
    assert len(task.goal_unmet(scopes, scene)) == 1


def test_every_tasks_colour_can_be_drawn_and_seen():
    """A colour is the task's (common.tasks); how a cube of it looks is the robot's to draw and
    perception's to see: each needs every colour a task names."""
    from services.perception.segmentation import COLOR_RANGES
    from services.robot.world_model import CUBE_RGBA
    for color in tasks.all_colors():
        assert color in CUBE_RGBA, f"the robot cannot draw a {color} cube"
        assert color in COLOR_RANGES, f"perception cannot see a {color} cube"
