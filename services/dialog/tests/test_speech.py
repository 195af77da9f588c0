"""Speech out (pyttsx3 + espeak-ng to WAV, nothing on stdout) and speech in (pocketsphinx with
the packaged speech model), each checked on real audio."""

from __future__ import annotations

import io
import os
import subprocess
import sys
import textwrap
import wave

import pytest

from services.dialog import speech_in, speech_model
from services.dialog.audio import RecognitionError, pcm16k
from services.dialog.hearing import DecoderSettings
from services.dialog.speech_grammar import jsgf_grammar, parse_lexicon
from services.dialog.speech_in import Recognizer
from services.dialog.speech_out import SpeechError, synthesize


def frames(data: bytes) -> int:
    with wave.open(io.BytesIO(data)) as w:
        assert (w.getnchannels(), w.getsampwidth()) == (1, 2)
        return w.getnframes()


def test_speech_out_is_a_real_wav_and_every_utterance_is_its_own():
    long = synthesize("Will the blue block remain within reach?", voice="en-us")
    short = synthesize("Yes.", voice="en-us")
    again = synthesize("Will the blue block remain within reach?", voice="en-us")
    assert frames(long) > 22050 // 2 and frames(short) > 1000
    assert frames(long) > 2 * frames(short)
    assert abs(frames(again) - frames(long)) < frames(long) // 10  # not the short one's file
    with pytest.raises(SpeechError, match="empty"):
        synthesize("   ")


def test_a_wav_header_gets_the_rate_the_samples_were_made_at():
    from services.dialog.speech_out import with_rate
    out = io.BytesIO()
    with wave.open(out, "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(22050)
        w.writeframes(bytes(range(200)) * 80)
    fixed = with_rate(out.getvalue(), 16000)
    with wave.open(io.BytesIO(fixed)) as w:
        assert w.getframerate() == 16000 and w.getnframes() == 8000
        assert w.readframes(8000) == bytes(range(200)) * 80
    assert with_rate(out.getvalue(), 22050) == out.getvalue()
    assert with_rate(out.getvalue(), None) == out.getvalue()


def _seconds(data: bytes) -> float:
    with wave.open(io.BytesIO(data)) as w:
        return w.getnframes() / w.getframerate()


@pytest.mark.skipif(not __import__("services.dialog.speech_out", fromlist=["x"])
                    .espeak_voice_available("mb-us2"), reason="mbrola us2 is not installed")
def test_an_mbrola_voice_speaks_at_its_own_rate_not_espeaks(tmp_path):
    # pyttsx3 wrote every WAV as 22 050 Hz: mbrola's 16 000 Hz samples played 1.38 times fast
    text = "could you please put the blue cube in the right bin"
    mbrola = synthesize(text, voice="mb-us2")
    with wave.open(io.BytesIO(mbrola)) as w:
        assert w.getframerate() == 16000
    reference = tmp_path / "espeak.wav"
    subprocess.run(["espeak-ng", "-v", "mb-us2", "-w", str(reference), text],
                   capture_output=True, check=True)
    assert _seconds(mbrola) == pytest.approx(_seconds(reference.read_bytes()), rel=0.1)
    # and espeak's own voice after it, on the same engine, at espeak's rate
    with wave.open(io.BytesIO(synthesize(text, voice="en-us"))) as w:
        assert w.getframerate() == 22050


def test_speech_out_prints_nothing_on_stdout():
    # pyttsx3 prints "Audio saved to ..." after every file; the fd-level redirect must eat it.
    program = textwrap.dedent("""
        from services.dialog.speech_out import synthesize
        import sys
        data = synthesize("I can't reach the planner, trying again.", voice="en-us")
        sys.stderr.write(f"bytes={len(data)}\\n")
        synthesize("Done.", voice="en-us")
    """)
    run = subprocess.run([sys.executable, "-c", program], capture_output=True, timeout=60,
                         cwd=os.getcwd())
    assert run.returncode == 0, run.stderr
    assert run.stdout == b""
    assert int(run.stderr.decode().split("bytes=")[1].split()[0]) > 10_000


def test_answers_to_a_which_question_have_their_own_grammar():
    lexicon = parse_lexicon("VB: pick\nDT: the that\nPRP$: your\nJJ: left blue\nNN: cube one\n"
                            "IN: on\nPRP: it you")
    grammar = jsgf_grammar(lexicon, known=lambda w: w != "blue", which=True)
    assert "<pronoun> = it | you;" in jsgf_grammar(lexicon)   # instructions say "it"
    assert "public <utterance> = <answer> | <reference> | <cancel>;" in grammar
    # an adjective may follow the noun: "the one closest to you", "the one nearest you"
    assert "<reference> = <np> [<adj> [( <np> | <person> )]] ( <pp> )*;" in grammar
    assert "never mind" in grammar
    # a thing is referred to, or the listener or the speaker: never an open "it" ("on it"
    # is what a misheard "on your left" became)
    assert "<person> = you | me;" in grammar and "<pp> = <prep> ( <np> | <person> );" in grammar
    assert "<pronoun>" not in grammar
    assert "<instruction>" not in grammar and "<verb>" in grammar  # no clauses to hear
    # not "that"; "my" however rare, as the question says it ("the one on my left")
    assert "<det> = my | the | your;" in grammar
    assert "blue" not in grammar  # what the dictionary lacks is left out


def test_the_corpus_gives_the_words_their_tags_and_leaves_out_rare_words():
    lexicon = speech_model.load_model().which_lexicon   # built from the corpus
    assert "VB" in lexicon["pick"] and "NN" in lexicon["cube"] and "JJ" in lexicon["red"]
    parses = [["(S (VB take) (NP (DT the) (NN %s)))" % noun]
              for noun in ["cube"] * speech_model.MIN_INSTRUCTIONS + ["cbue"]]
    rare = speech_model.tagged_lexicon(parses)
    assert rare["cube"] == ["NN"] and "cbue" not in rare


def test_the_speech_model_knows_the_words_of_calling_it_off():
    vocabulary = speech_model.load_model().arpa.vocabulary
    assert {"never", "mind", "forget", "cancel", "neither"} <= vocabulary


def test_pcm16k_resamples_and_rejects_what_is_not_a_wav():
    audio = pcm16k(synthesize("yes", voice="en-us"))
    assert len(audio) % 2 == 0 and len(audio) > 16000 * 2 * 0.5
    with pytest.raises(RecognitionError, match="not a PCM WAV"):
        pcm16k(b"RIFF garbage")


@pytest.fixture(scope="module")
def recognizer() -> Recognizer:
    return Recognizer(vosk_model="")


def say(text: str, voice: str = "en-us") -> bytes:
    """``text`` spoken by espeak-ng itself, a process each time, as the bench's voices are:
    pyttsx3's engine speaks a process's first text a little slower than the ones after it, so
    what a test heard would depend on which tests ran before it."""
    from services.cli.speech_testset import Voice
    from services.cli.speech_testset import say as spoken
    if voice == "piper":
        return synthesize(text, voice=voice)
    return spoken(Voice(voice, "test", "espeak-ng"), text)


@pytest.mark.parametrize("said", ["yes", "no"])
def test_spoken_answers_are_recognized(recognizer, said):
    assert recognizer.transcribe(say(said), "answer") == said


@pytest.mark.parametrize("said, meaning", [("no it won't", "no"), ("of course", "yes"),
                                           ("definitely not", "no"), ("yes it will", "yes")])
def test_answers_are_heard_with_the_answers_grammar(recognizer, said, meaning):
    from services.dialog.answers import classify
    hearing = recognizer.recognize(say(said, "en-us+f2"), "answer")
    assert classify(hearing.text) == meaning, hearing


def test_an_instruction_said_while_an_answer_is_expected_is_still_heard(recognizer):
    hearing = recognizer.recognize(say("pick up the red cube", "en-us+f2"), "answer")
    assert hearing.text == "pick up the red cube" and hearing.search == "instruction"


def test_a_spoken_instruction_is_recognized(recognizer):
    heard = recognizer.transcribe(say("take the red cube"))
    assert heard.split()[-3:] == ["the", "red", "cube"], heard


def test_a_longer_instruction_is_recognized_word_for_word(recognizer):
    said = "pick up the blue block and put it in the bin on your left"
    assert recognizer.transcribe(say(said, "en-us+f2")) == said


def test_the_nbest_list_is_distinct_hypotheses_best_first(recognizer):
    import dataclasses
    every = Recognizer(vosk_model="", settings=dataclasses.replace(recognizer.settings,
                                                                   nbest_margin=99.0))
    hearing = every.recognize(say("put the red cube in the left bin", "en-us+f2"))
    assert hearing.nbest[0] == hearing.text and len(hearing.nbest) >= 2
    assert len(set(hearing.nbest)) == len(hearing.nbest) <= speech_in.NBEST
    assert all(h and "(" not in h and "<" not in h for h in hearing.nbest)


def test_only_the_hypotheses_close_to_the_best_are_weighed():
    from services.dialog.hearing import Decoded, DecoderSettings, close_hypotheses, decide
    decoded = Decoded("put the red cube in the left bin", ["put the red cube in the left bin",
                      "put the red cube in the right bin", "put the red cube in the lift bin"],
                      1.0, [0.0, 0.01, 0.2])
    settings = DecoderSettings(nbest_margin=0.05, min_lm_per_word=-99.0)
    assert close_hypotheses(decoded, settings) == tuple(decoded.nbest[:2])
    assert decide("instruction", None, decoded, -0.5, settings).nbest == tuple(decoded.nbest[:2])
    assert close_hypotheses(decoded, DecoderSettings(nbest_margin=0.0)) == (decoded.text,)
    # margins unknown (no lattice): all of them
    assert close_hypotheses(Decoded("a b", ["a b", "a c"], 1.0), settings) == ("a b", "a c")


def test_speech_not_for_the_robot_is_rejected(recognizer):
    off = ["go forward ten meters", "how is the weather today", "call my mother tomorrow "
           "morning", "the meeting starts at nine"]
    hearings = [recognizer.recognize(say(text, "en-us+f2")) for text in off]
    rejected = [h for h in hearings if h.rejected and h.text == "" and h.reason]
    assert len(rejected) >= 3, [(h.heard, h.posterior, h.lm_per_word) for h in hearings]
    assert not recognizer.recognize(say("pick up the red cube", "en-us+f2")).rejected


def test_silence_is_nothing_heard(recognizer):
    from common.vad import wav_bytes
    hearing = recognizer.recognize(wav_bytes(b"\0\0" * 16000))
    assert hearing.text == "" and not hearing.nbest


def test_a_bad_expectation_is_refused(recognizer):
    with pytest.raises(RecognitionError, match="expect must be"):
        recognizer.recognize(say("yes"), "question")


def test_the_decoder_is_built_once_and_reused(recognizer):
    recognizer.transcribe(say("yes"), "answer")
    first = recognizer.decoder()
    recognizer.transcribe(say("no"), "answer")
    assert recognizer.decoder() is first


def test_a_missing_speech_model_is_a_clear_error(tmp_path):
    with pytest.raises(RecognitionError, match="specrepair train speech"):
        Recognizer(model_dir=tmp_path, vosk_model="").transcribe(say("yes"))


def test_decoder_settings_are_read_from_the_file_the_bench_writes(tmp_path):
    from services.dialog.hearing import DecoderSettings
    path = tmp_path / "decoder.json"
    DecoderSettings(bestpath=True, pad_s=0.1, min_posterior=0.42).save(path, {"exact": 0.9})
    loaded = DecoderSettings.load(path)
    assert loaded.bestpath and loaded.pad_s == 0.1 and loaded.min_posterior == 0.42
    assert DecoderSettings.load(tmp_path / "absent.json") == DecoderSettings()


def test_voices_resolve_and_a_missing_piper_falls_back_with_one_warning(monkeypatch, caplog):
    from services.dialog import speech_out
    monkeypatch.setattr(speech_out, "piper_available", lambda: False)
    monkeypatch.setattr(speech_out, "_warned", set())
    with caplog.at_level("WARNING"):
        assert speech_out.resolve_voice("piper") == "en-us"
        assert speech_out.resolve_voice("piper") == "en-us"
        assert speech_out.resolve_voice("auto") == "en-us"
    assert len([r for r in caplog.records if "piper" in r.getMessage()]) == 1
    assert speech_out.resolve_voice("en-us+f2") == "en-us+f2"
    with pytest.raises(SpeechError, match="no such voice"):
        speech_out.resolve_voice("../../etc/passwd")


@pytest.mark.skipif(not __import__("services.dialog.speech_out", fromlist=["x"])
                    .piper_available(), reason="Piper (the voice extra) is not installed")
def test_piper_speaks_when_installed(recognizer):
    data = say("pick up the red cube", "piper")
    assert frames(data) > 16000
    assert recognizer.transcribe(data) == "pick up the red cube"


@pytest.mark.parametrize("said", ["the left one", "the one on your right",
                                  "the blue one on the left", "never mind", "yes",
                                  "the one nearest you"])
def test_spoken_answers_to_a_which_question_are_recognized(recognizer, said):
    # the article is what the decoder is least sure of, and the answer means the same without
    def content(text: str) -> list[str]:
        return [w for w in text.split() if w not in ("the", "a", "an")]
    hearing = recognizer.recognize(say(said), "which")
    assert content(hearing.text) == content(said) and hearing.search == "which", hearing


@pytest.mark.skipif(not os.environ.get("VOSK_MODEL"), reason="VOSK_MODEL names no Vosk model")
def test_vosk_when_a_model_is_given():
    heard = Recognizer().transcribe(synthesize("yes", voice="en-us"))
    assert heard == "yes"


def test_an_unknown_recognizer_is_refused():
    with pytest.raises(RecognitionError, match="no recognizer 'kaldi'"):
        Recognizer(recognizer="kaldi")


def test_whisper_words_are_matched_to_the_vocabulary():
    from services.dialog.speech_in import match_vocabulary
    vocabulary = {"pick", "up", "the", "red", "cube", "bin", "left", "container"}
    assert match_vocabulary("pick up the rad cube".split(), vocabulary) == \
        "pick up the red cube".split()
    assert match_vocabulary(["contaner", "zebra"], vocabulary) == ["container", "zebra"]
    # whisper writes "leftmost" as two words; "pick up" stays two
    vocabulary |= {"leftmost", "pickup", "put", "in"}
    assert match_vocabulary("put the left most cube in the bin".split(), vocabulary) == \
        "put the leftmost cube in the bin".split()
    assert match_vocabulary("pick up the cube".split(), vocabulary) == "pick up the cube".split()


def test_a_word_heard_right_but_written_as_its_homophone_is_read_as_the_model_s():
    from services.dialog.speech_in import homophones
    assert homophones("for F AO R\nfor(2) F ER\nfour F AO R\nred R EH D\n") == \
        {"for": ("for", "four"), "four": ("four", "for")}
    recognizer = Recognizer(vosk_model="")
    for written, meant in [("put the for red cubes in the left bin",
                            "put the four red cubes in the left bin"),
                           ("pick up the red cube for me", "pick up the red cube for me"),
                           ("put it to the left", "put it to the left"),
                           ("no it won't", "no it won't")]:
        assert " ".join(recognizer.homophones_chosen(written.split())) == meant


def test_whisper_alone_hears_an_instruction_and_rejects_speech_not_for_the_robot():
    whisper = Recognizer(recognizer="whisper")
    assert whisper.transcribe(say("pick up the blue cube and drop it in the right bin")) == \
        "pick up the blue cube and drop it in the right bin"
    assert whisper.recognize(say("go forward ten meters")).text == ""


@pytest.mark.parametrize("cmn", ["batch", "live"])
def test_the_chosen_cmn_is_the_decoders_and_nothing_heard_before_changes_what_is_heard(cmn):
    from dataclasses import replace

    import numpy as np
    recognizer = Recognizer(settings=replace(DecoderSettings.load(), cmn=cmn),
                            vosk_model="")
    # the acoustic model's own feat.params says batch: the setting must win over it
    assert recognizer.decoder().config["cmn"] == cmn
    said = pcm16k(say("put the red cube in the left bin", "en-us+m3"))
    first = recognizer.decode(said, "instruction")
    # another voice, four times as loud (another speaker, nearer the microphone)
    loud = np.frombuffer(pcm16k(say("pick up the blue cube", "en-us+f2")), np.int16)
    recognizer.decode((loud.astype(np.int32) * 4).clip(-32768, 32767).astype(np.int16)
                      .tobytes(), "instruction")
    assert recognizer.decode(said, "instruction") == first     # the scores too


def test_an_unknown_cmn_is_a_clear_error(tmp_path):
    with pytest.raises(RecognitionError, match="cmn must be one of batch, live, none"):
        speech_model.feature_params(tmp_path, cmn="weekly")


@pytest.mark.parametrize("voice,text", [("en-us+m3", "put the red cube in the left bin"),
                                        ("en-us+f2", "yes")])
def test_one_pass_tells_what_four_passes_of_live_cmn_would(voice, text):
    from dataclasses import replace
    recognizer = Recognizer(settings=replace(DecoderSettings.load(), cmn="live"),
                            vosk_model="")
    decoder = recognizer.decoder()
    start = speech_in.cmn_values(recognizer.cmn_start)
    audio = pcm16k(say(text, voice))
    decoder.set_cmn(recognizer.cmn_start)
    estimates = []
    for _ in range(4):
        decoder.start_utt()
        decoder.process_raw(audio, no_search=True, full_utt=True)
        decoder.end_utt()
        estimates.append(speech_in.cmn_values(decoder.get_cmn(False)))
    computed = speech_in.cmn_after_passes(start, estimates[0], speech_in.counted_frames(audio), 4)
    moved = max(abs(a - b) for a, b in zip(estimates[3], start))
    error = max(abs(a - b) for a, b in zip(estimates[3], computed))
    assert moved > 0.5 and error < 0.05 * moved


def test_the_cmn_pass_moves_the_estimate_as_a_searched_pass_would_and_scores_one_frame():
    from dataclasses import replace
    recognizer = Recognizer(settings=replace(DecoderSettings.load(), cmn="live"),
                            vosk_model="")
    decoder = recognizer.decoder()
    start = speech_in.cmn_values(recognizer.cmn_start)
    audio = pcm16k(say("put the red cube in the left bin", "en-us+m3"))
    decoder.set_cmn(recognizer.cmn_start)
    decoder.start_utt()                       # a pass that also searches the utterance
    decoder.process_raw(audio, no_search=True, full_utt=True)
    decoder.end_utt()
    searched = speech_in.cmn_values(decoder.get_cmn(False))
    assert decoder.n_frames() > 100
    decoder.set_cmn(recognizer.cmn_start)
    recognizer.cmn_pass(audio)
    assert decoder.n_frames() <= 2            # (it had scored every frame: a quarter of a decode)
    moved = max(abs(a - b) for a, b in zip(searched, start))
    error = max(abs(a - b) for a, b in zip(speech_in.cmn_values(decoder.get_cmn(False)),
                                           searched))
    assert moved > 0.5 and error < 0.01 * moved


def test_digital_silence_is_not_counted_by_live_cmn():
    tone = bytes(range(256)) * 25                     # 0.2 s of sound
    assert speech_in.counted_frames(b"\0" * 32000) == 0
    alone = speech_in.counted_frames(tone)
    assert speech_in.counted_frames(b"\0" * 32000 + tone + b"\0" * 32000) - alone <= 4


def test_the_grammars_hear_the_same_whether_instructions_take_the_best_path_or_not():
    from dataclasses import replace
    heard = {}
    for bestpath in (True, False):
        recognizer = Recognizer(vosk_model="", settings=replace(
            DecoderSettings.load(), bestpath=bestpath))
        heard[bestpath] = [recognizer.decode(pcm16k(say(text, voice)), search).text
                           for text, voice, search in [("the middle one", "en-us+m3", "which"),
                                                       ("neither of them", "en-us", "which"),
                                                       ("no it won't", "en-us+m3", "answer")]]
    # (the best path over a grammar's lattice had cut "the middle one" short)
    assert heard[True] == heard[False] and heard[True][0] == "the middle one"
