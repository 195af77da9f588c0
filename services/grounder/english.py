"""Words of English too common to be a typo: the spelling fallback does not read them as the
lexicon word one letter away ("stuck" is not "stack", "tube" not "cube", "form" not "from",
"sight" not "right"), so they stay unknown and the robot asks about them rather than acting on
a word nobody said.

Commonness is the word's unigram log-probability in the general English language model that
comes with pocketsphinx (the recognizer's own; loaded once, in about 60 ms). A word at or above
``COMMON`` is common: the threshold sits between the real words that were misread ("cab",
"pill", "tap", "pen", ... above it) and the typos people make ("bleu", "blok", "leff", "pik",
"cubr": rarer, or not words at all). Without the model, no word counts as common.
"""

from __future__ import annotations

import functools
import logging
import os

log = logging.getLogger(__name__)

COMMON = -117_000   # on pocketsphinx's integer log scale


@functools.lru_cache(maxsize=1)
def _model():
    try:
        import pocketsphinx
        return pocketsphinx.NGramModel.readfile(
            os.path.join(pocketsphinx.get_model_path(), "en-us", "en-us.lm.bin"))
    except Exception as error:  # (no pocketsphinx, or its model unreadable)
        log.warning("no English word list (%s): every unknown word may be read as a typo",
                    error)
        return None


@functools.lru_cache(maxsize=10_000)
def is_common(word: str) -> bool:
    """Whether ``word`` is a common English word (so not a misspelling of another)."""
    model = _model()
    return model is not None and word.isascii() and word.isalpha() and \
        model.prob([word]) >= COMMON
