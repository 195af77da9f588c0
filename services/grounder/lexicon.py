"""The lexicon of the production grammar: every known word with its Penn Treebank tags.

The lexicon is part of the grammar (as in the paper's production grammar and in h2sl): a word is
a terminal, and each entry ``word -> TAG`` is a lexical production. A tag may carry a subtype
after a dash that only the grammar reads (``VB-PUT`` for verbs that move a thing somewhere,
``NN-LOC`` for spatial nouns such as "left" or "middle", ``NN-HAND`` for hands and arms); its
Penn Treebank tag is the part before the dash.

Each word also has a canonical form (``cubes`` -> ``cube``) that the features read, so that a
plural or a British spelling shares the weights of the base word. ``SEMANTIC`` gives the classes
that the grounder's validation reads (colors, object nouns) to say "I don't see a yellow cube";
the DCG model itself learns word meanings from the corpus and never reads ``SEMANTIC``.
"""

from __future__ import annotations

# word: tags, preferred first. Canonical forms are given as "word=canonical".
_ENTRIES = """
VB: pick take grab lift get grasp fetch collect hold seize retrieve raise remove choose select
    snatch clutch wait go start begin use let try make keep do finish stop open close
    unstack=remove destack=remove unstacking=remove
    opens=open want need like wants=want needs=need removing=remove have has=have mind be
    repeat=do see sees=see spot spots=spot notice notices=notice observe observes=observe detect
    detects=detect appear appears=appear arrive arrives=arrive show shows=show find finds=find
VB-PUT: put place drop set move stack deposit throw toss insert transfer release lay position
    bring carry dump pile load rest stick plop slide shift return sit leave add sort
    restack=stack
VB: picking=pick taking=take grabbing=grab lifting=lift picked=pick took=take grabbed=grab
VB-PUT: putting=put placing=place dropping=drop moving=move stacking=stack placed=place
    dropped=drop moved=move adding=add positioning=position setting=set
VB-PUT: want need like
VBG: sitting=sit lying=lie resting=rest standing=stand located=locate placed=place stacked=stack
    sat=sit lies=lie rests=rest sits=sit stands=stand
RP: up down
DT: the a an this that these those each every both all another any some
PRP: it them i me one=one we us
PRP-YOU: you
PRP$: your my its their our
JJ: red blue green yellow orange purple black white pink gray grey=gray brown violet
    left right other remaining same first second last next middle center centre=center central
    inner outer top bottom upper lower empty near far closer=close close single only lone
    small big large little new final third fourth fifth sixth seventh 1st=first 2nd=second
    3rd=third 4th=fourth 5th=fifth 6th=sixth 7th=seventh farther=far further=far nearer=near
    front closed shut
JJS: leftmost rightmost innermost outermost closest nearest furthest farthest topmost uppermost
    highest lowest bottommost centermost centremost=centermost middlemost
NN: cube block box bin basket container bucket tray crate brick square piece object thing one
    table stack pile tower robot lid lids=lid
NN-LOC: left right middle center centre=center side end edge front back top bottom
NN-HAND: hand arm gripper claw
NNS: cubes=cube blocks=block boxes=box bins=bin baskets=basket containers=container
    buckets=bucket bricks=brick squares=square pieces=piece objects=object things=thing
    ones=one hands=hand arms=arm grippers=gripper
IN: in into inside on onto upon atop above over from of at near beside by under
    off onto=onto within toward towards=toward next for
TO: to
IN-WITH: with using
CC: and or but plus if until till before
RB: then please also now next finally first afterwards after again carefully gently too just
    simply kindly back lastly secondly thirdly later subsequently once immediately quickly
    slowly there here together over away as well so ahead when
UH: please ok okay hey hi hello thanks thank yes sure great
MD: can could would will should must may
CD: one two three four five 1 2 3 4 5
VBZ: is are was sits=sit lies=lie rests=rest stands=stand
WDT: that which
"""


def _parse(entries: str) -> tuple[dict[str, list[str]], dict[str, str]]:
    tags: dict[str, list[str]] = {}
    canonical: dict[str, str] = {}
    tag = ""
    for line in entries.strip().splitlines():
        if ":" in line.split()[0]:
            tag, _, rest = line.partition(":")
            tag = tag.strip()
        else:
            rest = line
        for item in rest.split():
            word, _, canon = item.partition("=")
            tags.setdefault(word, [])
            if tag not in tags[word]:
                tags[word].append(tag)
            canonical.setdefault(word, canon or word)
    return tags, canonical


LEXICON, CANONICAL = _parse(_ENTRIES)

# Word classes of the lexicon: near-synonyms that share feature weights (as a thesaurus
# would group them). A class says only which words behave alike; what a class means (that the
# NEAR words pick the object closest to the robot, that PICK verbs ground pickups) is learned by
# the model from the corpus, exactly like a word's own weights. A word may be in no class.
_CLASSES = """
PICK: pick take grab lift get grasp fetch collect hold seize retrieve raise remove choose select
    snatch clutch find
PUT: put place drop set move stack deposit throw toss insert transfer release lay position bring
    carry dump pile load rest stick plop slide shift return sit leave add sort
WANT: want need like
WAIT: wait let stop keep open close see spot notice observe detect appear arrive show
CUBE: cube block brick square piece
BIN: bin basket container bucket tray crate
THING: box object thing one
HAND: hand arm gripper claw
NEAR: closest nearest near close front closer nearer
FAR: furthest farthest far back farther further
MID: middle center central centermost middlemost innermost inner
OUT: outermost outer
TOP: top topmost upper uppermost highest
BOTTOM: bottom bottommost lowest lower
LEFT: left leftmost
RIGHT: right rightmost
OTHER: other remaining rest another last final next
ORD: first second third fourth fifth sixth seventh
ALL: both all each every these those them
INTO: in into inside within to toward
ONTO: on onto upon atop above over
WITH: with using
"""


def _parse_classes(entries: str) -> dict[str, str]:
    classes: dict[str, str] = {}
    name = ""
    for line in entries.strip().splitlines():
        if ":" in line.split()[0]:
            name, _, rest = line.partition(":")
            name = name.strip()
        else:
            rest = line
        for word in rest.split():
            classes.setdefault(word, name)
    return classes


WORD_CLASS = _parse_classes(_CLASSES)


# Words a punctuation token stands for in the grammar.
PUNCTUATION = {",": ",", ".": ".", ";": ".", "!": ".", "?": ".", ":": ",", "-": ","}

# Closed-class words are never targets of the spelling fallback: a misspelt "teh" may become
# "the", but an unknown word is never silently turned into "a" or "it".
MIN_CORRECTABLE = 3

# Semantic classes read only by validation (what the user asked for that is not on the table).
COLOR_WORDS = {"red", "blue", "green", "yellow", "orange", "purple", "black", "white", "pink",
               "gray", "brown", "violet"}
CUBE_NOUNS = {"cube", "block", "brick", "square", "piece"}
BIN_NOUNS = {"bin", "basket", "container", "bucket", "tray", "crate"}
AMBIGUOUS_NOUNS = {"box", "object", "thing", "one"}

# The value of an ordinal word ("the third red cube from the right").
ORDINALS = {"first": 1, "second": 2, "third": 3, "fourth": 4, "fifth": 5, "sixth": 6,
            "seventh": 7}

# Contractions and two-word spellings people type, rewritten before tagging.
REWRITES = {"pickup": ["pick", "up"], "pick-up": ["pick", "up"], "cannot": ["can", "not"],
            "don't": ["do", "not"], "it's": ["it", "is"], "its'": ["it", "is"],
            "that's": ["that", "is"], "i'd": ["i", "would"], "you'd": ["you", "would"],
            "i'm": ["i"], "let's": ["let", "us"], "i'll": ["i", "will"],
            "thats": ["that"], "lefthand": ["left", "hand"], "forget": ["forget"],
            "nevermind": ["never", "mind"],
            "left-most": ["leftmost"], "right-most": ["rightmost"], "far-left": ["far", "left"],
            "far-right": ["far", "right"], "top-most": ["topmost"], "bottom-most": ["bottommost"],
            "centre-most": ["centermost"], "center-most": ["centermost"],
            "righthand": ["right", "hand"], "left-hand": ["left", "hand"],
            "right-hand": ["right", "hand"], "ontop": ["on", "top"], "onto": ["onto"],
            "u": ["you"], "ur": ["your"], "pls": ["please"], "plz": ["please"],
            "thx": ["thanks"], "isn't": ["is", "not"], "aren't": ["are", "not"],
            "doesn't": ["does", "not"], "shouldn't": ["should", "not"],
            "mustn't": ["must", "not"], "won't": ["will", "not"], "can't": ["can", "not"],
            "you've": ["you", "have"], "i've": ["i", "have"], "we've": ["we", "have"],
            "you're": ["you", "are"], "colour": ["color"], "colours": ["colors"], "&": ["and"], "+": ["and"], "everything": ["all", "cubes"]}


# Several words people type for one: rewritten before tagging, longest first.
PHRASE_REWRITES = {("get", "rid", "of"): ["remove"], ("left", "most"): ["leftmost"],
                   ("right", "most"): ["rightmost"], ("pick", "-", "up"): ["pick", "up"],
                   ("take", "away"): ["remove"], ("on", "to"): ["onto"],
                   ("in", "to"): ["into"], ("top", "most"): ["topmost"],
                   ("after", "that"): ["then"], ("after", "this"): ["then"],
                   ("and", "after", "that"): ["and", "then"],
                   ("as", "soon", "as"): ["once"], ("be", "so", "kind", "as", "to"): ["please"],
                   ("be", "kind", "enough", "to"): ["please"], ("hold", "on", "to"): ["hold"],
                   ("hold", "onto"): ["hold"],
                   # how the robot works anyway: nothing to ground
                   ("one", "at", "a", "time"): [], ("one", "by", "one"): [],
                   # thanks, said before it is done ("..., on the left, please and thank you"
                   # was asked about as a bin)
                   ("please", "and", "thank", "you"): ["please"],
                   ("thank", "you", "very", "much"): [], ("thank", "you", "so", "much"): [],
                   ("thanks", "a", "lot"): [], ("thanks", "so", "much"): [],
                   ("many", "thanks"): [],
                   # one more thing to do the same with ("put the red cube as well as the blue
                   # cube in the left bin" put only the blue one there, the red one held)
                   ("and", "also"): ["and"], ("as", "well", "as"): ["and"],
                   ("along", "with"): ["and"], ("together", "with"): ["and"],
                   # a partitive of all the cubes said ("move all of the blue cubes to the
                   # right bin" proposed "put it in the right bin")
                   ("all", "of", "the"): ["all", "the"], ("both", "of", "the"): ["both", "the"],
                   ("every", "one", "of", "the"): ["all", "the"],
                   # asking to agree ("..., would you?" was asked about as a bin)
                   (",", "would", "you", "?"): ["?"], (",", "will", "you", "?"): ["?"],
                   (",", "could", "you", "?"): ["?"], (",", "can", "you", "?"): ["?"],
                   (",", "won't", "you", "?"): ["?"], (",", "okay", "?"): ["?"],
                   # when it suits ("... when you get a chance": "I can't put the red cube in
                   # the left bin and then move it again")
                   ("when", "you", "get", "a", "chance"): [], ("when", "you", "can"): [],
                   ("when", "you", "have", "a", "moment"): [], ("if", "possible"): [],
                   ("if", "it", "is", "possible"): [],
                   # the rest are left as they are anyway ("put only the red cubes in the left
                   # bin" asked which cube "only" was)
                   ("only", "the"): ["the"],
                   # where the put leaves it ("... and hold it there" picked the cube up again
                   # from where it was put; "... and leave it there" asked where to put it)
                   ("and", "leave", "it", "there"): [], ("and", "hold", "it", "there"): [],
                   ("and", "keep", "it", "there"): [], ("and", "leave", "them", "there"): [],
                   ("and", "leave", "it", "in", "place"): [],
                   ("and", "hold", "it", "in", "place"): []}
# Words a run-together typo may start with ("thecenter", "theblue"): split off when the rest
# is a known word.
LEADING_WORDS = ("the", "a", "an", "on", "in", "to", "of", "and", "it", "your", "my", "then")


def base_tag(tag: str) -> str:
    """The Penn Treebank tag of a grammar tag (``VB-PUT`` -> ``VB``)."""
    return tag.split("-", 1)[0] if tag not in ("-LRB-", "-RRB-") else tag


# The relation each relation word stands for (the corpus annotation's convention; the
# grounder reads descriptions and answers with it too).
RELATION_WORDS = {
    "left": "left", "right": "right", "leftmost": "leftmost", "rightmost": "rightmost",
    "innermost": "innermost", "inner": "innermost", "centermost": "innermost",
    "middlemost": "innermost", "middle": "center", "center": "center", "central": "center",
    "outermost": "outermost", "outer": "outermost", "top": "top", "topmost": "top",
    "upper": "top", "uppermost": "top", "highest": "top", "bottom": "bottom", "lowest": "bottom",
    "bottommost": "bottom", "lower": "bottom", "closest": "front", "nearest": "front",
    "near": "front", "close": "front", "front": "front", "furthest": "back", "farthest": "back",
    "back": "back"}
