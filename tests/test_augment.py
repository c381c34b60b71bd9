"""Augmentation of training speech: each effect does what it says, seeded and length-keeping."""

from __future__ import annotations

import numpy as np
import pytest

from talkinghead import acoustic, augment
from talkinghead.errors import InputError
from talkinghead.frames import frame_count, frame_times

SR = 16000
ROBUST = {"window_s": 1 / 30, "variant": "robust"}


def _voice(f0: float = 140.0, seconds: float = 1.5, sr: int = SR) -> np.ndarray:
    """A vowel-like harmonic complex (harmonics to 4 kHz, two formant bumps), slow vibrato."""
    t = np.arange(int(seconds * sr)) / sr
    phase = 2 * np.pi * np.cumsum(f0 * (1 + 0.02 * np.sin(2 * np.pi * 3 * t))) / sr
    out = np.zeros_like(t)
    for k in range(1, int(4000 / f0)):
        amp = np.exp(-((((k * f0) - 700) / 300) ** 2)) + 0.5 * np.exp(
            -((((k * f0) - 1800) / 400) ** 2)
        )
        out += (amp + 0.02) * np.sin(k * phase)
    return (0.3 * out / np.abs(out).max()).astype(np.float32)


def _f0(signal, sr=SR):
    n = frame_count(signal.size, sr, 60.0, rounding="ceil")
    return acoustic.f0(signal, sr, frame_times(n, 60.0))


@pytest.mark.parametrize("semitones", [-3.0, 2.0])
def test_pitch_shift_moves_the_f0_column_by_the_semitones(semitones):
    x = _voice()
    y = augment.pitch_shift(x, SR, semitones)
    assert y.shape == x.shape
    a, b = _f0(x)[10:-10], _f0(y)[10:-10]
    both = (a > 0) & (b > 0)
    assert both.mean() > 0.8
    moved = np.median(12 * np.log2(b[both] / a[both]))
    assert abs(moved - semitones) < 0.25


def test_vocal_tract_warp_keeps_f0_and_moves_the_spectrum():
    x = _voice()
    y = augment.vocal_tract_warp(x, SR, 1.15)
    assert y.shape == x.shape
    a, b = _f0(x)[10:-10], _f0(y)[10:-10]
    both = (a > 0) & (b > 0)
    assert abs(np.median(12 * np.log2(b[both] / a[both]))) < 0.2
    freqs = np.fft.rfftfreq(x.size, 1 / SR)
    centroid = [
        np.sum(freqs * np.abs(np.fft.rfft(s))) / np.sum(np.abs(np.fft.rfft(s))) for s in (x, y)
    ]
    assert centroid[1] > 1.05 * centroid[0]


def test_band_limiting_leaves_the_in_band_robust_features():
    sr = 44100
    rng = np.random.default_rng(0)
    x = augment.resample_path(_voice(sr=sr), sr, sr)  # (the same resampler on both sides)
    x = x + 0.01 * rng.standard_normal(x.size).astype(np.float32)  # energy up to 22 kHz
    y = augment.resample_path(x, sr, 16000)  # an 8 kHz low-pass, above the 7.6 kHz band
    n = frame_count(x.size, sr, 60.0, rounding="ceil")
    t = frame_times(n, 60.0)
    local = dict(ROBUST, normalise=False)  # HTK units (cepstra of speech: std about 5)
    a, b = (acoustic.acoustic_features(s, sr, t, **local) for s in (x, y))
    assert np.abs(a[:, :13] - b[:, :13]).max() < 0.3
    # the paper's full-band features do change, by far more
    pa, pb = (acoustic.acoustic_features(s, sr, t, window_s=1 / 30) for s in (x, y))
    assert np.abs(pa[:, :12] - pb[:, :12]).max() > 5.0


def test_dither_on_digital_silence_changes_no_robust_feature():
    silence = np.zeros(SR, np.float32)
    dithered = augment.dither(silence, np.random.default_rng(0))
    assert np.abs(dithered).max() > 0  # the dither is there
    n = frame_count(SR, SR, 60.0, rounding="ceil")
    t = frame_times(n, 60.0)
    np.testing.assert_array_equal(
        acoustic.acoustic_features(dithered, SR, t, **ROBUST),
        acoustic.acoustic_features(silence, SR, t, **ROBUST),
    )


def test_noise_gain_and_the_seeded_rendition():
    x = _voice()
    noisy = augment.add_noise(x, SR, 20.0, np.random.default_rng(0))
    snr = 10 * np.log10(augment.active_power(x, SR) / np.mean((noisy - x) ** 2))
    assert abs(snr - 20.0) < 0.5
    np.testing.assert_allclose(np.abs(augment.gain(x, -20.0)).max(), 0.03, rtol=1e-5)
    a, drawn = augment.augment_clip(x, SR, seed=3)
    b, _ = augment.augment_clip(x, SR, seed=3)
    c, _ = augment.augment_clip(x, SR, seed=4)
    assert a.shape == x.shape and a.dtype == np.float32
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert set(drawn) == {"semitones", "alpha", "via_sr", "snr_db", "peak_db"}


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: augment.pitch_shift(_voice(), SR, 30.0), "semitones"),
        (lambda: augment.vocal_tract_warp(_voice(), SR, 3.0), "alpha"),
        (lambda: augment.pitch_shift(np.zeros((10, 2)), SR, 1.0), r"\(samples,\)"),
    ],
    ids=["a shift of 30 semitones", "a warp alpha of 3", "a stereo signal"],
)
def test_bad_settings_are_one_clear_error(call, message):
    with pytest.raises(InputError, match=message):
        call()
