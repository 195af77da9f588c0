"""What the recognizer heard in a recording reaches the dialog's worker as one event: the text,
the other hypotheses (for an instruction only) and whether the best must be agreed on."""

from __future__ import annotations

from common.messages import Utterance
from services.dialog import events as ev
from services.dialog.hearing import Hearing
from services.dialog.hypotheses import Spoken
from services.dialog.service import Dialog


def heard(hearing, expect: str) -> ev.Heard:
    dialog = Dialog(None, lambda say: None, transcribe=lambda wav, expect: hearing)
    dialog._transcribe(Utterance(session_id="s-1", audio_wav=b"RIFF"), expect)
    event = dialog._events.get_nowait()
    assert isinstance(event, ev.Heard)
    return event


def test_an_instruction_heard_through_noise_goes_on_with_its_hypotheses_to_be_agreed_on():
    hearing = Hearing(text="pick up the red cube", expect="instruction",
                      nbest=("pick up the red cube", "pick up the bread cube"),
                      needs_agreement=True, engine="whisper")
    event = heard(hearing, "instruction")
    assert event.text == "pick up the red cube"
    assert event.spoken == Spoken(("pick up the red cube", "pick up the bread cube"), True)
    noisy = Hearing(text="pick up the red cube", expect="instruction",
                    nbest=("pick up the red cube",), read_back=True, engine="whisper")
    assert heard(noisy, "instruction").spoken == Spoken(("pick up the red cube",), False, True)
    quiet = Hearing(text="pick up the red cube", expect="instruction",
                    nbest=("pick up the red cube",))
    assert heard(quiet, "instruction").spoken == Spoken(("pick up the red cube",), False)


def test_an_answer_or_plain_text_goes_on_alone():
    answer = Hearing(text="yes", expect="answer", nbest=("yes",), needs_agreement=True)
    assert heard(answer, "answer").spoken == Spoken()
    assert heard("put it in the left bin", "instruction").spoken == Spoken()
    assert heard(Hearing(text="", expect="instruction"), "instruction").text == ""
