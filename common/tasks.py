"""What a task is: one definition per task, which every other module asks.

A task (``sorting``, ``stacking``; a scene's ``task`` names one) says which cubes its scenes
have and whether they have bins, which sensor propositions it reads (docs/propositions.md), which
steps an instruction may ask for and the GR(1) template of each (services/grounder/VOCABULARY.md),
what the world shows once a step is done (the goal check), and the words the robot uses about it.
Nothing outside this module and the scene files branches on a task's name
(``tests/test_tasks.py`` checks it); adding a task is one ``define`` call (docs/tasks.md).

A step template is written in placeholders the grounder fills for the step:

- ``{observed}``, ``{understack}``: the sensor of the step's object (a cube);
- ``{bin_clear}``: the sensor of the step's object (a bin) on its side;
- ``{gripper}``: the memory that the step's arm holds something;
- ``{holder}``: the memory that the arm holds the cube this step releases (``{gripper}`` unless
  several cubes are carried);
- ``{act}``: the step's action proposition.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Literal

# The sensor families a task may read (docs/propositions.md): per cube, per bin side.
CUBE_SENSORS = ("observed", "understack")
BIN_SENSORS = ("bin_clear",)
PLACEHOLDERS = ("observed", "understack", "bin_clear", "gripper", "holder", "act")
_PLACEHOLDER = re.compile(r"\{([a-z_]+)\}")

# What a step leaves in the world once done: the arm holds the cube, the cube is in the bin, or
# the cube rests on the cube.
Goal = Literal["held", "in", "on"]


@dataclass(frozen=True)
class StepTemplate:
    """How one kind of step becomes GR(1) conjuncts, and what it leaves in the world."""

    action: str                     # the step's action: "pickup", "drop", "stack"
    target: Literal["cube", "bin"]  # what the step's object is
    takes: bool                     # True: the arm takes the cube; False: it lets it go
    blocked: tuple[str, ...]        # literals (next state), any one of which forbids the action
    effects: tuple[str, ...] = ()   # env_trans: what the world does after the action
    goal: Goal = "held"
    words: str = ""                 # a caption: "picking up {target}", "dropping {held} into {target}"

    def sensors(self) -> tuple[str, ...]:
        """The sensor families the template reads, in the order it names them."""
        names = [n for t in self.blocked + self.effects for n in _PLACEHOLDER.findall(t)]
        return tuple(dict.fromkeys(n for n in names if n in CUBE_SENSORS + BIN_SENSORS))


@dataclass(frozen=True)
class Task:
    """One task: its scenes, its propositions, its steps and their templates, its words."""

    name: str
    colors: tuple[str, ...]         # the colours its cubes may have
    bins: bool                      # one left and one right bin (True), or none
    sensors: tuple[str, ...]        # sensor families, of CUBE_SENSORS and BIN_SENSORS
    steps: tuple[StepTemplate, ...]
    scene_family: str               # built-in scenes are "<scene_family>-NN"
    summary: str                    # what the task is, in a line: "drop cubes into bins"
    where: str                      # asking where a cube goes: "which bin it goes in"
    # ... and where two go: "which bin they go in" ("" for ``where``)
    where_many: str = ""
    # What the robot says when told to put a cube on a kind of thing it has no step for.
    refusals: dict[str, str] = field(default_factory=dict)
    # The paper's grounding score on its own data (correct, total), for `eval grounding`.
    paper_grounding: tuple[int, int] | None = None

    def __post_init__(self) -> None:
        if not re.fullmatch(r"[a-z][a-z_]*", self.name):
            raise ValueError(f"task name {self.name!r} must be lower-case letters and '_'")
        unknown = [s for s in self.sensors if s not in CUBE_SENSORS + BIN_SENSORS]
        if unknown:
            raise ValueError(f"task {self.name!r}: unknown sensor families {unknown}")
        if not self.bins and any(s in BIN_SENSORS for s in self.sensors):
            raise ValueError(f"task {self.name!r} has no bins but reads {BIN_SENSORS}")
        if not any(s.takes for s in self.steps):
            raise ValueError(f"task {self.name!r} has no step that takes a cube")
        for step in self.steps:
            for text in step.blocked + step.effects:
                for name in _PLACEHOLDER.findall(text):
                    if name not in PLACEHOLDERS:
                        raise ValueError(f"task {self.name!r}, step {step.action!r}: unknown "
                                         f"placeholder {{{name}}} (known: {PLACEHOLDERS})")
                    if name in CUBE_SENSORS + BIN_SENSORS and name not in self.sensors:
                        raise ValueError(f"task {self.name!r}, step {step.action!r} reads "
                                         f"{name}, which the task does not have")

    @property
    def actions(self) -> tuple[str, ...]:
        """The actions an instruction may ask for, takes first."""
        return tuple(s.action for s in self.steps)

    def step(self, action: str) -> StepTemplate:
        """The template of ``action``; ValueError if the task has no such step."""
        for s in self.steps:
            if s.action == action:
                return s
        raise ValueError(f"the {self.name} task has no {action!r} step (only {self.actions})")

    def releases_onto(self, target: str) -> bool:
        """Whether a step of the task lets a cube go into or onto a ``target`` (cube, bin)."""
        return any(not s.takes and s.target == target for s in self.steps)

    def step_goals(self, scopes: list) -> dict[str, tuple[Goal, str, str]]:
        """Where the steps (``Scope``s in instruction order: action, gripper, object) leave each
        cube they move: cube -> (goal, where, action), "held" in a hand or "in"/"on" an object."""
        holding: dict[str, str] = {}
        last: dict[str, tuple[Goal, str, str]] = {}   # cube -> what its last step left it as
        for scope in scopes:
            template = self.step(scope.action)
            if template.takes:
                holding[scope.gripper] = scope.object
                last[scope.object] = ("held", scope.gripper, scope.action)
            else:
                cube = holding.pop(scope.gripper, None)
                if cube is not None:
                    last[cube] = (template.goal, scope.object, scope.action)
        return last

    def goal_unmet(self, scopes: list, world) -> list[str]:
        """What of the steps the world (a ``common.scenes.Scene``, which imports this module)
        does not show done, one line each; [] when every step's goal holds."""
        unmet: list[str] = []
        objects = {o.id: o for o in world.objects}
        for cube, (goal, where, action) in self.step_goals(scopes).items():
            obj = objects.get(cube)
            shown = obj is not None and (
                (goal == "held" and obj.held_by == where)
                or (goal == "in" and obj.in_ == where)
                or (goal == "on" and obj.on == where))
            if not shown:
                place = {"held": f"in the {where} hand", "in": f"in {where}",
                         "on": f"on {where}"}[goal]
                unmet.append(f"{cube} is not {place} ({action})")
        return unmet


_TASKS: dict[str, Task] = {}


def define(task: Task) -> Task:
    """Register ``task`` (its name must be new) and return it."""
    if task.name in _TASKS:
        raise ValueError(f"task {task.name!r} is defined already")
    _TASKS[task.name] = task
    return task


def forget(name: str) -> None:
    """Drop a task defined by ``define`` (a test's own task, once the test is done)."""
    _TASKS.pop(name, None)


def get(name: str) -> Task:
    """The task called ``name``; ValueError naming the known ones if there is none."""
    task = _TASKS.get(name)
    if task is None:
        raise ValueError(f"unknown task {name!r} (known: {', '.join(_TASKS)})")
    return task


def names() -> tuple[str, ...]:
    """Every task's name, in the order they were defined."""
    return tuple(_TASKS)


def all_tasks() -> tuple[Task, ...]:
    return tuple(_TASKS.values())


def all_colors() -> tuple[str, ...]:
    """Every colour a cube of any task may have, first seen first."""
    return tuple(dict.fromkeys(c for t in _TASKS.values() for c in t.colors))


def for_table(has_bins: bool, hint: str | None = None) -> Task:
    """The task of a table seen without a scene: ``hint`` when given, else the first task
    whose scenes have bins exactly when this table has."""
    if hint is not None:
        return get(hint)
    for task in _TASKS.values():
        if task.bins == has_bins:
            return task
    raise ValueError(f"no task has {'bins' if has_bins else 'no bins'}")


SORTING = define(Task(
    name="sorting",
    colors=("red", "blue"),
    bins=True,
    sensors=("observed", "bin_clear"),
    steps=(
        StepTemplate(action="pickup", target="cube", takes=True,
                     blocked=("!{observed}'", "{gripper}"),
                     # a cube in the gripper is not on the table: it is observed again only
                     # when the environment puts it back
                     effects=("{act} -> !{observed}'",),
                     goal="held", words="picking up {target}"),
        StepTemplate(action="drop", target="bin", takes=False,
                     blocked=("!{bin_clear}'", "!{holder}"),
                     goal="in", words="dropping {held} into {target}"),
    ),
    scene_family="sorting",
    summary="pick up red and blue cubes and drop them into the left or the right bin",
    where="which bin it goes in",
    where_many="which bin they go in",
    refusals={"cube": "I can't stack cubes in the sorting task: there are only bins to drop "
                      "them in"},
    paper_grounding=(28, 39),
))

STACKING = define(Task(
    name="stacking",
    colors=("red", "green", "blue"),
    bins=False,
    sensors=("observed", "understack"),
    steps=(
        StepTemplate(action="pickup", target="cube", takes=True,
                     blocked=("!{observed}'", "{understack}'", "{gripper}"),
                     effects=("{act} -> !{observed}'",),
                     goal="held", words="picking up {target}"),
        StepTemplate(action="stack", target="cube", takes=False,
                     blocked=("!{observed}'", "{understack}'", "!{holder}"),
                     effects=("{act} -> {understack}'",),
                     goal="on", words="stacking {held} onto {target}"),
    ),
    scene_family="stacking",
    summary="pick up red, green and blue cubes with nothing on them and stack them on clear cubes",
    where="which cube it goes on",
    where_many="which cube they go on",
    refusals={"bin": "I can't drop cubes into bins in the stacking task: there are only cubes "
                     "to stack them on"},
    paper_grounding=(19, 21),
))
