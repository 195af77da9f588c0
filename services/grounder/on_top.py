""""On top" with nothing after it: "put the red cube on the green cube, then put the blue cube on
top" means on top of what the last clause put there (the red cube), not on the cube being moved;
so does "on top of everything" ("of the tower", "of them all"). The bare "on top" is given the
cube the last put left on top; with none before it, it is left as said (and asked about)."""

from __future__ import annotations

from services.grounder.reading import np_end

_PUTTING = frozenset({"put", "place", "stack", "set", "move", "lay", "pile", "add"})
# What "on top of ..." may say of the cubes already stacked: the top of them.
_THE_WHOLE = (["it", "all"], ["them", "all"], ["all", "of", "them"], ["the", "tower"],
              ["the", "stack"], ["the", "pile"], ["the", "others"], ["the", "rest"],
              ["both", "of", "them"], ["both"], ["them"], ["all", "cubes"],
              ["all", "the", "cubes"])   # ("everything" is read as "all cubes")


def on_top(words: list[str]) -> list[str]:
    """The words with each bare "on top" naming the cube the last put left on top."""
    out: list[str] = []
    last_top: list[str] | None = None   # the words naming the cube put on top last
    carried: list[str] | None = None     # the cube the current clause moves
    i = 0
    while i < len(words):
        w = words[i]
        if w in _PUTTING or (w in ("then", ",", "and") and np_end(words, i + 1)):
            # (a clause with no verb of its own: "..., then the blue cube on top")
            end = np_end(words, i + 1)
            carried = words[i + 1:end] if end is not None else carried
        if w in ("on", "onto") and words[i + 1:i + 2] == ["top"] and last_top is not None \
                and carried != last_top:
            if words[i + 2:i + 3] != ["of"]:
                out += ["on"] + last_top      # "... on top"
                i += 2
                continue
            if words[i + 3:i + 4] in (["that"], ["it"], ["this"]):
                out += ["on"] + last_top      # "... on top of that"
                i += 4
                continue
            whole = next((len(p) for p in _THE_WHOLE if words[i + 3:i + 3 + len(p)] == p), 0)
            if whole:
                out += ["on"] + last_top      # "... on top of the tower", "... of them all"
                i += 3 + whole
                continue
        if w in ("on", "onto") and carried and words[i + 1:i + 2] != ["it"]:
            last_top = carried   # "put the red cube on (top of) the green cube"
        out.append(w)
        i += 1
    return out
