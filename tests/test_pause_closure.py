"""benchmarks/bench_pause_closure.py's measurement (issue 26 item 5): the pause rule fixed
before any result, the opening ratio, the telephone version (generated data only)."""

from __future__ import annotations

import importlib.util

import numpy as np

from .conftest import REPO

_spec = importlib.util.spec_from_file_location(
    "bench_pause_closure", REPO / "benchmarks" / "bench_pause_closure.py"
)
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)

FPS = 60.0


def test_pauses_are_long_runs_well_below_the_speech_level():
    levels = np.full(120, -20.0)  # speech at -20 dBFS
    levels[10:22] = -50.0  # 200 ms, 30 dB below: a pause
    levels[40:46] = -50.0  # 100 ms: a stop closure, neither pause nor speech
    levels[60:75] = -40.0  # 250 ms, 20 dB below: still speech (rule: > 25 dB below)
    levels[90:] = -70.0  # the end: a pause
    pause, speech = bench.frame_classes(levels, FPS)
    expect = np.zeros(120, bool)
    expect[10:22] = expect[90:] = True
    np.testing.assert_array_equal(pause, expect)
    assert not speech[40:46].any() and speech[60:75].all()
    assert not (pause & speech).any()


def test_the_speech_level_follows_the_loud_frames_not_the_pauses():
    levels = np.concatenate([np.full(60, -30.0), np.full(600, -90.0)])  # mostly silence
    pause, speech = bench.frame_classes(levels, FPS)
    assert speech[:60].all() and pause[60:].all()
    # 40 dB quieter, same classes: the rule is relative
    pause2, speech2 = bench.frame_classes(levels - 40.0, FPS)
    np.testing.assert_array_equal(pause, pause2)
    np.testing.assert_array_equal(speech, speech2)


def test_opening_ratio_is_pause_mean_over_speech_mean():
    opening = np.array([0.02, 0.02, 0.10, 0.12, 0.08])
    pause = np.array([True, True, False, False, False])
    speech = ~pause
    r = bench.opening_ratio(opening, pause, speech)
    assert np.isclose(r["ratio"], 0.02 / 0.10)
    assert np.isnan(bench.opening_ratio(opening, np.zeros(5, bool), speech)["ratio"])


def test_the_telephone_version_is_8k_and_band_limited():
    sr = 16000
    t = np.arange(sr) / sr
    low, mid = 0.3 * np.sin(2 * np.pi * 100 * t), 0.3 * np.sin(2 * np.pi * 1000 * t)
    out, out_sr = bench.telephone((low + mid).astype(np.float32), sr)
    assert out_sr == 8000 and out.size == sr // 2
    spectrum = np.abs(np.fft.rfft(out[1000:7000]))
    freqs = np.fft.rfftfreq(6000, 1 / 8000)
    at = lambda f: spectrum[np.argmin(np.abs(freqs - f))]  # noqa: E731
    assert at(100) < 0.05 * at(1000)
    np.testing.assert_array_equal(np.round(out * 32768), out * 32768)  # 16-bit


def test_the_first_word_is_the_first_50_ms_of_speech():
    speech = np.array([1, 0, 0, 0, 1, 1, 1, 1, 0], bool)  # a lone edge frame is no word
    assert bench.first_word(speech, 0.05, FPS) == 4
    assert bench.first_word(np.zeros(5, bool), 0.05, FPS) == 5
