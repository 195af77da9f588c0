"""Corrections: "..., I mean Y", "... wait, no, Y", "hmm, actually Y is better", "no, sorry,
Y", "scratch that, Y". Y replaces what it corrects: a whole clause when it has a verb (its "it"
is what the corrected clause moved), the last place when it is a place ("on the blue cube"),
else the last noun phrase of its kind; nothing of the corrected part is carried out."""

from __future__ import annotations

from services.grounder.lexicon import COLOR_WORDS
from services.grounder.reading import (NOUNS, PREPOSITIONS, SENTENCE_ENDS, Reading, is_verb,
                                       kind_of, noun_phrases)


_MARKERS = (("wait", ","), ("scratch", "that"), ("i", "mean"), ("i", "meant"), ("make", "that"),
            ("or", "rather"), ("wait", "no"), ("no", "wait"), ("no", "sorry"),
            ("sorry", "no"), ("no",), ("actually",), ("rather",), ("sorry",),
            ("correction",), ("instead",), ("oops",), ("whoops",), ("my", "bad"),
            ("nope",),
            # (not "hold on to the red cube": only with a pause after it)
            ("hold", "on", ","), ("hold", "on", "."), ("hang", "on", ","), ("hang", "on", "."),
            ("wait", "a", "second"), ("wait", "a", "moment"), ("wait", "a", "minute"))
_RETRACTIONS = (["do", "not"], ["do", "not", "do", "that"], ["do", "not", "do", "it"],
                ["do", "not", "do", "anything"], ["never", "mind"], ["forget", "it"],
                ["forget", "that"], ["cancel", "that"], ["cancel"], ["do", "nothing"],
                ["forget", "about", "it"],
                ["do", "not", "bother"], ["leave", "it"], ["not", "that"])
_RETRACTIONS_LONGEST_FIRST = sorted(_RETRACTIONS, key=len, reverse=True)
_TRAILING = (("is", "better"), ("would", "be", "better"), ("is", "fine"), ("instead",),
             ("please",), ("is", "what", "i", "want"), ("better",))


def _marker_at(words: list[str], i: int) -> int:
    """The length of the correction marker run starting at ``i`` (0 when none)."""
    j = i
    found = False
    while j < len(words):
        for marker in _MARKERS:
            if tuple(words[j:j + len(marker)]) == marker:
                j += len(marker)
                found = True
                break
        else:
            if found and words[j] in (",", ".", "!"):
                j += 1
                continue
            break
    return j - i if found else 0


def corrections(words: list[str], reading: Reading) -> list[str]:
    """Replace what a correction corrects (the module docstring)."""
    for _ in range(8):
        spot = _find_correction(words)
        if spot is None:
            return words
        start, marker_end = spot
        end = marker_end
        while end < len(words) and words[end] not in SENTENCE_ENDS and not (
                words[end] in (",", "and") and end + 1 < len(words)
                and (is_verb(words[end + 1]) or words[end + 1] in ("and", "then"))):
            end += 1   # to the end of the sentence, or of the clause ("..., and drop it ...")
        fix = _strip_trailing(words[marker_end:end])
        before = words[:start]
        while before and before[-1] in (",", ".", "!", ";"):
            before = before[:-1]
        # what is corrected: this sentence up to the marker, or the sentence before
        s = len(before)
        while s > 0 and before[s - 1] not in SENTENCE_ENDS:
            s -= 1
        corrected = before[s:]
        if _retracts([w for w in fix if w not in (",", ".", "!")]):
            # "..., actually no, don't": what it corrects is taken back, nothing in its place
            reading.corrected = reading.retracted = True
            # (what was said before the part taken back is asked about before it is done:
            # "Put A. Put B. Actually, don't." may mean neither)
            reading.kept_before_retraction |= any(w not in (",", ".", "!", ";")
                                                  for w in words[:s])
            words = words[:s] + words[end:]
            continue
        if not fix:
            reading.problems.append("you started to correct something but did not say what "
                                    "instead: tell me the whole instruction again")
            return words[:s] + words[end:]
        replaced = _apply_fix(corrected, fix)
        if replaced is None:
            reading.problems.append(f"I'm not sure what {' '.join(fix)!r} corrects: tell me "
                                    f"the whole instruction again")
            return words[:s] + words[end:]
        reading.corrected = True
        words = words[:s] + replaced + words[end:]
    return words


def _find_correction(words: list[str]) -> tuple[int, int] | None:
    for i in range(1, len(words)):
        if words[i - 1] not in (",", ".", "!", ";") and not (
                words[i] in ("i", "scratch", "actually", "or", "rather", "make")
                and words[i - 1] not in ("you", "to")):
            continue
        n = _marker_at(words, i)
        if n == 0:
            continue
        if words[i:i + 1] == ["make"] and not any(w in NOUNS or w in COLOR_WORDS
                                                  for w in words[i + n:i + n + 4]):
            continue
        start = i
        while start > 0 and words[start - 1] in ("wait", ","):
            start -= 1   # "wait, no, ...": the "wait" belongs to the marker
        if words[start] == ",":
            start += 1
        content_before = [w for w in words[:start] if w not in (",", ".", "!", ";")]
        if content_before:
            return start, i + n
    for i in range(1, len(words)):
        # "Put the blue cube in the right bin. Never mind.": taken back with no marker before
        if words[i - 1] in (",", ".", "!", ";") and any(
                words[i:i + len(r)] == r and (i + len(r) == len(words) or words[i + len(r)] in
                                              (",", ".", "!", ";"))
                for r in _BARE_RETRACTIONS) and \
                any(w not in (",", ".", "!", ";") for w in words[:i]):
            return i, i
    return None


# Said alone after an instruction, these take it back ("..., never mind").
_BARE_RETRACTIONS = (["never", "mind"], ["forget", "it"], ["forget", "that"],
                     ["cancel", "that"], ["forget", "about", "it"])


def _retracts(fix: list[str]) -> bool:
    """Whether ``fix`` is one way of taking back, or several ("never mind, forget it"); an
    empty one is not ("No wait.": what instead is not said)."""
    if not fix:
        return False
    while fix:
        taken = next((r for r in _RETRACTIONS_LONGEST_FIRST if fix[:len(r)] == r), None)
        if taken is None:
            return False
        fix = fix[len(taken):]
    return True


def _strip_trailing(fix: list[str]) -> list[str]:
    changed = True
    while changed:
        changed = False
        for tail in _TRAILING:
            if len(fix) > len(tail) and tuple(fix[-len(tail):]) == tail:
                fix = fix[:-len(tail)]
                changed = True
    return [w for w in fix if w != ","] if len(fix) > 1 else fix


_REVERSED = (["the", "other", "way", "round"], ["the", "other", "way", "around"],
             ["other", "way", "round"], ["other", "way", "around"], ["vice", "versa"],
             ["the", "reverse"], ["the", "opposite", "way"], ["the", "opposite", "way", "round"])


def _apply_fix(corrected: list[str], fix: list[str]) -> list[str] | None:
    if not corrected:
        return None
    if [w for w in fix if w not in (",", ".", "!")] in _REVERSED:
        return _reversed(corrected)
    if is_verb(fix[0]) or fix[0] in ("pick",):
        # a whole clause again: its pronoun means what the corrected clause moved
        spans = noun_phrases(corrected)
        first = corrected[spans[0][0]:spans[0][1]] if spans else None
        out = []
        for w in fix:
            out.extend(first if w in ("it", "them") and first else [w])
        return out
    if fix[0] in PREPOSITIONS:
        cut = max((i for i, w in enumerate(corrected) if w in PREPOSITIONS and i > 0),
                  default=None)
        if cut is None:
            return None
        while cut > 0 and corrected[cut - 1] in ("on", "of", "top") and corrected[cut] in (
                "top", "of"):
            cut -= 1
        return corrected[:cut] + fix
    spans = noun_phrases(fix)
    if not spans:
        return None
    kind = kind_of(fix)
    targets = [sp for sp in noun_phrases(corrected)
               if kind is None or kind_of(corrected[sp[0]:sp[1]]) in (kind, None)]
    if not targets:
        return None
    a, b = targets[-1]
    phrase = fix[spans[0][0]:spans[0][1]]
    return corrected[:a] + phrase + corrected[b:]


def _reversed(corrected: list[str]) -> list[str] | None:
    """"Stack the red cube on the green one, no, the other way round": the two cubes change
    places ("stack the green one on the red cube"); None unless the clause puts one cube on or
    in another place that is a cube (a cube and a bin cannot change places)."""
    spans = [sp for sp in noun_phrases(corrected) if kind_of(corrected[sp[0]:sp[1]]) == "cube"]
    if len(spans) != 2 or not any(w in PREPOSITIONS for w in corrected[spans[0][1]:spans[1][0]]):
        return None
    (a, b), (c, d) = spans
    return corrected[:a] + corrected[c:d] + corrected[b:c] + corrected[a:b] + corrected[d:]
