"""The speech model: Kneser–Ney n-grams in ARPA, pronunciations for every word, and what the
packaged model hears (tests/test_speech_data.py checks that it is current with the corpus)."""

from __future__ import annotations

import pytest

from services.dialog import speech_lm, speech_model
from services.dialog.speech_lm import (ArpaModel, arpa_text, build, class_model, kneser_ney,
                                        kneser_ney_arpa, mixture, pronounce, words_of)

SENTENCES = [s.split() for s in ("pick up the red cube", "pick up the blue cube",
                                 "put it in the left bin", "pick the red one up", "yes",
                                 "no it won't")]


def _distributions_sum_to_one(model: ArpaModel, contexts) -> None:
    vocabulary = sorted(model.vocabulary - {"<s>"})
    for context in contexts:
        total = sum(10 ** model.score(context + (w,)) for w in vocabulary)
        assert total == pytest.approx(1.0, abs=1e-4), context


def test_every_context_is_a_probability_distribution():
    _distributions_sum_to_one(ArpaModel(kneser_ney_arpa(SENTENCES)),
                              [(), ("<s>",), ("pick",), ("<s>", "pick"), ("pick", "up"),
                               ("the", "red"), ("cube", "bin")])


def test_seen_word_sequences_are_likelier_than_scrambled_ones():
    model = ArpaModel(kneser_ney_arpa(SENTENCES))
    assert model.log10("pick up the red cube".split()) > model.log10("cube red the up pick".split())
    assert model.log10("pick up the red one".split()) > model.log10("one the pick red up".split())


def test_a_word_the_model_lacks_lowers_the_score_and_does_not_void_it():
    model = ArpaModel(kneser_ney_arpa(SENTENCES))
    with pytest.raises(KeyError, match="gently"):
        model.log10("pick up the red cube gently".split())
    unknown = model.rarest - 1.0
    known = model.log10("pick up the red cube".split())
    one = model.log10("pick up the red cube gently".split(), unknown=unknown)
    # the word costs its penalty, and "</s>" after it is scored without "cube" before it
    assert one == pytest.approx(known - model.score(("red", "cube", "</s>")) + unknown
                                + model.score(("</s>",)))
    off_domain = model.log10("go forward ten meters".split(), unknown=unknown)
    assert one / 7 > -1.4 > off_domain / 5 and one < known


def test_the_recognizer_scores_whisper_words_the_model_lacks():
    from services.dialog.speech_in import Recognizer
    recognizer = Recognizer(vosk_model="")
    said = recognizer.lm_per_word("pick up the red cube gently and put it in the left bin")
    assert recognizer.settings.min_lm_per_word < said < recognizer.lm_per_word(
        "pick up the red cube and put it in the left bin")
    assert recognizer.lm_per_word("go forward ten meters") < recognizer.settings.min_lm_per_word


def test_arpa_header_and_counts():
    arpa = kneser_ney_arpa(SENTENCES, header=["made by a test"])
    assert arpa.startswith("# made by a test\n")
    sections = {int(line.split()[1].split("=")[0]): int(line.split("=")[1])
                for line in arpa.splitlines() if line.startswith("ngram ")}
    assert sections[1] == len({w for s in SENTENCES for w in s}) + 2  # <s> and </s>
    for n, size in sections.items():
        body = arpa.split(f"\\{n}-grams:\n")[1].split("\n\n")[0]
        assert len(body.splitlines()) == size


def test_words_the_dictionary_lacks_are_pronounced_never_dropped():
    cmudict = {"left": ["L EH F T"], "most": ["M OW S T"], "don't": ["D OW N T"],
               "cube": ["K Y UW B"]}
    assert pronounce("cube", cmudict).source == "cmudict"
    assert pronounce("leftmost", cmudict).phones == ("L EH F T M OW S T",)
    assert pronounce("dont", cmudict).source == "contraction don't"
    spelled = pronounce("plz", cmudict)
    assert spelled.source == "spelled" and spelled.phones == ("P IY EH L Z IY",)
    # a prefix before a dictionary word: "unstack" was spelled out letter by letter
    cmudict["stack"] = ["S T AE K"]
    assert pronounce("unstack", cmudict).phones == ("AH N S T AE K",)
    assert pronounce("restack", cmudict).phones == ("R IY S T AE K",)


def test_typos_are_corrected_and_contractions_restored_in_the_build():
    cmudict = "\n".join(["pick P IH K", "up AH P", "the DH AH", "blue B L UW", "cube K Y UW B",
                         "i AY", "don't D OW N T", "know N OW", "plz P L IY Z"])
    model = build(["pick up the blue cube", "pick up the blue cube", "pick up teh blu cube"],
                  ["i dont know"], cmudict)
    assert model.manifest["corrected"] == {"blu": "blue", "teh": "the"}
    vocabulary = set(model.manifest["vocabulary"])
    assert {"don't", "blue", "the"} <= vocabulary and not {"dont", "blu", "teh"} & vocabulary
    dictionary_words = {line.split()[0].split("(")[0] for line in model.dictionary.splitlines()}
    assert dictionary_words == vocabulary  # every word has a pronunciation, and only those


def test_words_of_reads_text_as_spoken():
    assert words_of("Pick up 2 cubes, then STOP!") == ["pick", "up", "two", "cubes", "then",
                                                       "stop"]
    assert words_of("It won’t.") == ["it", "won't"]
    assert words_of("Move the 2nd red cube and the 3rd") == ["move", "the", "second", "red",
                                                             "cube", "and", "the", "third"]


def test_a_word_with_digits_is_never_taken_for_a_typo():
    cmudict = "\n".join(["and AH N D", "the DH AH", "cube K Y UW B", "two T UW"])
    model = build(["the cube and the cube", "the cube and", "the b2 cube"], [], cmudict)
    assert model.manifest["corrected"] == {} and "b2" in model.manifest["vocabulary"]


CLASSES = {"COLOR": ("red", "blue", "green"), "DET": ("the", "a")}


def test_the_class_model_and_the_mixture_are_probability_distributions():
    classes = class_model(SENTENCES, CLASSES)
    mixed = mixture([kneser_ney(SENTENCES), classes], [0.7, 0.3])
    contexts = [(), ("<s>",), ("pick",), ("<s>", "pick"), ("up", "the"), ("the", "blue"),
                ("cube", "bin")]
    for model in (classes, mixed):
        arpa = ArpaModel(arpa_text(model))
        assert arpa.vocabulary == ArpaModel(kneser_ney_arpa(SENTENCES)).vocabulary
        _distributions_sum_to_one(arpa, contexts)


def test_a_mixture_of_a_model_with_itself_is_that_model():
    model = kneser_ney(SENTENCES)
    mixed = mixture([model, model], [0.6, 0.4])
    for n in (1, 2, 3):
        for gram, p in model.probability[n].items():
            assert mixed.probability[n][gram] == pytest.approx(p)


def test_what_was_said_with_one_color_or_determiner_is_likely_with_the_others():
    words = ArpaModel(kneser_ney_arpa(SENTENCES))
    mixed = ArpaModel(arpa_text(mixture([kneser_ney(SENTENCES),
                                         class_model(SENTENCES, CLASSES, exponent=0)],
                                        [0.7, 0.3])))
    assert mixed.vocabulary == words.vocabulary     # a class takes only the words said
    said_a = "pick up a blue cube".split()          # "a": never after "up", always "the"
    more = [s.split() for s in ("put a cube in the bin", "pick up the red cube")]
    words = ArpaModel(kneser_ney_arpa(SENTENCES + more))
    mixed = ArpaModel(arpa_text(mixture([kneser_ney(SENTENCES + more),
                                         class_model(SENTENCES + more, CLASSES, exponent=0)],
                                        [0.7, 0.3])))
    gain = mixed.log10(said_a) - words.log10(said_a)
    assert gain > 0.5                               # more than three times likelier
    said = "pick up the red cube".split()
    assert mixed.log10(said) > mixed.log10(said_a) > mixed.log10("cube the up pick a".split())


def test_the_packaged_model_hears_a_as_readily_as_the_after_a_verb():
    model = ArpaModel((speech_model.MODEL_DIR / speech_model.LM_NAME).read_text())
    p_a = 10 ** model.score(("<s>", "put", "a"))
    p_the = 10 ** model.score(("<s>", "put", "the"))
    assert p_the > p_a > p_the / 10


def test_each_way_of_asking_goes_before_instructions_that_had_none():
    instructions = [s.split() for s in ("put the red cube in the left bin", "please stack it",
                                        "could you pick up the blue cube", "drop it")]
    framed = speech_lm.with_frames(instructions, [["please"], ["could", "you"]], uses=2)
    assert len(framed) == 4
    assert [f[:1] for f in framed].count(["please"]) == 2
    for sentence in framed:
        rest = sentence[1:] if sentence[0] == "please" else sentence[2:]
        assert rest in (instructions[0], instructions[3])


def test_a_way_of_asking_no_scene_used_is_in_the_packaged_model():
    model = ArpaModel((speech_model.MODEL_DIR / speech_model.LM_NAME).read_text())
    said = "would you be so kind as to put the blue cube in the left bin".split()
    scrambled = "so would kind as you be to put the blue cube in the left bin".split()
    assert model.log10(said) > model.log10(scrambled) + 3


def test_a_closed_class_brings_the_words_no_sentence_said():
    sentences = SENTENCES + [s.split() for s in ("put the two red cubes in the left bin",
                                                 "put the three blue cubes in the bin")]
    classes = {"NUMBER": ("two", "three", "four", "five"), "COLOR": ("red", "blue", "green")}
    model = class_model(sentences, classes, closed=["NUMBER"])
    arpa = ArpaModel(arpa_text(mixture([kneser_ney(sentences), model], [0.7, 0.3])))
    assert {"four", "five"} <= arpa.vocabulary      # closed: all its words
    assert "green" not in arpa.vocabulary           # open: only the words said
    _distributions_sum_to_one(arpa, [(), ("<s>", "put"), ("put", "the"), ("the", "four")])
    said = "put the four red cubes in the left bin".split()
    assert arpa.log10(said) > arpa.log10("put the four red cubes in the left four".split()) + 2
    # seen words keep more of the class than the ones never said
    assert arpa.score(("put", "the", "two")) > arpa.score(("put", "the", "four"))
    # a closed class no sentence draws on stays out
    plain = class_model(SENTENCES, classes, closed=["NUMBER"])
    assert "four" not in ArpaModel(arpa_text(plain)).vocabulary


def test_the_packaged_model_knows_every_count_and_ordinal_the_grounder_reads():
    vocabulary = ArpaModel((speech_model.MODEL_DIR / speech_model.LM_NAME).read_text()).vocabulary
    for name in speech_lm.CLOSED_CLASSES:
        assert set(speech_lm.SLOT_CLASSES[name]) <= vocabulary, name
