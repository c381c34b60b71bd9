"""Forced alignment with pocketsphinx, checked against Festival's own phone times."""

import shutil

import numpy as np
import pytest

from talkinghead import alignment as AL
from talkinghead import phonetic
from talkinghead.errors import InputError

needs_festival = pytest.mark.skipif(shutil.which("festival") is None, reason="needs festival")

SENTENCES = [
    "She had your dark suit in greasy wash water all year.",
    "Will you tell me why?",
]


@pytest.fixture(scope="module")
def festival_speech():
    return [AL.festival_utterance(s) + (s,) for s in SENTENCES]


@needs_festival
def test_festival_utterance_gives_contiguous_true_labels(festival_speech):
    signal, sr, phones, words = festival_speech[0][:4]
    assert sr == 16000 and signal.ndim == 1
    assert phones[0][2] == "pau" and phones[-1][2] == "pau"
    assert all(a[1] == b[0] for a, b in zip(phones[:-1], phones[1:], strict=True))
    assert phones[-1][1] == pytest.approx(signal.size / sr, abs=0.05)
    assert [w for *_, w in words][:3] == ["She", "had", "your"]


@needs_festival
def test_alignment_matches_festival_boundaries(festival_speech):
    all_errors = []
    for signal, sr, phones, words, text in festival_speech:
        labels = AL.align(signal, sr, text)
        # contiguous, covering the signal, CMU phones
        assert labels[0][0] == 0.0 and labels[-1][1] == pytest.approx(signal.size / sr)
        assert all(
            a[1] == pytest.approx(b[0]) for a, b in zip(labels[:-1], labels[1:], strict=True)
        )
        assert labels[0][2] == "sil" and labels[-1][2] == "sil"
        # the aligned words end where Festival's words end
        aligned_words = AL.align_words(signal, sr, text)
        assert [w for *_, w in aligned_words] == AL.transcript_words(text)
        word_ends = np.array([e for _, e, _ in words])
        np.testing.assert_allclose([e for _, e, _ in aligned_words], word_ends, atol=0.06)
        errors = AL.boundary_errors(phones, labels)
        assert len(errors) >= 0.8 * (len(phones) - 1)  # most boundaries are scored
        all_errors.append(errors)
    report = AL.alignment_report(np.concatenate(all_errors))
    # measured on 12 Festival sentences: median 9 ms, p95 34 ms
    assert report["median_ms"] < 20
    assert report["p95_ms"] < 60


@needs_festival
def test_alignment_at_44k_and_failures(festival_speech):
    from talkinghead.audio import resample

    signal, sr, phones, _, text = festival_speech[1]
    labels = AL.align(resample(signal, sr, 44100), 44100, text)
    assert AL.alignment_report(AL.boundary_errors(phones, labels))["median_ms"] < 25
    with pytest.raises(AL.AlignmentError, match="xyzzyq"):
        AL.align(signal, sr, "will you xyzzyq")
    with pytest.raises(AL.AlignmentError):
        AL.align(np.zeros(1600, np.float32), 16000, "she had your dark suit in greasy wash water")
    # the decoder is usable after a failure
    assert AL.align(signal, sr, text)[1][2] != "sil"


def test_boundary_errors_by_hand():
    true = [
        (0.0, 0.2, "pau"),
        (0.2, 0.3, "dh"),
        (0.3, 0.35, "ax"),
        (0.35, 0.5, "k"),
        (0.5, 0.8, "pau"),
    ]
    shifted = [
        (0.0, 0.21, "SIL"),
        (0.21, 0.29, "DH"),
        (0.29, 0.37, "AH"),
        (0.37, 0.5, "K"),
        (0.5, 0.8, "SIL"),
    ]
    np.testing.assert_allclose(AL.boundary_errors(true, shifted), [0.01, 0.01, 0.02, 0.0])
    # an extra aligned phone: boundaries next to it are not scored by "matched"
    extra = shifted[:3] + [(0.37, 0.4, "T"), (0.4, 0.5, "K"), (0.5, 0.8, "SIL")]
    np.testing.assert_allclose(AL.boundary_errors(true, extra), [0.01, 0.01, 0.0])
    near = AL.boundary_errors(true, extra, method="nearest")
    np.testing.assert_allclose(near, [0.01, 0.01, 0.02, 0.0])
    rep = AL.alignment_report(np.array([0.01, 0.02, 0.03]))
    assert rep == {"median_ms": pytest.approx(20), "p95_ms": pytest.approx(29), "n": 3}
    assert AL.alignment_report(np.zeros(0))["n"] == 0
    with pytest.raises(InputError):
        AL.boundary_errors(true, shifted, method="dtw")


def test_read_transcripts(tmp_path):
    good = tmp_path / "t.tsv"
    good.write_text('clip\ttext\na1\tShe had "your" dark suit.\nn2\tWill you tell me why?\n\n')
    assert AL.read_transcripts(good) == {
        "a1": 'She had "your" dark suit.',
        "n2": "Will you tell me why?",
    }
    swapped = tmp_path / "s.tsv"
    swapped.write_text("text\tspeaker\tclip\nhello there\tDC\tsu3\n")
    assert AL.read_transcripts(swapped) == {"su3": "hello there"}


@pytest.mark.parametrize(
    "name, text, message",
    [
        ("nocol.tsv", "clip\tsentence\na1\thi\n", "text"),
        ("dup.tsv", "clip\ttext\na1\thi\na1\tho\n", "dup.tsv:3.*twice"),
        ("short.tsv", "clip\ttext\na1\n", "short.tsv:2"),
        ("none.tsv", None, "none.tsv"),
    ],
    ids=["no text column", "a clip twice", "a row without its text", "no such file"],
)
def test_read_transcripts_names_a_bad_file(tmp_path, name, text, message):
    if text is not None:
        (tmp_path / name).write_text(text)
    with pytest.raises(InputError, match=message):
        AL.read_transcripts(tmp_path / name)


def test_transcript_words_and_phone_mapping():
    assert AL.transcript_words("Don't ask me -- well-known, OK?") == [
        "don't",
        "ask",
        "me",
        "well",
        "known",
        "ok",
    ]
    assert [AL.common_phone(p) for p in ("pau", "AX", "axr", "AH0", "SIL", "dx")] == [
        "sil",
        "ah",
        "er",
        "ah",
        "sil",
        "t",
    ]


def test_aligned_phones_renamed_into_the_corpus_phone_set():

    labels = [(0.0, 0.1, "sil"), (0.1, 0.2, "ah"), (0.2, 0.3, "zz"), (0.3, 0.5, "t")]
    phones = ["ax", "pau", "t"]
    mapped, unmapped = AL.to_phone_set(labels, phones, "pau")
    assert [p for _, _, p in mapped] == ["pau", "ax", "pau", "t"] and unmapped == ["zz"]
    with pytest.raises(InputError, match="fallback"):
        AL.to_phone_set(labels, phones, "sil")
    x, _ = phonetic.realistic_phonetic_inputs(
        labels, np.array([0.05, 0.15, 0.4]), phones, "h", "pau"
    )
    assert x.shape == (3, 3 * 3 + 3 + 7)
    assert x[:, 3 * 3 + 3 + 3].tolist() == [1, 1, 1]  # "h" is the fourth emotion code
    assert x[1, 3 + phones.index("ax")] == 1  # current phone of the second frame
    times = {"h1": np.array([0.05, 0.15, 0.4]), "a2": np.array([0.05])}
    inputs, rows = phonetic.realistic_test_inputs(
        {"h1": labels, "a2": []}, times, phones, {"h1": "h", "a2": "n"}, "pau"
    )
    np.testing.assert_array_equal(inputs["h1"], x)
    assert list(inputs) == ["h1"]  # a clip the aligner gave no labels is left out, and says so
    assert rows == [
        {"clip": "h1", "emotion": "h", "predicted_emotion": "h", "n_phones": 4}
        | {"unmatched_phones": "zz", "included": True},
        {"clip": "a2", "emotion": "a", "predicted_emotion": "n", "n_phones": 0}
        | {"unmatched_phones": "", "included": False},
    ]


@needs_festival
def test_alignment_check_scores_clips_and_names_failures(festival_speech):
    signal, sr, phones, _, text = festival_speech[1]
    items = [("a1", signal, sr, text, phones), ("a2", signal, sr, "Zzxq qqzx.", phones)]
    summary, failed = AL.check_alignment(iter(items))
    assert summary["clips"] == 1 and summary["failed"] == 1 and summary["target_median_ms"] == 20
    expected = AL.alignment_report(AL.boundary_errors(phones, AL.align(signal, sr, text)))
    assert summary["n"] == expected["n"] > 0 and summary["median_ms"] == expected["median_ms"]
    assert failed[0][0] == "a2" and "CMU dictionary" in failed[0][1]
    empty, none_failed = AL.check_alignment(iter([]))
    assert empty["n"] == 0 and np.isnan(empty["median_ms"]) and none_failed == []


@needs_festival
def test_align_clip_aligns_or_says_why_not(festival_speech):
    signal, sr, _, _, text = festival_speech[1]
    calls = []

    def load():
        calls.append(1)
        return signal, sr

    assert AL.align_clip("a1", None, load) == (
        [],
        "no transcripts file configured (corpus.transcripts)",
    )
    assert AL.align_clip("a1", {"a2": text}, load) == ([], "no transcript for this clip")
    assert calls == []  # the audio is read only for a clip with a transcript
    labels, reason = AL.align_clip("a1", {"a1": text}, load)
    assert reason == "" and labels == AL.align(signal, sr, text)
    labels, reason = AL.align_clip("a1", {"a1": "Zzxq qqzx."}, load)
    assert labels == [] and reason.startswith("alignment failed: ") and "CMU" in reason
