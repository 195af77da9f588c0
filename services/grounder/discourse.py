"""Discourse state: what the instruction has mentioned so far, and what the robot holds.

Reference to things already talked about ("it", "the other one", "the remaining red cube", "the
blue one") is grounded by the same log-linear model as any other phrase: the state here gives the
model features of each candidate object (mentioned before, the most recent cube, held, picked
before), crossed with the words of the phrase, and the corpus teaches which words point where.
The state runs across sentences: a pronoun in the third sentence may name a cube of the first.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass, field

# Words whose meaning is about the discourse rather than the world.
DISCOURSE_WORDS = frozenset({"it", "them", "one", "other", "remaining", "rest", "same", "another",
                             "that", "this", "both", "all", "each", "last", "first", "second",
                             "next", "those", "these", "new", "only", "single", "lone", "final"})
# Words that make the phrase they are in plural ("them", "both cubes", "each red one").
PLURAL_WORDS = frozenset({"them", "both", "all", "those", "these", "each", "every"})


@dataclass
class DiscourseState:
    """Mentions in order (object ids of whole noun phrases) and the cubes picked and held."""

    mentioned: list[str] = field(default_factory=list)
    picked: list[str] = field(default_factory=list)
    held: list[str] = field(default_factory=list)

    def mention(self, object_ids: list[str]) -> None:
        for object_id in object_ids:
            if object_id.startswith("gripper"):
                continue
            if object_id in self.mentioned:
                self.mentioned.remove(object_id)
            self.mentioned.append(object_id)

    def recent(self, object_ids: Collection[str]) -> str | None:
        """The one of ``object_ids`` mentioned last, or None."""
        return next((o for o in reversed(self.mentioned) if o in object_ids), None)

    def act(self, scopes: list[tuple[str, str]]) -> None:
        """Update what is picked and held after a clause's scopes (action, object).

        A clause that drops or stacks releases the cubes it picked itself, or else the cube
        picked last ("drop it into the left box" after "pick up the red cube").
        """
        picked_here = [o for a, o in scopes if a == "pickup"]
        for object_id in picked_here:
            if object_id not in self.picked:
                self.picked.append(object_id)
            if object_id not in self.held:
                self.held.append(object_id)
        releases = sum(1 for a, _ in scopes if a in ("drop", "stack"))
        if releases:
            carried = picked_here or self.held[-1:]
            for cube in carried:
                if cube in self.held:
                    self.held.remove(cube)

    def copy(self) -> "DiscourseState":
        return DiscourseState(list(self.mentioned), list(self.picked), list(self.held))
