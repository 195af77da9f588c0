"""A bin said by what is in it: "the empty bin", "the bin with the red cube", "the same bin as
the red cube", "the bin the red cube is in". Read as they were, nothing picked out the bin (the
robot asked which bin, or found nowhere to put the cube). Each is said as the bin's own name
when what the table holds decides it; otherwise the words stay, and the robot asks. And "a
bin" ("any bin", "either bin") when the user said not to use the other one is the bin left
("don't use the right bin. Put the red cube in a bin." took the right bin, and was refused)."""

from __future__ import annotations

from services.grounder.reading import ObjectsOf, Reading, name_of, np_end
from services.grounder.symbols import World

_BIN = {"bin", "box", "basket", "container", "bucket", "tray", "crate"}


def bins_by_contents(words: list[str], world: World, objects_of: ObjectsOf) -> list[str]:
    """``words`` with each bin said by what is in it named as that bin (the module)."""
    out: list[str] = []
    i = 0
    while i < len(words):
        found = _bin_said_at(words, i, world, objects_of)
        if found is not None:
            end, bin_id = found
            out += name_of(world, bin_id)
            i = end
            continue
        out.append(words[i])
        i += 1
    return out


def _bin_said_at(words: list[str], i: int, world: World, objects_of: ObjectsOf
                 ) -> tuple[int, str] | None:
    """(the end of the words, the bin) for a bin said by its contents at ``i``, or None."""
    if words[i] != "the":
        return None
    if words[i + 1:i + 2] == ["empty"] and words[i + 2:i + 3] and words[i + 2] in _BIN:
        empty = [b for b in world.bins if not any(world.objects[c].in_ == b for c in world.cubes)]
        return (i + 3, empty[0]) if len(empty) == 1 else None
    if words[i + 1:i + 3] == ["same", "bin"] and words[i + 3:i + 4] == ["as"]:
        return _holding(words, i + 4, world, objects_of)
    if words[i + 1:i + 2] and words[i + 1] in _BIN:
        if words[i + 2:i + 3] == ["with"]:
            found = _holding(words, i + 3, world, objects_of)
            if found is not None and words[found[0]:found[0] + 2] == ["in", "it"]:
                return found[0] + 2, found[1]
            return found
        end = np_end(words, i + 2)
        if end is not None and words[end:end + 2] in (["is", "in"], ["went", "in"],
                                                     ["went", "into"]):
            found = _holding(words, i + 2, world, objects_of)
            return (end + 2, found[1]) if found is not None else None
    return None


def _holding(words: list[str], j: int, world: World, objects_of: ObjectsOf
             ) -> tuple[int, str] | None:
    """The bin the cube said at ``j`` is in, with the end of its words; None when the words
    name no single cube in a bin."""
    end = np_end(words, j)
    if end is None:
        return None
    cubes = [c for c in objects_of(words[j:end]) if c in world.cubes]
    bins = {world.objects[c].in_ for c in cubes}
    if len(cubes) != 1 or None in bins:
        return None
    return end, bins.pop()


_ANY_BIN = (["a", "bin"], ["any", "bin"], ["either", "bin"], ["a", "box"], ["any", "box"],
            ["a", "basket"], ["a", "container"], ["one", "of", "the", "bins"])


def bin_left_to_use(words: list[str], world: World, reading: Reading) -> list[str]:
    """``words`` with a bin said as any bin ("in a bin") named as the one bin no exclusion of
    ``reading`` keeps clear, when there is one."""
    barred = {b for e in reading.exclusions for b in e.bins}
    left = [b for b in world.bins if b not in barred]
    if not barred or len(left) != 1:
        return words
    out: list[str] = []
    i = 0
    while i < len(words):
        said = next((p for p in _ANY_BIN if words[i:i + len(p)] == p), None)
        if said is not None and out and out[-1] in ("in", "into", "inside", "to"):
            out += name_of(world, left[0])
            i += len(said)
            continue
        out.append(words[i])
        i += 1
    return out
