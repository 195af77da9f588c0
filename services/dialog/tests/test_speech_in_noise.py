"""Speech in through noise: the recording's SNR estimated, the noise front end, and the first
pass (pocketsphinx) handing what it is not sure of to Whisper."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from services.cli import speech_noise
from services.cli.speech_testset import Voice
from services.cli.speech_testset import say as spoken
from services.dialog import denoise, harmonics, whisper
from services.dialog.audio import SAMPLE_RATE, estimate_snr_db, pcm16k
from services.dialog.hearing import DecoderSettings
from services.dialog.speech_in import Recognizer

VOICE = Voice("en-us", "test", "espeak-ng")
HELD = 50000   # the fake's token suppressed when Whisper is held to the robot's words
SAID = "pick up the blue cube and drop it in the right bin"


def say(text: str) -> bytes:
    return spoken(VOICE, text)


def pink_under(wav: bytes, snr: float) -> bytes:
    return speech_noise.mix(wav, "pink", snr, "test")


def test_the_snr_is_estimated_from_the_recording_itself():
    quiet = estimate_snr_db(pcm16k(say(SAID)))
    assert quiet >= 30
    at_20, at_10, at_5 = (estimate_snr_db(pcm16k(pink_under(say(SAID), snr)))
                          for snr in (20, 10, 5))
    assert quiet > at_20 > at_10 > at_5
    assert at_10 < DecoderSettings().noisy_db <= at_20 + 5
    assert estimate_snr_db(b"\0\0" * SAMPLE_RATE) == 99.0


def test_the_front_end_suppresses_steady_noise_and_keeps_the_speech():
    t = np.arange(SAMPLE_RATE * 2) / SAMPLE_RATE
    tone = np.where((t > 0.6) & (t < 1.4), 4000 * np.sin(2 * np.pi * 440 * t), 0.0)
    noise = 400 * speech_noise.pink(len(t), seed=3)
    cleaned = denoise.suppress(tone + noise)
    assert len(cleaned) == len(t)
    pause = (t > 0.1) & (t < 0.5)
    speech = (t > 0.8) & (t < 1.2)
    before = np.sqrt(np.mean(noise[pause] ** 2))
    after = np.sqrt(np.mean(cleaned[pause] ** 2))
    assert 20 * np.log10(before / after) > 10          # the noise in the pause: -10 dB or more
    kept = np.sqrt(np.mean(cleaned[speech] ** 2)) / np.sqrt(np.mean(tone[speech] ** 2))
    assert 0.8 < kept < 1.2                             # the tone: within 2 dB
    short = np.ones(100)
    assert np.array_equal(denoise.suppress(short), short)


class FakeWhisper:
    """Whisper that writes ``texts`` (held to the robot's words or not; ``free`` when it writes
    those freely, with ``free_log_prob``) and scores a text by how far it is from the first of
    them (0 for the same words, 4 lower for each word more or less or changed). ``calls``:
    the recordings it heard (each is transcribed twice, held and free)."""

    def __init__(self, monkeypatch, texts, no_speech=0.0, free=None, free_log_prob=-0.2):
        self.calls = 0
        self.heard: list[bytes] = []
        self.texts, self.no_speech = texts, no_speech
        self.free, self.free_log_prob = free, free_log_prob
        self.scored: list[str] = []
        monkeypatch.setattr(whisper, "available", lambda: True)
        monkeypatch.setattr(whisper, "transcripts", self)
        monkeypatch.setattr(whisper, "scores", self.scores)
        monkeypatch.setattr(whisper, "suppressed", lambda words: [HELD])

    def __call__(self, pcm, suppress=(), **_options):
        self.calls += HELD in suppress
        self.heard.append(pcm)
        if self.free is not None and HELD not in suppress:
            return [whisper.Transcript(self.free, self.free_log_prob)], self.no_speech
        return [whisper.Transcript(t, -0.2 - 0.1 * k) for k, t in enumerate(self.texts)], \
            self.no_speech

    def scores(self, pcm, texts, **_options):
        from services.dialog.answers import normalize
        said = normalize(self.texts[0]).split() if self.texts else []
        self.scored = list(texts)
        return [-4.0 * (len(set(said) ^ set(normalize(t).split()))) for t in texts]


@pytest.fixture(scope="module")
def recognizer() -> Recognizer:
    return Recognizer(vosk_model="", recognizer="pocketsphinx")


def test_a_quiet_instruction_is_heard_by_the_first_pass_alone(recognizer, monkeypatch):
    fake = FakeWhisper(monkeypatch, ["put the red cube in the left bin"])
    hearing = recognizer.recognize(say(SAID))
    assert (hearing.text, hearing.engine, hearing.denoised) == (SAID, "pocketsphinx", False)
    assert fake.calls == 0


def test_in_noise_whisper_hears_what_the_first_pass_is_not_sure_of(recognizer, monkeypatch):
    fake = FakeWhisper(monkeypatch, ["Pick up the blue cube and drop it in the right bin."])
    hearing = recognizer.recognize(pink_under(say(SAID), 5))
    assert fake.calls == 1 and hearing.denoised and hearing.snr_db < 25
    assert hearing.text == SAID and hearing.engine == "whisper"
    assert hearing.nbest[0] == SAID


def test_in_noise_whisper_hears_the_loudest_voice_kept(recognizer, monkeypatch):
    wav = pink_under(say(SAID), 10)
    fake = FakeWhisper(monkeypatch, ["Pick up the blue cube and drop it in the right bin."])
    recognizer.recognize(wav)
    kept = harmonics.loudest_voice_pcm(pcm16k(wav), recognizer.settings.harmonic_floor_db)
    assert fake.heard and all(pcm == kept for pcm in fake.heard)
    assert kept != pcm16k(wav)
    as_it_came = Recognizer(vosk_model="", recognizer="pocketsphinx", settings=dataclasses.replace(
        DecoderSettings.load(), harmonic_floor_db=0.0))
    fake = FakeWhisper(monkeypatch, ["Pick up the blue cube and drop it in the right bin."])
    as_it_came.recognize(wav)
    assert fake.heard and all(pcm == pcm16k(wav) for pcm in fake.heard)


def test_what_whisper_hears_that_is_not_for_the_robot_is_rejected(recognizer, monkeypatch):
    FakeWhisper(monkeypatch, ["What time is it?"])
    hearing = recognizer.recognize(pink_under(say("what time is it"), 10))
    assert hearing.text == "" and hearing.rejected and "whisper" in hearing.reason
    FakeWhisper(monkeypatch, ["Pick up the blue cube."], no_speech=0.9)
    assert recognizer.recognize(pink_under(say(SAID), 10)).text == ""


def test_an_instruction_whisper_rejects_is_said_back_in_pocketsphinx_s_words(recognizer,
                                                                             monkeypatch):
    """Espeak's "can you pick up the top block" through pink noise: pocketsphinx heard it,
    Whisper's held best failed the trigram model's bar. It is asked about, not lost."""
    wav = pink_under(say(SAID), 10)
    FakeWhisper(monkeypatch, ["The the cube cube bin left."])
    hearing = recognizer.recognize(wav)
    assert (hearing.text, hearing.engine) == (SAID, "pocketsphinx"), hearing
    assert hearing.read_back and hearing.needs_agreement and "whisper" in hearing.reason
    # not through people talking (pocketsphinx takes what they say for words), nor when
    # Whisper heard no speech, or other words than the robot's, nor when switched off
    talkers = [Voice(v, "test", "espeak-ng") for v in ("en-us+m3", "en-us+f2", "en-us+klatt2")]
    people = speech_noise.mix(say(SAID), "babble", 25, "said back",
                              lambda k, s: spoken(talkers[k % 3], s))
    FakeWhisper(monkeypatch, ["The the cube cube bin left."])
    assert recognizer.recognize(people).text == ""
    anywhere = Recognizer(vosk_model="", recognizer="pocketsphinx", settings=dataclasses.replace(
        DecoderSettings.load(), steady_spread_db=99.0))
    assert anywhere.recognize(people).text    # pocketsphinx heard it, near enough
    FakeWhisper(monkeypatch, ["The the cube cube bin left."], no_speech=0.9)
    assert recognizer.recognize(wav).text == ""
    FakeWhisper(monkeypatch, ["The the cube cube bin left."], free="What time is it?",
                free_log_prob=-0.01)
    assert recognizer.recognize(wav).text == ""
    off = Recognizer(vosk_model="", recognizer="pocketsphinx", settings=dataclasses.replace(
        DecoderSettings.load(), read_back_pocketsphinx=False))
    FakeWhisper(monkeypatch, ["The the cube cube bin left."])
    assert off.recognize(wav).text == ""


def test_an_answer_in_noise_is_whisper_s_never_the_grammar_s_alone(recognizer, monkeypatch):
    FakeWhisper(monkeypatch, ["No, it won't."])
    hearing = recognizer.recognize(pink_under(say("no it won't"), 10), "answer")
    assert hearing.text == "no it won't" and hearing.engine == "whisper"
    FakeWhisper(monkeypatch, ["Hmm."])
    assert recognizer.recognize(pink_under(say("no it won't"), 10), "answer").text == ""


def test_whisper_hears_an_instruction_through_pink_noise():
    heard = Recognizer(vosk_model="").recognize(pink_under(say(SAID), 10))
    assert heard.text == SAID and heard.engine == "whisper"



def test_whisper_running_on_is_said_once():
    assert whisper.once("Yes. Yes. Yes. Yes.") == "Yes."
    assert whisper.once("No it won't. No it won't. No it") == "No it won't."
    assert whisper.once("put it in the left bin and put it in the right bin") == \
        "put it in the left bin and put it in the right bin"
    assert whisper.once("Pick up the red cube.") == "Pick up the red cube."


def test_a_transcript_that_runs_on_is_cut_where_it_says_its_words_over_again():
    from services.dialog.speech_in import run_on_cut
    twice = "put the green block on the blue block then put the red block on the green block"
    assert run_on_cut(twice + " then put the red block on the green block") == twice
    begun = "pick up the blue cube and put it in the left bin"
    assert run_on_cut(begun + " pick up the blue") == begun
    assert run_on_cut(begun + " " + begun) == begun
    # words said again that are not the same phrase twice, or fewer than four: as they are
    for text in ("put it in the left bin and put it in the right bin",
                 "put all the red cubes in the left bin put all the blue cubes in the right bin",
                 "put the red cube on the red cube", "pick up the red cube"):
        assert run_on_cut(text) is None


def test_whisper_s_run_on_gives_way_to_its_words_said_once_only_when_it_wrote_them():
    from services.dialog.speech_in import _not_run_on
    once = "put the green block on the blue block then put the red block on the green block"
    run_on = once + " then put the red block on the green block"
    other = "put the green block on your block"
    assert _not_run_on([(run_on, -0.48, -0.7), (other, -0.5, -1.2), (once, -0.49, -0.7)]) == \
        [(other, -0.5, -1.2), (once, -0.49, -0.7)]
    # Whisper never wrote it once: the run-on is kept (cut, it would keep a score not its own)
    alone = [(run_on, -0.48, -0.7), (other, -0.5, -1.2)]
    assert _not_run_on(alone) == alone


def test_through_noise_whisper_s_best_that_runs_on_is_not_weighed(recognizer, monkeypatch):
    run_on = SAID + " drop it in the right bin"
    FakeWhisper(monkeypatch, [run_on, "pick up the blue cube and drop it in the left bin", SAID])
    hearing = recognizer.recognize(pink_under(say(SAID), 5))
    assert run_on not in hearing.nbest and SAID in hearing.nbest and hearing.read_back


def test_an_answer_quiet_or_over_people_talking_is_chosen_by_whisper_s_scores(
        recognizer, monkeypatch):
    talkers = [Voice(v, "test", "espeak-ng") for v in ("en-us+m3", "en-us+f2", "en-us+klatt2")]
    fake = FakeWhisper(monkeypatch, ["No."])
    quiet = recognizer.recognize(say("no"), "answer")
    assert (quiet.text, quiet.engine) == ("no", "whisper") and fake.calls == 1
    # the grammar's hypotheses and Whisper's own are scored, and the two plain answers
    assert {"no", "yes"} <= set(fake.scored)
    over = speech_noise.mix(say("no"), "babble", 20, "no", lambda k, s: spoken(talkers[k % 3], s))
    hearing = recognizer.recognize(over, "answer")
    assert fake.calls == 2 and hearing.engine == "whisper" and hearing.text == "no"


def test_an_answer_whisper_is_unsure_of_is_asked_again_never_guessed(recognizer, monkeypatch):
    FakeWhisper(monkeypatch, ["Man in a fleet."])     # "yes" and "no" both 12 below it
    hearing = recognizer.recognize(pink_under(say("definitely"), 10), "answer")
    assert hearing.text == "" and hearing.rejected and "unsure between" in hearing.reason
    FakeWhisper(monkeypatch, ["Yes."], no_speech=0.8)  # a cough: the grammar hears "fine"
    hearing = recognizer.recognize(pink_under(say("no"), 10), "answer")
    assert hearing.text == "" and "no-speech" in hearing.reason


def test_in_quiet_whisper_s_no_speech_doubt_yields_to_two_recognizers_writing_one_answer(
        recognizer, monkeypatch):
    """A short quiet answer Whisper thinks may be no speech (mbrola's "yeah": 0.65) is taken
    when Whisper wrote the very answer the grammar heard; what Whisper writes for a cough
    ("Thank you.") is no answer, and the doubt stands."""
    FakeWhisper(monkeypatch, ["Yes."], no_speech=0.65)
    assert recognizer.recognize(say("yes"), "answer").text == "yes"
    FakeWhisper(monkeypatch, ["Yes."], free=" Thank you.", no_speech=0.65)
    hearing = recognizer.recognize(say("yes"), "answer")
    assert hearing.text == "" and "no-speech" in hearing.reason


def test_an_instruction_said_instead_of_an_answer_in_noise_is_whisper_s():
    said = "pick up the red cube"
    hearing = Recognizer(vosk_model="").recognize(pink_under(say(said), 10), "answer")
    assert hearing.text == said and hearing.engine == "whisper"


def test_an_answer_misheard_as_both_is_weighed_as_an_answer_not_taken_for_an_instruction(
        recognizer, monkeypatch):
    """Whisper writes "Yes, it won't." for "yes it will" through babble: no answer, but no
    instruction said instead either; it is weighed with the other answers (and asked again
    when unsure), never handed to the dialog as an instruction to ground."""
    from services.dialog.answers import classify
    FakeWhisper(monkeypatch, ["Yes, it won't."])
    hearing = recognizer.recognize(pink_under(say("yes it will"), 10), "answer")
    assert hearing.search == "answer" and hearing.engine == "whisper"
    assert hearing.text == "" or classify(hearing.text) != "unclear", hearing
    FakeWhisper(monkeypatch, ["Put it in the left bin."])   # said instead: the dialog's
    hearing = recognizer.recognize(pink_under(say("put it in the left bin"), 10), "answer")
    assert hearing.text == "put it in the left bin"


def test_a_quiet_answer_the_trigram_model_heard_in_part_is_no_instruction(monkeypatch):
    """Quiet, espeak's "no it will not" was "no it will" to the trigram model, three words
    and no answer: it was handed on as an instruction said instead. It is an answer misheard:
    the grammar's hypotheses and Whisper's are weighed, and "no it will not" is taken."""
    from services.dialog.hearing import Decoded
    recognizer = Recognizer(vosk_model="", recognizer="pocketsphinx")
    decode = recognizer.decode

    def heard_in_part(audio, search):
        if search == "instruction":
            return Decoded("no it will", ["no it will"], 0.9)
        return decode(audio, search)

    monkeypatch.setattr(recognizer, "decode", heard_in_part)
    FakeWhisper(monkeypatch, ["No, it will not."])
    hearing = recognizer.recognize(say("no it will not"), "answer")
    assert (hearing.text, hearing.search) == ("no it will not", "answer"), hearing


@pytest.mark.parametrize("said, meaning", [("of course", "yes"), ("no it won't", "no"),
                                           ("definitely not", "no")])
def test_whisper_chooses_the_answer_said_through_pink_noise(said, meaning):
    from services.dialog.answers import classify
    hearing = Recognizer(vosk_model="").recognize(pink_under(say(said), 10), "answer")
    assert classify(hearing.text) == meaning, hearing


def test_the_answer_chosen_is_an_answer_phrase_clearly_yes_or_clearly_no():
    from services.dialog.hearing import choose_answer
    settings = DecoderSettings(answer_margin=0.5, answer_margin_yes=0.5)
    phrases = ["yes", "no", "of course", "of course not", "nah", "definitely"]
    texts = ["of course", "of course not", "yes", "no"]
    assert choose_answer(texts, [-1.0, -4.0, -3.0, -5.0], "of course", phrases,
                         settings) == ("of course", "")
    assert choose_answer(texts, [-4.0, -1.0, -3.0, -5.0], "", phrases,
                         settings)[0] == "of course not"
    # too close to call: asked again
    text, why = choose_answer(texts, [-1.0, -1.2, -3.0, -5.0], "", phrases, settings)
    assert text == "" and "unsure between 'of course' (-1.00) and 'of course not' (-1.20)" in why
    # the grammar heard the other answer: asked again
    assert choose_answer(texts, [-1.0, -4.0, -3.0, -5.0], "nah", phrases, settings)[0] == ""
    # what is no answer phrase counts for neither ("definitely art" reads as yes)
    assert choose_answer(["definitely art", "no"], [-1.0, -6.0], "", phrases,
                         settings) == ("no", "")
    assert choose_answer(["man in a fleet"], [-1.0], "", phrases, settings)[0] == ""
    # a yes must be clearer than a no: noise swallows negations
    wary = DecoderSettings(answer_margin=0.5, answer_margin_yes=2.0)
    text, why = choose_answer(texts, [-1.0, -2.5, -3.0, -5.0], "", phrases, wary)
    assert text == "" and "unsure between 'of course'" in why
    assert choose_answer(texts, [-2.5, -1.0, -3.0, -5.0], "", phrases, wary)[0] == \
        "of course not"
    # Whisper's own transcript must be the same answer as its scores
    assert choose_answer(texts, [-1.0, -4.0, -3.0, -5.0], "", phrases, settings,
                         whisper_best="of course") == ("of course", "")
    for other in ("of course not", "and then the blue one", ""):
        text, why = choose_answer(texts, [-1.0, -4.0, -3.0, -5.0], "", phrases, settings,
                                  whisper_best=other)
        assert text == "" and "its transcript" in why


def test_through_noise_a_yes_whisper_did_not_write_freely_must_win_by_more():
    from services.dialog.hearing import choose_answer
    settings = DecoderSettings(answer_margin=0.5, answer_margin_yes=2.0,
                               answer_margin_yes_unwritten=4.0)
    phrases = ["yes", "yeah", "no", "nah", "i will"]
    texts = ["yeah", "no"]
    # mbrola us1's "nah" through babble: freely "i lone it", held to the robot's words "yeah"
    text, why = choose_answer(texts, [-6.0, -8.8], "", phrases, settings,
                              whisper_best="yeah", whisper_free="i lone it")
    assert text == "" and "unsure between 'yeah'" in why
    # ... and "of yes" is not a "yes" written
    assert choose_answer(texts, [-6.0, -8.8], "", phrases, settings, whisper_best="of yes",
                         whisper_free="of yes")[0] == ""
    # a "yes" written freely needs the usual margin; a wide margin is taken either way
    assert choose_answer(texts, [-6.0, -8.8], "", phrases, settings, whisper_best="yeah",
                         whisper_free="yeah") == ("yeah", "")
    assert choose_answer(texts, [-4.0, -8.8], "", phrases, settings, whisper_best="yeah",
                         whisper_free="i lone it") == ("yeah", "")
    # a "no" is not held to it, nor is an answer in quiet (no free transcript given)
    assert choose_answer(texts, [-8.8, -6.0], "", phrases, settings, whisper_best="no",
                         whisper_free="no one") == ("no", "")
    assert choose_answer(texts, [-6.0, -8.8], "", phrases, settings) == ("yeah", "")


def test_through_noise_a_yes_the_grammar_heard_as_no_must_win_by_more():
    from services.dialog.hearing import choose_answer
    settings = DecoderSettings(answer_margin=0.5, answer_margin_yes=2.0,
                               answer_margin_yes_unwritten=4.0, answer_margin_yes_disputed=3.0)
    phrases = ["yes", "yeah", "no", "nah"]
    texts = ["yeah", "no", "nah"]
    # en-us+m1's "nah" through pink noise at 20 dB: "yeah" freely, by 2.2; the grammar "nah"
    text, why = choose_answer(texts, [-7.3, -9.5, -10.6], "", phrases, settings,
                              whisper_best="yeah", grammar_heard="nah", whisper_free="yeah")
    assert text == "" and "unsure between 'yeah'" in why
    # the grammar hearing a yes, or nothing, leaves the usual margin; a wide one is taken
    for grammar in ("yeah", ""):
        assert choose_answer(texts, [-7.3, -9.5, -10.6], "", phrases, settings,
                             whisper_best="yeah", grammar_heard=grammar,
                             whisper_free="yeah") == ("yeah", ""), grammar
    assert choose_answer(texts, [-6.0, -9.5, -10.6], "", phrases, settings, whisper_best="yeah",
                         grammar_heard="nah", whisper_free="yeah") == ("yeah", "")


def test_the_grammar_stands_in_for_a_transcript_that_is_no_answer_when_the_phrase_fits():
    from services.dialog.hearing import choose_answer
    settings = DecoderSettings(answer_margin=0.5, answer_margin_yes=0.5, answer_grammar_fit=3.0)
    phrases = ["yes", "no", "correct", "definitely not"]
    # espeak's "correct" written "your left", which the grammar heard
    texts = ["your left", "correct", "no"]
    assert choose_answer(texts, [-2.0, -3.0, -8.0], "", phrases, settings,
                         whisper_best="your left", grammar_heard="correct") == ("correct", "")
    # ... not when the grammar heard the other answer, nothing, or the same answer in other
    # words (said "nah", the grammar's "why not" for Whisper's "yeah")
    for grammar in ("no", "", "the blue one", "yes"):
        assert choose_answer(texts, [-2.0, -3.0, -8.0], "", phrases, settings,
                             whisper_best="your left", grammar_heard=grammar)[0] == ""
    # ... nor when the phrase fits the sound far worse than what Whisper wrote: "correct"
    # through babble, written "command" (-3.3), "no" at -10
    texts = ["command", "no", "yes"]
    text, why = choose_answer(texts, [-3.3, -10.0, -11.0], "", phrases, settings,
                              whisper_best="command", grammar_heard="no")
    assert text == "" and "its transcript 'command'" in why
    assert choose_answer(texts, [-9.0, -10.0, -11.0], "", phrases, settings,
                         whisper_best="command", grammar_heard="no") == ("no", "")
    # Whisper's transcript the other answer: the grammar does not overrule it
    assert choose_answer(["definitely not", "yes"], [-1.0, -4.0], "", phrases,
                         settings, whisper_best="yes",
                         grammar_heard="definitely not")[0] == ""


def test_the_noise_s_spread_over_time_tells_a_fan_from_people_talking():
    talkers = [Voice(v, "test", "espeak-ng") for v in ("en-us+m3", "en-us+f2", "en-us+klatt2")]
    steady = DecoderSettings().steady_spread_db
    for snr in (20, 10, 5):
        fan = denoise.noise_spread_db_pcm(pcm16k(pink_under(say("definitely"), snr)))
        people = denoise.noise_spread_db_pcm(pcm16k(speech_noise.mix(
            say("definitely"), "babble", snr, "spread", lambda k, s: spoken(talkers[k % 3], s))))
        assert 1.0 < fan < steady < people, (snr, fan, people)
    assert denoise.noise_spread_db(np.ones(100)) == 0.0


def _fan(samples: int, seed: int) -> np.ndarray:
    """A fan as a microphone hears it: pink noise, mains hum at 50 Hz with its harmonics, and
    the blades' tone at 180 Hz, swelling and fading as they turn."""
    rng = np.random.default_rng(seed)
    t = np.arange(samples) / SAMPLE_RATE
    hum = sum(np.sin(2 * np.pi * 50.0 * k * t + rng.uniform(0, 2 * np.pi)) / k
              for k in range(1, 6))
    blades = np.sin(2 * np.pi * 180.0 * t) * (1 + 0.5 * np.sin(2 * np.pi * 180.0 / 7 * t))
    noise = speech_noise.pink(samples, seed) + 0.7 * hum / np.std(hum) + \
        0.5 * blades / np.std(blades)
    return noise / np.std(noise)


def test_a_fan_that_hums_is_steady_and_a_crowd_talking_is_not():
    """The spread's bar holds beyond the bench's noises: a fan with hum and a blade tone
    spreads as pink noise does, and a room of twelve people talking, whose babble is smoother
    than four's, still spreads more than the bar (a wrong "steady" would let the answers'
    grammar hear the people behind)."""
    talkers = [Voice(v, "test", "espeak-ng") for v in ("en-us+m3", "en-us+f2", "en-us+klatt2")]
    steady = DecoderSettings().steady_spread_db
    speech = np.frombuffer(pcm16k(say("yes it will")), dtype=np.int16).astype(np.float64)
    level = np.std(speech)
    for snr in (20, 5):
        fan = speech + _fan(len(speech), 1) * level / 10 ** (snr / 20)
        crowd = speech + speech_noise.babble(
            len(speech), 2, lambda k, s: spoken(talkers[k % 3], s), talkers=12) * \
            level / 10 ** (snr / 20)
        assert 1.0 < denoise.noise_spread_db(fan) < steady < denoise.noise_spread_db(crowd), snr


def test_through_steady_noise_the_grammar_stands_in_for_an_answer_whisper_leaves_unsure():
    """Espeak's "definitely" through pink noise: Whisper writes "have you not see" and its
    scores lean to "definitely" by less than a "yes" Whisper did not write needs; the answers'
    grammar, through the front end, heard "definitely"."""
    from services.dialog.hearing import choose_answer
    settings = DecoderSettings(answer_margin=0.5, answer_margin_yes=2.0,
                               answer_margin_yes_unwritten=4.0)
    phrases = ["yes", "no", "definitely", "it won't", "it will"]
    texts = ["definitely", "have you not see", "yes", "no"]
    scores = [-7.0, -5.0, -8.0, -9.8]
    heard = dict(whisper_best="have you not see", whisper_free="have you not see",
                 grammar_heard="definitely")
    text, why = choose_answer(texts, scores, "", phrases, settings, **heard)
    assert text == "" and "unsure between" in why
    assert choose_answer(texts, scores, "", phrases, settings, **heard,
                         steady=True) == ("definitely", "")
    # not when Whisper's scores lean its way by less than a "yes" needs at all ...
    assert choose_answer(texts, [-7.0, -5.0, -8.0, -8.5], "", phrases, settings, **heard,
                         steady=True)[0] == ""
    # ... nor when Whisper wrote the other answer, nor when the grammar heard no answer phrase
    assert choose_answer(texts, scores, "", phrases, settings, **{
        **heard, "whisper_free": "it won't"}, steady=True)[0] == ""
    assert choose_answer(texts, scores, "", phrases, settings, **{
        **heard, "grammar_heard": "definitely art"}, steady=True)[0] == ""
    # a "no" by the margin of a "no": mbrola's "it won't", written "it on"
    texts = ["it won't", "it will", "it on", "yes", "no"]
    heard = dict(whisper_best="it on", whisper_free="it on", grammar_heard="it won't")
    scores = [-8.0, -8.9, -4.0, -9.0, -9.5]
    assert choose_answer(texts, scores, "", phrases, settings, **heard)[0] == ""
    assert choose_answer(texts, scores, "", phrases, settings, **heard,
                         steady=True) == ("it won't", "")
    assert choose_answer(texts, [-8.9, -8.6, -4.0, -9.0, -9.5], "", phrases, settings, **heard,
                         steady=True)[0] == ""


def test_the_recognizer_lets_the_grammar_stand_in_through_a_fan_not_through_people_talking(
        recognizer, monkeypatch):
    talkers = [Voice(v, "test", "espeak-ng") for v in ("en-us+m3", "en-us+f2", "en-us+klatt2")]
    FakeWhisper(monkeypatch, ["Have you not see."])
    leaning = {"definitely": -7.0, "yes": -8.0, "no": -9.8}
    monkeypatch.setattr(whisper, "scores", lambda pcm, texts, **_: [
        leaning.get(t, -5.0) for t in texts])
    fan = recognizer.recognize(pink_under(say("definitely"), 10), "answer")
    assert fan.text == "definitely", fan
    people = speech_noise.mix(say("definitely"), "babble", 10, "definitely",
                              lambda k, s: spoken(talkers[k % 3], s))
    hearing = recognizer.recognize(people, "answer")
    assert hearing.text == "" and "unsure between" in hearing.reason


def test_whisper_s_near_alternatives_of_an_instruction_go_to_the_dialog(monkeypatch):
    from dataclasses import replace
    best, near = "put the red cube in the left bin", "put the blue cube in the left bin"
    FakeWhisper(monkeypatch, [best, near, "what time is it"])
    noisy = pink_under(say(best), 5)
    hearing = Recognizer(vosk_model="", recognizer="pocketsphinx").recognize(noisy)
    # the two mean different things: the dialog will ask "Did you say ...?"
    assert hearing.text == best and hearing.nbest[0] == best and near in hearing.nbest
    assert "what time is it" not in hearing.nbest          # word salad to the model
    alone = Recognizer(vosk_model="", recognizer="pocketsphinx",
                       settings=replace(DecoderSettings.load(), whisper_nbest_margin=0.0))
    assert near not in alone.recognize(noisy).nbest


def test_an_instruction_over_people_talking_at_20_db_is_heard_by_whisper_too(recognizer,
                                                                             monkeypatch):
    """Babble at 20 dB is estimated as clean as a quiet espeak voice (its pauses are not
    silent): pocketsphinx alone took the people behind as words; below noisy_answer_db
    Whisper hears it too, and its transcript goes first."""
    talkers = [Voice(v, "test", "espeak-ng") for v in ("en-us+m3", "en-us+f2", "en-us+klatt2")]
    over = speech_noise.mix(say(SAID), "babble", 20, SAID, lambda k, s: spoken(talkers[k % 3], s))
    fake = FakeWhisper(monkeypatch, ["Pick up the blue cube and drop it in the right bin."])
    hearing = recognizer.recognize(over)
    settings = DecoderSettings.load()
    assert settings.noisy_db <= hearing.snr_db < settings.noisy_answer_db
    assert fake.calls == 1 and not hearing.denoised
    assert (hearing.text, hearing.engine) == (SAID, "whisper")


def test_whisper_is_held_to_the_robot_s_words():
    if not whisper.available():
        pytest.skip("Whisper is not installed")
    from services.dialog.whisper import _tokenizer
    suppressed = set(whisper.suppressed(["put", "the", "cube", "in", "right", "bin"]))
    tokenizer = _tokenizer()
    for kept in (" bin", " Put", " the", "."):
        assert not suppressed & set(tokenizer.encode(kept)), kept
    for gone in (" name", " music", " kitchen"):
        assert set(tokenizer.encode(gone)) <= suppressed, gone
    assert tokenizer.eot not in suppressed       # it can still end


def test_what_whisper_heard_freely_much_likelier_than_in_the_robot_s_words_is_rejected(
        recognizer, monkeypatch):
    held = "put the red cube in the left bin"
    noisy = pink_under(say(held), 5)
    FakeWhisper(monkeypatch, [held], free="Play some music, please.", free_log_prob=0.1)
    hearing = recognizer.recognize(noisy)
    assert hearing.text == "" and "other words than the robot's" in hearing.reason
    FakeWhisper(monkeypatch, [held], free="Put the red cube in the loft bin.",
                free_log_prob=-0.15)
    assert recognizer.recognize(noisy).text == held


def test_whisper_s_instruction_in_noise_waits_for_pocketsphinx_to_agree(recognizer,
                                                                          monkeypatch):
    noisy = pink_under(say(SAID), 5)
    FakeWhisper(monkeypatch, ["Pick up the red cube and drop it in the right bin."])
    hearing = recognizer.recognize(noisy)
    assert hearing.engine == "whisper" and hearing.needs_agreement
    # what pocketsphinx heard comes second, for the dialog to ground against Whisper's
    assert hearing.nbest[:2] == ("pick up the red cube and drop it in the right bin", SAID)
    FakeWhisper(monkeypatch, ["Pick up the blue cube and drop it in the right bin."])
    agreed = recognizer.recognize(noisy)   # the two heard the same words
    assert agreed.text == SAID and not agreed.needs_agreement
    assert hearing.read_back and agreed.read_back   # said back all the same: it is noisy
    quiet = recognizer.recognize(say(SAID))
    assert quiet.engine == "pocketsphinx" and not quiet.needs_agreement
    assert not quiet.read_back


def test_whisper_s_longer_transcript_is_not_traded_for_a_shorter_one_the_corpus_says_more(
        monkeypatch):
    """Held to the robot's words, the trigram model only orders Whisper's N best: weighed
    heavily, it likes the corpus's short way of saying a thing better than the words said."""
    from dataclasses import replace
    said = "pick up the blue cube that is on your far left and drop it in the left bin"
    short = "pick up the blue cube and drop it in the left bin"
    noisy = pink_under(say(said), 5)
    FakeWhisper(monkeypatch, [said, short])
    heard = Recognizer(vosk_model="", recognizer="pocketsphinx").recognize(noisy)
    assert heard.text == said and heard.nbest[0] == said
    heavy = Recognizer(vosk_model="", recognizer="pocketsphinx",
                       settings=replace(DecoderSettings.load(), whisper_lm_weight=2.0))
    assert heavy.recognize(noisy).text == short


def test_whisper_s_instruction_has_a_lower_bar_in_the_trigram_model_than_pocketsphinx_s(
        monkeypatch):
    """Held to the robot's words Whisper writes no word salad (what is not for the robot is
    told by its free transcript): a rare way of saying an instruction is not thrown away."""
    from dataclasses import replace
    said = "lift the lowest piece"   # (a rare way to say it: between the two bars)
    noisy = pink_under(say(said), 5)
    FakeWhisper(monkeypatch, [said])
    recognizer = Recognizer(vosk_model="", recognizer="pocketsphinx")
    lm = recognizer.lm_per_word(said)
    settings = recognizer.settings
    assert settings.whisper_min_lm_per_word <= lm < settings.min_lm_per_word
    assert recognizer.recognize(noisy).text == said
    strict = Recognizer(vosk_model="", recognizer="pocketsphinx",
                        settings=replace(settings, whisper_min_lm_per_word=-1.4))
    assert strict.recognize(noisy).text == ""


def test_whisper_s_best_that_stops_where_the_speech_went_on_gives_way_to_a_longer_one():
    from services.dialog.hearing import Transcribed
    from services.dialog.speech_in import _went_on
    short = "put the green cube on the red cube"
    whole = short + " scratch that put it on the blue cube"
    tr = Transcribed([(short, -0.4, -0.5), (whole, -0.6, -0.9), (short + " now", -0.7, -1.0)],
                     [short], 0.01, 0.0)
    # pocketsphinx heard it go on (its first word differing): Whisper's longer one goes first
    went = _went_on(tr, "put a green cube on the red cube scratch that put the on the blue cube")
    assert [t for t, _, _ in went.scored] == [whole, short, short + " now"]
    # pocketsphinx heard no more, or one word more, or something else: as Whisper had it
    for heard in (short, short + " please", "pick up the red cube and put it on the blue cube"):
        assert _went_on(tr, heard) == tr
    # no hypothesis of Whisper's goes on from its best: as it had it
    alone = tr._replace(scored=tr.scored[:1])
    assert _went_on(alone, whole) == alone


def test_a_spoken_correction_is_heard_to_its_end():
    """Espeak's "..., scratch that, put it on the blue cube" in quiet: Whisper's best ended
    after "the red cube" and the robot would have asked about the steps taken back."""
    if not whisper.available():
        pytest.skip("Whisper is not installed")
    said = "put the green cube on the red cube scratch that put it on the blue cube"
    hearing = Recognizer(vosk_model="").recognize(spoken(Voice("en-us+m3", "test", "espeak-ng"),
                                                         said))
    assert hearing.text == said, hearing


def test_a_yes_whisper_made_of_the_people_behind_does_not_stand_in_for_its_transcript():
    """Held to the robot's words, Whisper wrote "yeah" (at -2.10 a token) for mbrola us1's
    "nah" through babble, freely "i lone the guy": a wrong yes accepts an assumption."""
    from services.dialog.hearing import Transcribed
    from services.dialog.speech_answer import YES_HELD_LOG_PROB, answer_written

    def written(text, log_prob, lm=-1.8, free="i lone the guy"):
        score = log_prob + 0.5 * lm
        return answer_written(Transcribed([(text, score, lm)], [free], 0.1, 0.0), 0.5)

    assert written("yeah", -2.10) == "i lone the guy"            # no answer written: asked
    assert written("yeah", -1.30) == "yeah"
    assert written("no", -2.56) == "no"                          # a no refuses, no harm
    assert written("yeah", YES_HELD_LOG_PROB - 1, free="yes") == "yes"   # its free best


def test_pocketsphinx_s_hypothesis_goes_first_when_whisper_itself_finds_it_likelier(monkeypatch):
    # Through pink noise Whisper wrote "drop the red cube ..." for "grab the red cube ...",
    # which pocketsphinx heard; judged the same way, Whisper's scores of the two and the
    # trigram model, pocketsphinx's is the likelier.
    from dataclasses import replace
    said, written = ("grab the red cube and put it in the left bin",
                     "drop the red cube and put it in the left bin")

    class Judging(FakeWhisper):
        def scores(self, pcm, texts, **_options):   # the fit to what was said
            return [-4.0 * len(set(said.split()) ^ set(t.split())) for t in texts]

    Judging(monkeypatch, [written])
    recognizer = Recognizer(vosk_model="", recognizer="pocketsphinx")
    first = recognizer._pocketsphinx
    monkeypatch.setattr(recognizer, "_pocketsphinx", lambda audio, expect: replace(
        first(audio, expect), heard=said))
    hearing = recognizer.recognize(pink_under(say(said), 5))
    assert hearing.text == said and hearing.nbest[:2] == (said, written), hearing
    assert hearing.needs_agreement and hearing.read_back   # still said back first
    # ... and not when Whisper finds its own likelier, nor when pocketsphinx's is word salad
    assert not recognizer._likelier(pink_under(say(said), 5), written, said)
    assert not recognizer._likelier(pink_under(say(said), 5), "bin the left it the grab", said)
