"""What people mean besides "put X in Y": prohibitions, corrections, towers in order, sorting
rules, stacks as things — read before the grammar, as rules over the words.

``read(text, world, objects_of)`` returns a ``Reading``: the positive instruction to ground (in
plain words the grammar reads), and what the user excluded. Each rule is general, over word
classes (a colour, a side, a noun of a cube or a bin), never over whole sentences:

- **prohibitions** ("do not / don't / never pick up X", "without moving X", "hands off X",
  "ignore X", "leave X alone / where it is", "X stays put", "keep your right hand still", "X
  should not go in Y", "..., not the left one") are taken out of the instruction and kept as
  exclusions: a cube never picked up, a bin never dropped into, a hand never used. A pronoun
  right after a fronted prohibition means its object ("without moving the blue cube, put the
  green cube on top of it").
- **selections** ("everything except X", "apart from X, all the cubes", "whichever cube isn't
  red", "the cube that is neither green nor red") take X out of what the phrase may mean.
- **corrections** ("..., I mean Y", "... wait, no, Y", "hmm, actually Y is better", "no, sorry,
  Y", "scratch that, Y"): Y replaces what it corrects — a whole clause when it has a verb, the
  last place when it is a place ("on the blue cube"), else the last noun phrase of its kind.
- **towers in order** ("a tower: blue at the base, red above it, green at the very top",
  "stack them up with red on the bottom, then blue, then green"): the stacks, bottom-up.
- **sorting rules** ("blue belongs on the left", "left bin gets the blue cubes", "anything blue
  into the right bin, whatever is left over into the left bin"): every cube of the colour.
- **waiting to see** ("wait until you see the red cube, then put it in the left bin", "once
  the blue cube shows up, ..."): the condition adds nothing to steps that already wait for what
  they need; its noun phrase goes to the rest's "it" (``sightings``).
- **steps said out of order** ("A after you put X in Y", "before putting X in Y, A", "A, but
  first B", "A once X is in Y"): put in the order meant (``ordering``).
- **a cube with no verb of its own** after a put ("... and the blue cube too"): the same put with
  it (``ellipsis``).
- **a bare "on top"** ("..., then put the blue cube on top"): on the cube the last put left on
  top (``on_top``).
- **how many** ("three cubes" with four on the table, "... but keep one"): a count that does not
  fit what it sees makes it ask which (``quantities``).
- **stacks as things** ("the stack / the pile", "whatever is sitting on the red cube", "the
  lone cube", "add the blue cube to the pile").

What a rule cannot read is left in the words, where the grounder's unknown words make the robot
ask instead of act (``core.analyze``).
"""

from __future__ import annotations

from collections import Counter

from common import tasks
from services.grounder.arrangements import (after_done, partitives, sorting_rules,
                                            stack_things, towers)
from services.grounder.corrections import corrections
from services.grounder.descriptions import descriptions
from services.grounder.hands import hand_said_after, hands_said
from services.grounder.prohibitions import prohibitions, selections
from services.grounder.bin_contents import bin_left_to_use, bins_by_contents
from services.grounder.ellipsis import (another_one, ellipsis, gapped_one, headless_other,
                                         other_bin, shared_destination)
from services.grounder.on_top import on_top
from services.grounder.ordering import ordering
from services.grounder.quantities import counts, spared_some
from services.grounder.sightings import sightings
from services.grounder.reading import CLAUSE_BREAKS, FILLERS, KEEP, ObjectsOf, Reading
from services.grounder.symbols import World
from services.grounder.tagger import tokenize
from services.grounder.remainders import remainders
from services.grounder.whole_tower import whole_tower


def read(text: str, world: World, objects_of: ObjectsOf) -> Reading:
    """The positive instruction of ``text`` and its exclusions (see the module docstring).
    ``objects_of(words)`` grounds a noun phrase to the objects it may mean."""
    said = [w for w in tokenize(text, keep=KEEP) if w not in FILLERS]
    words = said
    reading = Reading(text="")
    words = corrections(words, reading)
    words = hand_said_after(hands_said(words))
    words = sightings(words, reading)
    words = ordering(words, reading)
    words = spared_some(words, reading)
    colours = Counter(world.color_of(c) for c in world.cubes)
    words = ellipsis(shared_destination(another_one(gapped_one(headless_other(words),
                                                               colours))))
    words = stack_things(words, world, objects_of, reading)
    words = partitives(descriptions(words))
    words = selections(words, world, objects_of, reading)
    words = prohibitions(words, world, objects_of, reading)
    task = tasks.get(world.task)
    if task.releases_onto("cube"):
        words = towers(words, world, reading)
        words = whole_tower(words, world, reading)
        words = on_top(words)
    if task.releases_onto("bin"):
        words = bin_left_to_use(bins_by_contents(words, world, objects_of), world, reading)
        words = sorting_rules(other_bin(words), world, reading)
    words = remainders(words, world, objects_of, reading)
    words = after_done(words)
    words = counts(words, world, reading)
    # what no rule changed is grounded as it was typed (a "." added changes nothing said)
    unchanged = [w for w in words if w != "."] == [w for w in said if w != "."]
    reading.text = text if unchanged and not reading.exclusions else " ".join(words)
    content = [w for w in words if w not in CLAUSE_BREAKS and w not in ("please", "just",
                                                                           "ok", "okay", "so",
                                                                           "now", "also")]
    if not content and (reading.exclusions or reading.retracted):
        reading.nothing = True
    return reading
