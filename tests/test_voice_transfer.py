"""Voice transfer: other Festival voices speaking the corpus's prosody, and the scores."""

from __future__ import annotations

import numpy as np
import pytest

from talkinghead import augment, objective
from talkinghead.audio import load_audio
from talkinghead.errors import InputError
from talkinghead.simulated import clip_paths, generate_clip, plan_clip, plan_corpus, speech
from talkinghead.simulated.prosody import AFFECT_VOICE
from talkinghead.voice_transfer import (
    TRAINING_VOICE,
    VOICES,
    Voice,
    arousal_change,
    arousal_contrast,
    change_size,
    level_to,
    median_interval,
    pair_changes,
    plan_at_affect,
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


def _shapes(n_frames: int, shift: np.ndarray, seed: int) -> np.ndarray:
    """(F, 68, 2) frames of a fixed face moved by ``shift`` (68, 2), plus per-frame motion that
    averages to exactly 0 over the frames (each frame's offset is repeated with its sign
    flipped)."""
    rng = np.random.default_rng(seed)
    base = np.stack([np.linspace(0, 100, 68), np.linspace(0, 50, 68)], axis=1)
    half = rng.normal(0.0, 2.0, (n_frames // 2, 68, 2))
    return base + shift + np.concatenate([half, -half])


def test_arousal_contrast_recovers_known_ratios_and_gains():
    iod = 10.0
    true = np.zeros((68, 2))
    true[48:65] = (3.0, 4.0)  # 17 mouth points move 5 px = 0.5 IOD: RMS over 68 points 0.25
    delta = arousal_change(_shapes(40, 0.0, 1), _shapes(52, true, 2), iod)
    assert np.allclose(delta, true / iod)
    assert change_size(delta) == pytest.approx(0.25)
    across = np.zeros((68, 2))
    across[48:65] = (4.0, -3.0)  # the same size at right angles to the true change
    truth = {c: (_shapes(40, 0.0, k), _shapes(52, true, k + 9)) for k, c in enumerate("abc")}
    cases = {"half": 0.5 * true, "across": across, "opposite": -true}
    expect = {"half": (0.5, 0.5), "across": (1.0, 0.0), "opposite": (1.0, -1.0)}
    for name, move in cases.items():
        pairs = {c: (_shapes(44, 0.0, k + 20), _shapes(36, move, k + 30))
                 for k, c in enumerate("abc")}  # fmt: skip
        out = arousal_contrast(pairs, truth, iod, n_boot=200)
        ratio, gain = expect[name]
        assert out["n_pairs"] == 3
        assert out["true_change_iod"] == pytest.approx(0.25)
        assert out["ratio"] == pytest.approx(ratio) and out["gain"] == pytest.approx(
            gain, abs=1e-12
        )
        assert out["ratio_lo"] == pytest.approx(ratio) and out["ratio_hi"] == pytest.approx(ratio)
    still = {"a": (truth["a"][0], truth["a"][0])} | {c: truth[c] for c in "bc"}
    each = pair_changes(truth, still, iod)
    assert list(each["clip"]) == ["a", "b", "c"] and np.isnan(each["ratio"][0])
    assert np.isnan(each["gain"][0]) and each["ratio"][1:] == pytest.approx([1.0, 1.0])
    with pytest.raises(InputError, match="no sentence pair"):
        arousal_contrast({"z": truth["a"]}, truth, iod)
    with pytest.raises(InputError, match="iod > 0"):
        arousal_change(truth["a"][0], truth["a"][1], 0.0)


def test_median_interval_brackets_the_median():
    values = np.array([1.0, 2.0, 3.0, 4.0, 100.0, np.nan])
    median, low, high = median_interval(values, n_boot=500)
    assert median == 3.0 and 1.0 <= low <= median <= high <= 100.0
    assert median_interval(np.array([np.nan]))[0] != median_interval(np.array([np.nan]))[0]


def test_plan_at_affect_changes_only_the_affect_and_what_it_moves():
    plans = plan_corpus(n_per_emotion=2, n_neutral=2, seed=4, n_val=1, n_test=1)
    for plan in plans:
        assert plan_at_affect(plan, plan.affect, 4) == plan
        high = plan_at_affect(plan, plan.affect + 1.0, 4)
        spread = AFFECT_VOICE[plan.emotion]
        a, b = plan.prosody, high.prosody
        assert high.affect == pytest.approx(plan.affect + 1.0)
        assert 12 * np.log2(b.f0_mean_hz / a.f0_mean_hz) == pytest.approx(spread.f0_st)
        assert b.gain_db - a.gain_db == pytest.approx(spread.gain_db)
        assert np.log(a.duration_stretch / b.duration_stretch) == pytest.approx(spread.rate)
        assert b.tilt - a.tilt == pytest.approx(spread.tilt)
        same = ("accent_st", "stress_gain_db", "stress_stretch", "terminal_st", "lead_s")
        assert all(getattr(a, k) == getattr(b, k) for k in same)
        rest = ("text", "stressed_words", "face_affect", "seed", "split", "couplings", "group")
        assert all(getattr(plan, k) == getattr(high, k) for k in rest)
    with pytest.raises(InputError, match="not a plan of corpus seed 5"):
        plan_at_affect(plans[0], 0.0, 5)
    other = plan_clip(TEXT, "anger", seed=4, lead_silence_s=1.0)
    with pytest.raises(InputError, match="default silences"):
        plan_at_affect(other, 0.0, 4)
