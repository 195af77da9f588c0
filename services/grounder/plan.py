"""From the clauses' scopes to the instruction's steps, in order, each with its arm.

A clause (a whole verb phrase) grounds a set of scopes: "put the blue cube in the right bin" means
pickup(blue cube) and drop(right bin). Here they become steps in instruction order: the cubes a
clause picks, in the order its words name them, each followed by the clause's drop or stack if it
has one ("put the red cubes in the left bin": pick, drop, pick, drop). Cubes a clause only picks
up are picked at once while two hands can hold them ("remove both red pieces and put them in the
left container": pick, pick, drop, drop); more than that, those the next clause puts somewhere are
picked as it puts them ("pick up the three red cubes and put them in the left bin": pick, drop,
pick, drop, ...). A pickup of a cube the
robot already holds is not repeated ("take the red cube ... put the red cube on the green cube").
A drop with no cube of its own ("then drop it") carries the cube picked last, or the cube a hand
already holds in the world as it is (a conversation's world goes on: "pick up the red cube", then
"put it in the left bin").

The arm (docs/cli.md, ``ground``): a hand the clause names ("with your left hand") is used. Otherwise a drop
uses the arm on the bin's side, and a pickup uses the arm of the drop or stack that follows it for
the same cube. A stack with no hand named uses the right arm (the paper's "Take the red cube"
picks with the right gripper), and so does a pickup that nothing follows. A cube is released by
the arm that holds it, and if the preferred arm is busy holding another cube, the other arm picks.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from services.grounder.symbols import World

DEFAULT_ARM = "right"
HANDS = 2


@dataclass
class Clause:
    """What one verb phrase grounded: its scopes (pickups in mention order first)."""

    scopes: list[tuple[str, str]]
    hand: str | None = None
    phrase: str = ""
    span: tuple[int, int] = (0, 0)


@dataclass
class Step:
    action: str               # pickup | drop | stack
    object: str               # pickup: the cube; drop: the bin; stack: the cube stacked onto
    carried: str | None = None  # drop and stack: the cube released
    hand: str | None = None   # the hand the words named, if any
    arm: str = DEFAULT_ARM
    phrase: str = ""
    span: tuple[int, int] = (0, 0)
    notes: list[str] = field(default_factory=list)


def releases_any(scopes: list[tuple[str, str]]) -> bool:
    """Whether the scopes drop or stack something (say where a cube goes)."""
    return any(a in ("drop", "stack") for a, _ in scopes)


def held_in(world: World) -> dict[str, str]:
    """The cubes the robot's hands hold in the world as it is: hand -> cube."""
    return {o.held_by: o.id for o in world.objects.values()
            if o.type == "cube" and o.held_by is not None}


def build_steps(clauses: list[Clause], world: World) -> list[Step]:
    """The instruction's steps in order, with arms assigned (see the module docstring)."""
    steps: list[Step] = []
    held: list[str] = list(held_in(world).values())
    hand_of: dict[str, str | None] = {}   # cubes picked later, and the hand said for them
    for k, clause in enumerate(clauses):
        picks = [o for a, o in clause.scopes if a == "pickup"]
        releases = [(a, o) for a, o in clause.scopes if a in ("drop", "stack")]
        if not releases and len(held) + len(picks) > HANDS and k + 1 < len(clauses):
            # "pick up the red cubes and put them in the left bin" with three red cubes: more
            # than two hands hold, so the next clause picks each one as it puts it away
            later = clauses[k + 1].scopes
            if releases_any(later):
                for cube in picks:
                    if ("pickup", cube) in later:
                        hand_of.setdefault(cube, clause.hand)
                picks = [o for o in picks if o not in hand_of]

        def pickup(cube: str) -> None:
            if cube in held:
                return
            held.append(cube)
            steps.append(Step("pickup", cube, hand=hand_of.pop(cube, None) or clause.hand,
                              phrase=clause.phrase, span=clause.span))

        if not releases:
            for cube in picks:
                pickup(cube)
            continue
        if len(releases) == 1:
            pairs = [(cube, releases[0]) for cube in picks] or [(None, releases[0])]
        else:
            pairs = [(picks[i] if i < len(picks) else None, rel)
                     for i, rel in enumerate(releases)]
            pairs += [(cube, releases[-1]) for cube in picks[len(releases):]]
        for cube, (action, target) in pairs:
            if cube is None:
                cube = held[-1] if held else None
            if cube is not None:
                pickup(cube)
                held.remove(cube)
            steps.append(Step(action, target, carried=cube, hand=clause.hand,
                              phrase=clause.phrase, span=clause.span))
    assign_arms(steps, world)
    return steps


def _release_preference(step: Step, world: World) -> str:
    if step.hand is not None:
        return step.hand
    if step.action == "drop":
        side = world.side_of(step.object)
        return side if side in ("left", "right") else DEFAULT_ARM
    return DEFAULT_ARM


def assign_arms(steps: list[Step], world: World) -> None:
    """Give every step its arm, in place, following the rule of the module docstring."""
    holding: dict[str, str] = held_in(world)            # arm -> cube
    arm_of: dict[str, str] = {c: a for a, c in holding.items()}   # cube -> arm
    for i, step in enumerate(steps):
        if step.action == "pickup":
            if step.hand is not None:
                preferred = step.hand
            else:
                following = next((s for s in steps[i + 1:] if s.action != "pickup"
                                  and s.carried == step.object), None)
                preferred = (_release_preference(following, world) if following is not None
                             else DEFAULT_ARM)
            other = "left" if preferred == "right" else "right"
            if preferred in holding and other not in holding:
                step.notes.append(f"the {preferred} hand is busy; using the {other} hand")
                preferred = other
            step.arm = preferred
            holding[preferred] = step.object
            arm_of[step.object] = preferred
        else:
            if step.carried is not None and step.carried in arm_of:
                step.arm = arm_of.pop(step.carried)
                holding.pop(step.arm, None)
            else:
                step.arm = _release_preference(step, world)


def clause_scopes(symbols: frozenset, order: tuple) -> list[tuple[str, str]]:
    """A clause's scopes as an ordered list: its pickups as its words name them, then releases."""
    position = {o: i for i, o in enumerate(order)}
    scopes = [(s[1], s[2]) for s in symbols if s[0] == "scope"]
    return sorted(scopes, key=lambda s: (s[0] != "pickup", position.get(s[1], len(position)),
                                         s[1]))


def clause_hand(vp, symbols_of) -> str | None:
    """The hand a clause names: a "with/using" region on a hand anywhere under the verb phrase,
    or the hand a "use" clause takes ("use your right arm to pick up ...")."""
    for node in vp.walk():
        if node.is_leaf:
            continue
        if node.label == "VP" and [c.token.canonical for c in node.children
                                   if c.is_leaf and c.tag == "VB"][:1] == ["use"]:
            for child in node.children:
                if child.label == "NP":
                    for symbol in symbols_of(child):
                        if symbol[0] == "obj" and symbol[1].startswith("gripper_"):
                            return symbol[1].split("_", 1)[1]
        if node.label not in ("PP", "PP-MNR"):
            continue
        for symbol in symbols_of(node):
            if symbol[0] == "region" and symbol[1] == "with" and symbol[2].startswith("gripper_"):
                return symbol[2].split("_", 1)[1]
    return None
