"""What a clause says too little of to be done: a destination the task has no step for ("put the
red cube on the blue cube" in sorting), a put that says nowhere ("put the red cube": the robot
would only hold it), and a pick of a cube not on the table ("take the top cube" with none on
another). ``core`` asks about each instead of doing less."""

from __future__ import annotations

from common import tasks
from services.grounder.cyk import Node
from services.grounder.lexicon import WORD_CLASS
from services.grounder.plan import releases_any
from services.grounder.references import describe
from services.grounder.symbols import World

_DESTINATION_REGIONS = ("into", "on", "at")


def action_the_task_lacks(clause: Node, symbols_of, world: World) -> str | None:
    """The problem of a clause that puts a cube somewhere the task has no action for ("put the
    red cube on the blue cube" in sorting), or None. The destinations are the grounded regions
    of the clause's own prepositional phrases (not those inside its noun phrases); a clause
    whose verb picks ("take the cube on the blue one") has none."""
    verbs = [leaf.token.canonical for leaf in clause.verb_leaves()]
    if verbs and WORD_CLASS.get(verbs[0]) in ("PICK", "WAIT"):
        return None
    agenda = [clause]
    while agenda:
        node = agenda.pop()
        for child in node.children:
            if child.label == "VP":
                agenda.append(child)
            elif child.label == "PP":
                for symbol in symbols_of(child):
                    if symbol[0] == "region" and symbol[1] in _DESTINATION_REGIONS:
                        # what the task says when asked to put a cube somewhere it has no
                        # step for (common.tasks: Task.refusals)
                        problem = tasks.get(world.task).refusals.get(world.type_of(symbol[2]))
                        if problem is not None:
                            return problem
    return None


def put_nowhere(clause: Node, verbs: list[str], scopes: list[tuple[str, str]], world: World
                 ) -> str | None:
    """The problem of a clause whose verb puts but that says nowhere to ("put the red cube"
    with no bin talked about), or None: the robot would only pick the cube up and hold it."""
    if (not verbs or WORD_CLASS.get(verbs[0]) != "PUT" or clause.antecedent is not None
            or releases_any(scopes)):
        return None
    cubes = [o for a, o in scopes if a == "pickup"]
    task = tasks.get(world.task)
    if len(cubes) > 2:
        if verbs[0] in ("stack", "pile"):
            return None   # the plan says what several cubes in two hands lack ("stack all three")
        # ("put everything away": "I can't pick up the red cube on the left with my right hand
        # while it holds ...", once for each cube)
        return f"I don't know where to put the {len(cubes)} cubes: tell me " \
               f"{task.where_many or task.where}"
    if len(cubes) == 2:
        # "put away the blue cubes": held in both hands, and never put anywhere
        what = " and ".join(describe(world, c) for c in cubes)
        return f"I don't know where to put {what}: tell me {task.where_many or task.where}"
    what = describe(world, cubes[0]) if cubes else "it"
    return f"I don't know where to put {what}: tell me {task.where}"


def releases_what(later: list[tuple[str, str]], unplaced: list[tuple[str, str]]) -> bool:
    """Whether a later clause's scopes put down a cube an earlier clause picked and put nowhere:
    its own pickup of it ("put the red piece and place it on the blue one") or no pickup, so
    what is held ("... and drop it in the left bin"). Another cube put somewhere is not it
    ("put the blue cube and then the red cube in the left bin" held the blue cube)."""
    if not releases_any(later):
        return False
    picked = {o for a, o in later if a == "pickup"}
    return not picked or bool(picked & {o for a, o in unplaced if a == "pickup"})


def pick_of_nothing(clause: Node) -> str | None:
    """The problem of a clause whose verb picks up but that grounds to no pickup: its cube is
    none on the table ("take the top cube" with no cube on another), or None."""
    verbs = [leaf.token.canonical for leaf in clause.verb_leaves()]
    if not verbs or WORD_CLASS.get(verbs[0]) != "PICK" or clause.antecedent is not None:
        return None
    # the whole noun phrase the verb takes ("the nearest red cube on your right")
    phrases = [n for n in clause.walk() if not n.is_leaf and n.label == "NP"]
    phrase = next((n for n in phrases
                   if not any(m is not n and m.start <= n.start and n.end <= m.end
                              for m in phrases)), None)
    if phrase is None:
        return None
    words = " ".join(leaf.token.word for leaf in phrase.leaves())
    return f"I can't tell which cube you mean by {words!r}"
