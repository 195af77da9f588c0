"""Where a cube can go: on another cube or into a bin, nowhere else.

A put whose destination is said with any other relation ("under the blue cube", "next to the
left bin", "in front of the red cube") is not something the robot can do, and reading it as
"on" or "in" would do something else than asked. ``unsupported_place`` finds such a
destination in the words of an instruction: a relation after a verb of putting with no "on" or
"in" destination anywhere in its clause (there, the relation picks out an object instead:
"put the cube next to the blue cube in the left bin", "put it on the cube in front of you").
"""

from __future__ import annotations

from services.grounder.reading import is_verb

# Relations the robot cannot place a cube by, as word sequences.
_RELATIONS = (("in", "front", "of"), ("next", "to"), ("close", "to"), ("left", "of"),
              ("right", "of"), ("under",), ("underneath",), ("beneath",), ("below",),
              ("beside",), ("besides",), ("near",), ("nearby",), ("behind",), ("around",),
              ("between",), ("by",), ("against",), ("alongside",))
# Under the others: a place only the table is ("put the red cube at the bottom").
_BOTTOMS = (("at", "the", "bottom"), ("at", "the", "base"), ("to", "the", "bottom"),
            ("at", "the", "very", "bottom"))
_PLACING = frozenset({"put", "place", "set", "move", "stack", "drop", "lay", "carry", "bring",
                      "shift", "position", "leave", "dump", "toss", "throw", "slide", "give",
                      "hand", "pass", "show", "offer"})
# Whom a cube would be handed to ("give it to me", "hand me the red cube", "bring us one").
_PEOPLE = frozenset({"me", "us", "him", "her"})
_DESTINATIONS = frozenset({"on", "onto", "in", "into", "to", "atop", "upon", "inside"})
# Places that are neither a cube nor a bin ("put the blue cube on the table").
_SURFACES = frozenset({"table", "floor", "ground", "desk"})
_CLAUSE_ENDS = frozenset({".", "!", "?", ";", "then", "and"})


def unsupported_place(words: list[str]) -> str | None:
    """Where (as said: "under something", "on the table", "hand it to you") a put's destination
    is that the robot cannot carry out, or None."""
    for clause in _putting_clauses(words):
        relations, destination, i = [], False, 0
        if any(w in _PEOPLE and (k == 0 or clause[k - 1] != "for")   # ("... for me": please)
               for k, w in enumerate(clause)):
            return "hand it to you"
        for k, word in enumerate(clause[:-1]):
            if word in _DESTINATIONS and clause[k + 1] in ("the", "a", "your") and \
                    clause[k + 2:k + 3] and clause[k + 2] in _SURFACES and \
                    not any(w in _DESTINATIONS for w in clause[k + 3:]):
                return f"{word} the {clause[k + 2]}"
        bottom = next((r for r in _BOTTOMS for k in range(len(clause))
                       if tuple(clause[k:k + len(r)]) == r), None)
        if bottom is not None and not any(w in _DESTINATIONS - {"to"} for w in clause) and \
                not _on_it(words):
            # ("put the red cube at the bottom": on the bottom cube; "put the green cube at
            # the bottom and the red cube on top of it" is a tower, asked about as it was)
            return " ".join(bottom)
        while i < len(clause):
            relation = next((r for r in _RELATIONS if tuple(clause[i:i + len(r)]) == r), None)
            if relation is not None:
                relations.append(" ".join(relation))
                i += len(relation)
                continue
            destination = destination or clause[i] in _DESTINATIONS
            i += 1
        if relations and not destination:
            return f"{relations[0]} something"
    return None


def _on_it(words: list[str]) -> bool:
    return any(words[k:k + len(p)] == p for p in (["on", "top", "of", "it"], ["on", "it"],
                                                 ["onto", "it"]) for k in range(len(words)))


def _putting_clauses(words: list[str]) -> list[list[str]]:
    """The words after each verb of putting, to the end of its clause; a clause with no verb of
    its own after "and" puts too ("stack the red cube on the green cube and the blue cube next
    to it")."""
    clauses, current = [], None
    for k, word in enumerate(words):
        if word in _CLAUSE_ENDS:
            if current is not None:
                clauses.append(current)
            current = [] if current is not None and word == "and" and not is_verb(
                words[k + 1] if k + 1 < len(words) else "") else None
        elif word in _PLACING:
            if current is not None:
                clauses.append(current)
            current = []
        elif current is not None:
            current.append(word)
    if current is not None:
        clauses.append(current)
    return clauses
