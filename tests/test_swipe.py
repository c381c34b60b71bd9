"""talkinghead.swipe: SWIPE' equal to SPTK's (pysptk.swipe), frame for frame."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from talkinghead import pitch, swipe
from talkinghead.audio import INT16_SCALE, load_audio, resample
from talkinghead.errors import InputError

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    import pysptk

SR, HOP = 16000, 80


def sptk(x: np.ndarray, f0_min: float = 60.0, f0_max: float = 400.0) -> np.ndarray:
    return pysptk.swipe(np.asarray(x, np.float64), SR, HOP, min=f0_min, max=f0_max, otype="f0")


def voiced(n: int, seed: int) -> np.ndarray:
    """Harmonic signal with a moving F0 (90-250 Hz), a pause and some noise, 16-bit scale."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / SR
    f0 = 170 + 80 * np.sin(2 * np.pi * 0.7 * t + seed)
    phase = 2 * np.pi * np.cumsum(f0) / SR
    x = sum(np.cos(k * phase) / k for k in range(1, 20)) * (0.5 + 0.5 * np.sin(5 * t) ** 2)
    x[n // 3 : n // 3 + n // 8] *= 0.01
    return 8000 * x + 200 * rng.standard_normal(n)


@pytest.mark.parametrize(
    "name",
    ["voiced", "voiced_narrow", "voiced_wide", "noise", "tone", "one_window"],
)
def test_equals_sptk_on_generated_signals(name):
    rng = np.random.default_rng(3)
    f0_range = (60.0, 400.0)
    if name == "voiced":
        x = voiced(SR, 1)
    elif name == "voiced_narrow":
        x, f0_range = voiced(SR // 2, 2), (60.0, 200.0)
    elif name == "voiced_wide":
        x, f0_range = voiced(SR // 2, 7), (50.0, 500.0)
    elif name == "noise":
        x = 3000 * rng.standard_normal(SR // 2)
    elif name == "tone":
        x = 10000 * np.sin(2 * np.pi * 440 * np.arange(SR // 2) / SR)
    else:  # longer than half the largest window (1024), shorter than the window itself
        x = voiced(1500, 4)
    assert not swipe._plan(SR, HOP, *f0_range).beyond_grid  # SPTK reads inside its arrays
    ref = sptk(x, *f0_range)
    got = swipe.swipe(x, SR, HOP, *f0_range)
    assert got.dtype == np.float64 and got.shape == ref.shape
    assert np.array_equal(got, ref)
    if name == "voiced":
        assert 0.5 < np.mean(got > 0) < 1.0  # the comparison covers voiced and unvoiced frames


def test_equals_sptk_on_real_speech(arctic_path):
    x, sr = load_audio(arctic_path)
    assert sr == SR
    for scale in (1.0, INT16_SCALE):
        xs = np.asarray(x, np.float64) * scale
        ref, got = sptk(xs), swipe.swipe(xs, SR, HOP, 60.0, 400.0)
        assert np.array_equal(got, ref)
    assert np.mean(got > 0) > 0.3


@pytest.mark.parametrize("sr, hop", [(48000, 240), (44100, 220), (16000, 37)])
def test_equals_sptk_at_other_rates_and_hops(arctic_path, sr, hop):
    x, x_sr = load_audio(arctic_path)
    part = x[SR : SR + SR // 2]
    xs = np.asarray(resample(part, x_sr, sr) if sr != x_sr else part, np.float64) * INT16_SCALE
    assert not swipe._plan(sr, hop, 60.0, 400.0).beyond_grid
    ref = pysptk.swipe(xs, sr, hop, min=60.0, max=400.0, otype="f0")
    assert np.array_equal(swipe.swipe(xs, sr, hop, 60.0, 400.0), ref)


def test_f0_track_impl_equal_bytes_and_bad_name(arctic_path):
    x, sr = load_audio(arctic_path)
    part = x[SR : 2 * SR]  # float32, as loaded: pysptk hands back float32-rounded F0
    for scale in (1.0, INT16_SCALE):
        a, pa = pitch.f0_track(part, sr, scale=scale)
        b, pb = pitch.f0_track(part, sr, scale=scale, impl="numpy")
        assert pa == pb and a.tobytes() == b.tobytes()
    c, _ = pitch.f0_track(part, 48000, impl="numpy")  # resampled to 16 kHz first
    assert c.tobytes() == pitch.f0_track(part, 48000)[0].tobytes()
    with pytest.raises(InputError, match="impl"):
        pitch.f0_track(part, sr, impl="fast")


@pytest.mark.parametrize("n", [0, 1, 79, 80, 81, 700, 1023, 1024, 1025, 2047, 4001])
def test_length_and_silence(n):
    got = swipe.swipe(np.zeros(n), SR, HOP, 60.0, 400.0)
    assert got.shape == (-(-n // HOP),)
    assert not got.any()  # digital silence is unvoiced
    if n >= 1024:  # SPTK reads past shorter signals' ends (see the module notes)
        assert np.array_equal(got, sptk(np.zeros(n)))


def test_short_signal_reads_zeros_past_the_end():
    x = voiced(700, 5)  # shorter than half the largest window
    padded = swipe.swipe(np.concatenate([x, np.zeros(400)]), SR, HOP, 60.0, 400.0)
    got = swipe.swipe(x, SR, HOP, 60.0, 400.0)
    assert got.shape == (9,) and np.isfinite(got).all()
    # frames near the start see only the first loudness frames, equal in both
    assert np.array_equal(got[:2], padded[:2])


def test_erb_bins_beyond_the_grid_are_flagged():
    assert swipe._plan(SR, HOP, 70.0, 400.0).beyond_grid  # SPTK reads past its arrays there
    assert not swipe._plan(SR, HOP, 60.0, 400.0).beyond_grid
    got = swipe.swipe(voiced(SR // 2, 8), SR, HOP, 70.0, 400.0)
    assert np.isfinite(got).all() and (got > 0).any()


def test_cache_reuse_same_answer():
    x = voiced(SR // 2, 6)
    swipe._plan.cache_clear()
    first = swipe.swipe(x, SR, HOP, 60.0, 400.0)
    again = swipe.swipe(x, SR, HOP, 60.0, 400.0)
    info = swipe._plan.cache_info()
    assert info.misses == 1 and info.hits == 1
    assert np.array_equal(first, again)
    other = swipe.swipe(x, SR, HOP, 70.0, 300.0)  # another plan, then back
    assert swipe._plan.cache_info().misses == 2
    assert np.array_equal(swipe.swipe(x, SR, HOP, 60.0, 400.0), first)
    assert not np.array_equal(other, first)


@pytest.mark.parametrize(
    "x, kwargs, match",
    [
        (np.zeros((2, 100)), {}, "1-D"),
        (np.array([0.0, np.nan] * 100), {}, "finite"),
        (np.zeros(100), {"f0_min": 400.0, "f0_max": 60.0}, "f0_min < f0_max"),
        (np.zeros(100), {"hop": 0}, "hop"),
        (np.zeros(100), {"f0_min": 100.0, "f0_max": 110.0}, "range"),
        (np.array(["a"] * 100), {}, "numeric"),
    ],
)
def test_bad_input(x, kwargs, match):
    args = {"sr": SR, "hop": HOP, "f0_min": 60.0, "f0_max": 400.0} | kwargs
    with pytest.raises(InputError, match=match):
        swipe.swipe(x, **args)
