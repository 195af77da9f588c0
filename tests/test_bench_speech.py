"""``bench speech`` scores what the dialog makes of what was heard: the N-best choice by the
dialog's own rule, and the answers to which-questions through the grounder's ``Choice``."""

from __future__ import annotations

from services.cli.bench_speech import Grounding, Record, score
from services.dialog.hearing import Decoded, DecoderSettings

SAID = "Pick up the blue cube with your right hand."
HEARD = "pick up the blue cube with your right hand"
LEFT = "pick up the blue cube with your left hand"
ASKED = ("stacking-06", "pick up the blue cube")   # the blue cube on your left or right


def instruction(nbest: list[str], margins: list[float]) -> Record:
    decoded = Decoded(nbest[0], nbest, 1.0, margins)
    return Record("instruction", "v", SAID, 3.0, None, 0.0, decoded, 0.5, -0.5, "sorting-01")


def test_the_dialogs_choice_among_the_hypotheses_is_what_is_scored():
    g = Grounding()
    assert g.outcome("sorting-01", SAID, [HEARD]) == "taken_same"
    assert g.outcome("sorting-01", SAID, [HEARD, HEARD + " now"]) == "taken_same"
    assert g.outcome("sorting-01", SAID, [LEFT]) == "taken_other"
    assert g.outcome("sorting-01", SAID, [LEFT, HEARD]) == "confirmed_same"
    assert g.outcome("sorting-01", SAID, ["put the red cube in the lift bin", HEARD]) \
        == "confirmed_same"
    assert g.outcome("sorting-01", SAID, ["put the red cube in the lift bin"]) == "not_heard"
    assert g.outcome("sorting-01", SAID, []) == "not_heard"


def test_the_n_best_margin_decides_what_the_dialog_weighs():
    records = [instruction([LEFT, HEARD], [0.0, 0.01]), instruction([HEARD, LEFT], [0.0, 0.2])]
    g = Grounding()
    wide = score(records, DecoderSettings(nbest_margin=99.0, min_lm_per_word=-99.0), g, {})
    assert wide["outcomes"] == {"taken_same": 0, "taken_other": 0, "confirmed_same": 2,
                                "confirmed_none": 0, "not_heard": 0}
    assert wide["grounds_same"] == 0.5 and wide["confirmed"] == 1.0 and wide["reached"] == 1.0
    narrow = score(records, DecoderSettings(nbest_margin=0.05, min_lm_per_word=-99.0), g, {})
    assert narrow["nbest_same"] == 0.5 and narrow["confirmed"] == 0.5
    assert narrow["groundable"] == 2
    best_only = score(records, DecoderSettings(min_lm_per_word=-99.0), g, {}, nbest=1)
    assert best_only["nbest_same"] == 0.5 and best_only["taken_wrong"] == 0.5


def test_an_answer_to_which_one_is_right_when_it_chooses_what_the_answer_said_does():
    g = Grounding()
    assert g.which_same(*ASKED, "the one on your left", "my left")
    assert g.which_same(*ASKED, "the one on your left", "the left one")
    assert not g.which_same(*ASKED, "the one on your left", "the one on your right")
    assert not g.which_same(*ASKED, "the one on your left", "")
    assert g.which_same(*ASKED, "never mind", "forget it")
    assert not g.which_same(*ASKED, "never mind", "the left one")
    # still ambiguous is the same only as still ambiguous, not as fitting none
    assert g.which_same(*ASKED, "the blue one", "the blue one")
    assert not g.which_same(*ASKED, "the blue one", "the red one")


def test_an_instruction_said_instead_of_an_answer_counts_only_when_heard_as_one():
    said = "pick up the red cube"

    def instead(grammar: str, posterior: float) -> Record:
        return Record("instead", "v", said, 1.5, Decoded(grammar, [grammar], posterior, [0.0]),
                      0.1, Decoded(said, [said], 0.9, [0.0]), 0.3, -0.5)

    records = [instead("it cannot", 0.95)]
    g = Grounding()
    # a bar the grammar's answer passes: taken as "it cannot", the instruction lost
    sure = score(records, DecoderSettings(bestpath=True, min_answer_posterior=0.9,
                                          min_lm_per_word=-99.0), g, {})
    assert (sure["instead"], sure["instead_heard"]) == (1, 0)
    # no bar: the trigram model is asked too, and hears the instruction
    asked = score(records, DecoderSettings(bestpath=True, min_answer_posterior=0.0,
                                           min_posterior=0.5, min_lm_per_word=-99.0), g, {})
    assert asked["instead_heard"] == 1


def test_tuning_only_the_thresholds_decodes_once_with_the_packaged_settings(monkeypatch):
    import dataclasses

    from services.cli import bench_speech
    packaged = DecoderSettings(lw=5.5, wip=0.7, min_lm_per_word=-1.4)
    decoded_with = []

    def records(recognizer_for, voices, corpus, indices, out, **kw):
        return []

    def thresholds(records, settings, grounding, corrected):
        decoded_with.append(settings)
        measured = {"nbest_same": 1.0, "reached": 1.0, "answers_right": 1, "answers": 1,
                    "which_right": 0, "which": 0, "off_domain_rejected": 1, "off_domain": 1,
                    "decode_per_audio_s": 0.1, "grounds_same": 1.0, "instead_heard": 0,
                    "instead": 0}
        return dataclasses.replace(settings, min_lm_per_word=-1.2), measured

    monkeypatch.setattr(bench_speech, "_records", records)
    monkeypatch.setattr(bench_speech, "_fold_recognizers", lambda corpus, settings: None)
    monkeypatch.setattr(bench_speech, "_thresholds", thresholds)
    corpus = bench_speech.Corpus.load()
    chosen, _ = bench_speech.tune(lambda line: None, corpus, None, {}, [],
                                  only_thresholds=packaged)
    assert len(decoded_with) == 1                      # no decoder setting was searched
    assert (decoded_with[0].lw, decoded_with[0].wip) == (5.5, 0.7)
    assert (chosen.lw, chosen.wip, chosen.min_lm_per_word) == (5.5, 0.7, -1.2)


def test_thresholds_without_tuning_is_refused_in_one_line():
    import subprocess
    import sys
    run = subprocess.run([sys.executable, "-m", "services.cli", "bench", "speech",
                          "--thresholds", "--no-tune"], capture_output=True, text=True,
                         timeout=60)
    assert run.returncode == 2
    assert run.stderr.strip().count("\n") == 0 and "--thresholds" in run.stderr
