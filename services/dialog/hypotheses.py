"""Which of a recognizer's hypotheses of a spoken instruction was said: the rule the dialog
loop follows, pure, so that ``specrepair bench speech`` measures what a user gets.

The hypotheses are grounded best first, one at a time (each a call to the grounder), and after
each grounding ``weigh`` says what to do next:

- the best grounds (steps or a which-question, no problems): ground the next best too; take the
  best when the next best means the same (the same steps and questions) or does not ground, or
  when there is no other hypothesis; confirm both in turn when they mean different things;
- the best does not ground: ground the next ones in turn; the first that grounds is confirmed
  ("Did you say: ...?");
- none grounds: say what was heard and ask again.

A hypothesis that says what not to do, or takes something back, where the best does not
(``heeded``: "avoid the red cube" heard "add the red cube") is weighed next after the best.

Heard through noise by a second recognizer (``Spoken.agree``), the best is taken only when the
next best, the first recognizer's, means the same: when the next does not ground the best is
confirmed too. Heard in a noisy recording (``Spoken.read_back``), nothing is taken unconfirmed:
what would be taken is said back first. A question is cheap; steps the person did not ask for
are not. A reading the person said "no" to (``refused``: "Did you say ...?" "No.") counts as
one that does not ground when they say the instruction again: the noise that made the robot
mishear it once often makes it mishear it the same way, and asking the same question again
would be asking the person to repeat themselves for nothing.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass
from typing import Literal

from common.messages import GroundReply

Step = Literal["ground", "take", "confirm", "not_heard"]


@dataclass(frozen=True)
class Spoken:
    """What a recognizer heard besides its best hypothesis: the others, best first, whether
    the best is taken only when the next best means the same (``agree``), and whether what
    is taken is said back first (``read_back``)."""
    others: tuple[str, ...] = ()
    agree: bool = False
    read_back: bool = False

    def weighed(self, best: str, limit: int) -> list[str] | None:
        """The hypotheses to weigh, ``best`` first, each once and at most ``limit``; None when
        there is nothing to weigh (typed text, or one hypothesis that needs no agreement)."""
        others = [h for h in dict.fromkeys(" ".join(a.split()) for a in self.others)
                  if h and h != best]
        return [best, *others[:limit - 1]] if others or self.agree or self.read_back else None


@dataclass(frozen=True)
class Weighing:
    """What to do next: ``ground`` hypothesis ``index``; ``take`` hypothesis ``index``;
    ``confirm`` the hypotheses ``confirm`` in turn; or say it was ``not_heard``."""
    step: Step
    index: int = 0
    confirm: tuple[int, ...] = ()


def grounds(reply: GroundReply) -> bool:
    """Whether a grounding understood the whole instruction: steps (or a question about
    which object is meant) and no words it could not read."""
    return not reply.problems and bool(reply.clarifications or (reply.scopes
                                                                and reply.spec.conjuncts))


def reading(reply: GroundReply) -> tuple:
    """What a grounding means, to tell two hypotheses apart: its steps and what it asks."""
    return (tuple((s.action, s.gripper, s.object) for s in reply.scopes),
            tuple((c.span.words, tuple(k.object for k in c.candidates))
                  for c in reply.clarifications))


def weigh(replies: Sequence[GroundReply], count: int, agree: bool = False,
          read_back: bool = False, refused: Collection[tuple] = ()) -> Weighing:
    """The next step, given the groundings of the first ``len(replies)`` of ``count``
    hypotheses (best first; the groundings in the same order); ``agree``: the best is taken
    only when the next means the same; ``read_back``: what would be taken is confirmed;
    ``refused``: readings (``reading``) the person said were not what they said."""
    step = _weigh(replies, count, agree, refused)
    return Weighing("confirm", confirm=(step.index,)) if read_back and step.step == "take" \
        else step


def _weigh(replies: Sequence[GroundReply], count: int, agree: bool,
           refused: Collection[tuple]) -> Weighing:
    if not 0 < len(replies) <= count:
        raise ValueError(f"{len(replies)} groundings of {count} hypotheses")
    clean = [i for i, reply in enumerate(replies)
             if grounds(reply) and reading(reply) not in refused]
    if len(clean) >= 2:  # the best and the next best both ground
        a, b = clean[:2]
        if reading(replies[a]) == reading(replies[b]):
            return Weighing("take", a)
        return Weighing("confirm", confirm=(a, b))
    if clean and clean[0] != 0:
        return Weighing("confirm", confirm=(clean[0],))
    if clean:  # the best grounds: does the next best mean the same?
        if len(replies) >= 2 or count == 1:
            return Weighing("confirm", confirm=(0,)) if agree else Weighing("take", 0)
        return Weighing("ground", 1)
    if len(replies) < count:
        return Weighing("ground", len(replies))
    return Weighing("not_heard")


# Words that say what not to do, or take back what was said: misheard away ("avoid the red
# cube" heard "add the red cube"), the rest would be done against what the person said.
CAUTION_WORDS = frozenset({
    "not", "don't", "doesn't", "isn't", "aren't", "shouldn't", "mustn't", "never", "no",
    "neither", "nor", "without", "except", "excluding", "besides", "apart", "avoid", "ignore",
    "leave", "untouched", "off", "stay", "stays", "remain", "remains", "keep", "still",
    "scratch", "instead", "wait", "sorry", "actually", "mean", "meant", "oops", "whoops",
    "rather", "correction", "but", "only"})


def heeded(texts: Sequence[str]) -> list[str]:
    """The hypotheses best first, with the first that has a word of ``CAUTION_WORDS`` the best
    lacks moved up to second: the best and the next are grounded, and when they mean different
    things the robot asks "Did you say ...?" rather than act on the best."""
    texts = list(texts)
    if len(texts) < 3:
        return texts
    best = set(texts[0].split())
    cautious = [k for k, text in enumerate(texts[1:], 1)
                if (set(text.split()) - best) & CAUTION_WORDS]
    if not cautious or cautious[0] == 1:
        return texts
    k = cautious[0]
    return [texts[0], texts[k]] + texts[1:k] + texts[k + 1:]


def choose(texts: Sequence[str], ground, agree: bool = False, read_back: bool = False,
           refused: Collection[tuple] = ()) -> tuple[Weighing, list[GroundReply]]:
    """``weigh`` run to its end over ``texts`` (best first) with ``ground(text) ->
    GroundReply`` called as the dialog would call the grounder: the final step and the
    groundings made."""
    if not texts:
        return Weighing("not_heard"), []
    replies = [ground(texts[0])]
    while True:
        step = weigh(replies, len(texts), agree, read_back, refused)
        if step.step != "ground":
            return step, replies
        replies.append(ground(texts[step.index]))
