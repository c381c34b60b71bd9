"""Voice transfer: other Festival voices speaking the corpus's prosody, and the scores."""

from __future__ import annotations

import numpy as np
import pytest

from talkinghead import augment, objective
from talkinghead.audio import load_audio
from talkinghead.errors import InputError
from talkinghead.simulated import clip_paths, generate_clip, plan_clip, speech
from talkinghead.voice_transfer import (
    TRAINING_VOICE,
    VOICES,
    Voice,
    level_to,
    speak,
    transfer_scores,
    voice_missing,
)

TEXT = "Bob paints yellow boats."
SHORT = dict(lead_silence_s=0.15, trail_silence_s=0.15)
FPS, SR = 60.0, 44100


def _needs(voice: str) -> None:
    why = voice_missing(voice)
    if why is not None:
        pytest.skip(why)


def test_level_to_matches_active_power_and_leaves_silence():
    rng = np.random.default_rng(0)
    wave = (0.3 * rng.standard_normal(16000)).astype(np.float32)
    ref = (0.02 * rng.standard_normal(16000)).astype(np.float32)
    out = level_to(wave, ref, 16000)
    assert augment.active_power(out, 16000) == pytest.approx(augment.active_power(ref, 16000))
    silent = np.zeros(16000, np.float32)
    assert np.array_equal(level_to(silent, ref, 16000), silent)


def test_unknown_voice_is_an_input_error():
    with pytest.raises(InputError, match="unknown"):
        voice_missing("nobody")


def test_a_missing_voice_names_its_package(monkeypatch):
    monkeypatch.setitem(VOICES, "ghost", Voice("voice_ghost_x", "festvox-ghost", "diphone", ""))
    assert voice_missing("ghost") == (
        "voice ghost (voice_ghost_x) missing: apt-get install festvox-ghost"
    )
    assert voice_missing(TRAINING_VOICE) is None


def test_an_unknown_festival_voice_is_named():
    with pytest.raises(InputError, match="voice_ghost_x is missing"):
        speech.festival_phones("hello", voice="voice_ghost_x")


def _face(opening: np.ndarray) -> np.ndarray:
    """(F, 68, 2) landmarks: a fixed face whose inner lips open by ``opening`` px."""
    base = np.zeros((68, 2))
    base[:, 0] = np.linspace(0, 100, 68)
    base[36], base[45] = (20.0, 40.0), (80.0, 40.0)
    marks = np.repeat(base[None], opening.size, axis=0)
    marks[:, [65, 66, 67], 1] += opening[:, None]
    return marks


def test_transfer_scores_find_the_lag_correlation_and_emotions():
    rng = np.random.default_rng(1)
    n, lag = 240, 3  # the mouth opens 3 frames (50 ms) after the loudness
    clips = {"a1": "a", "a2": "a", "n1": "n", "n2": "n"}
    loud, marks, codes = {}, {}, {}
    for k, (clip, emo) in enumerate(clips.items()):
        smooth = np.convolve(rng.standard_normal(n + 40), np.ones(9) / 9, mode="same")[20:-20]
        loud[clip] = smooth
        marks[clip] = _face(np.roll(smooth, lag) - smooth.min())
        level = 3.0 if emo == "a" else -3.0
        codes[clip] = rng.normal(level, 1.0, (n, 4)) + 0.01 * k
    train_feats = np.stack([objective.clip_features(rng.normal(lv, 1.0, (n, 4)))
                            for lv in (3.0, -3.0) * 5])  # fmt: skip
    clf = objective.fit_emotion_classifier(train_feats, ["a", "n"] * 5)
    score = transfer_scores(codes, marks, loud, clips, clf, fps=FPS)
    assert score["n_clips"] == 4
    assert score["emotion_accuracy"] == 1.0
    assert score["emotion_posterior"] > 0.9
    assert score["recognised"] == "a1,a2,n1,n2"
    assert score["lag_ms"] == pytest.approx(1000 * lag / FPS)
    assert 0.0 < score["mouth_loudness_corr"] < 0.9  # at lag 0 the shifted mouth is off
    wrong = {c: ("n" if e == "a" else "a") for c, e in clips.items()}
    flipped = transfer_scores(codes, marks, loud, wrong, clf, fps=FPS)
    assert flipped["emotion_accuracy"] == 0.0
    assert flipped["emotion_posterior"] == pytest.approx(1 - score["emotion_posterior"])


def test_training_voice_is_the_generators_sound(tmp_path):
    plan = plan_clip(TEXT, "anger", seed=3, **SHORT)
    generate_clip(tmp_path, plan, fps=FPS, sr=SR, annotate_frames=0)
    corpus, sr = load_audio(clip_paths(tmp_path, plan)["audio"])
    spoken = speak(plan, TRAINING_VOICE, fps=FPS, sr=SR)
    assert sr == SR and spoken.shape == corpus.shape
    assert np.abs(spoken - corpus).max() <= 1.01 / 32768  # the wav's 16-bit rounding


@pytest.mark.parametrize("voice", ["ked", "slt"])
def test_unseen_voice_speaks_whole_frames_at_the_training_level(voice):
    _needs(voice)
    plan = plan_clip(TEXT, "sadness", seed=1, **SHORT)
    audio = speak(plan, voice, fps=FPS, sr=SR)
    kal = speak(plan, TRAINING_VOICE, fps=FPS, sr=SR)
    assert audio.dtype == np.float32 and np.all(np.isfinite(audio))
    assert (audio.size * FPS / SR) == pytest.approx(round(audio.size * FPS / SR), abs=0.02)
    ratio_db = 10 * np.log10(augment.active_power(audio, SR) / augment.active_power(kal, SR))
    assert abs(ratio_db) < 3.0
    assert not np.allclose(audio[: min(audio.size, kal.size)], kal[: min(audio.size, kal.size)])
    assert np.array_equal(audio, speak(plan, voice, fps=FPS, sr=SR))  # deterministic
