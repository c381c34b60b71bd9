"""The streaming mode: incremental features, the causal network step by step, latency."""

from __future__ import annotations

import numpy as np
import pytest

from talkinghead import aam, acoustic
from talkinghead.errors import InputError
from talkinghead.frames import frame_count, frame_times
from talkinghead.streaming import (
    Streamer,
    StreamFrame,
    algorithmic_latency_s,
    latency_summary,
    stream_signal,
)

SR, FPS = 16000, 60.0  # the conftest bundle's (synth_bundle)
SETTINGS = {"window_s": 1 / 30}


@pytest.fixture(scope="module")
def speech(speechlike, arctic_path):
    """The real ARCTIC utterance, a pause, then generated speech-like bursts (16 kHz)."""
    from talkinghead.audio import load_audio

    signal, sr = load_audio(arctic_path)
    assert sr == SR
    extra = speechlike(np.random.default_rng(5), 1.5)
    return np.concatenate([signal, np.zeros(SR // 3, np.float32), extra])


def _stream(streamer, signal, chunks):
    out, pos = [], 0
    for size in chunks:
        out += streamer.push(signal[pos : pos + size])
        pos += size
    assert pos >= signal.size
    return out + streamer.flush()


def _chunkings(n: int):
    rng = np.random.default_rng(0)
    random_sizes = rng.integers(1, int(0.08 * SR), size=n)  # 0.06..80 ms, irregular
    random_sizes = random_sizes[: np.searchsorted(np.cumsum(random_sizes), n) + 1]
    return {
        "10ms": [SR // 100] * (n // (SR // 100) + 1),
        "50ms": [SR // 20] * (n // (SR // 20) + 1),
        "random": list(random_sizes),
    }


def test_streamed_codes_equal_the_offline_causal_network(bundle, speech):
    """The issue's test: same codes as the offline causal network on the same audio, for any
    chunking, because every streamed feature row equals the offline row."""
    from talkinghead.blockwise import blockwise_features
    from talkinghead.synthesize import speech_codes

    offline_codes = speech_codes(bundle, speech, SR, causal=True)
    n = frame_count(speech.size, SR, FPS, rounding="ceil")
    offline_rows = blockwise_features(speech, SR, n, FPS, bundle.features)
    whole_rows = acoustic.acoustic_features(speech, SR, frame_times(n, FPS), **SETTINGS)
    np.testing.assert_allclose(offline_rows, whole_rows, rtol=0, atol=1e-4)
    chunkings = _chunkings(speech.size)
    for name in ("50ms", "random"):  # (10 ms chunks: test_frames_come_out_after_the_lookahead)
        chunks = chunkings[name]
        frames = _stream(Streamer(bundle), speech, chunks)
        assert [f.index for f in frames] == list(range(n)), name
        rows = np.stack([f.features for f in frames])
        np.testing.assert_allclose(rows, whole_rows, rtol=0, atol=1e-4, err_msg=name)
        codes = np.stack([f.code for f in frames])
        np.testing.assert_allclose(codes, offline_codes, rtol=0, atol=1e-4, err_msg=name)
    # the codes really move: the comparison is not between constants
    assert offline_codes.std(axis=0).max() > 0.1


def test_frames_come_out_after_the_lookahead(bundle, speech):
    """10 ms chunks: every frame comes out as soon as its look-ahead has arrived (and, in the
    exact mode, with the offline causal network's code)."""
    from talkinghead.synthesize import speech_codes

    part = speech[: 2 * SR]
    offline_codes = speech_codes(bundle, part, SR, causal=True)
    for low in (False, True):
        streamer = Streamer(bundle, low_latency=low)
        chunk = SR // 100
        waits, frames = [], []
        for start in range(0, part.size, chunk):
            for frame in streamer.push(part[start : start + chunk]):
                waits.append(frame.available_s - frame.time)
                frames.append(frame)
        frames += streamer.flush()
        if not low:
            codes = np.stack([f.code for f in frames])
            np.testing.assert_allclose(codes, offline_codes, rtol=0, atol=1e-4)
        latency = algorithmic_latency_s(SR, FPS, SETTINGS, low_latency=low)
        assert streamer.latency_s == pytest.approx(latency)
        assert min(waits) >= latency - 1.5 / FPS  # (per-frame need varies by < a frame)
        assert max(waits) <= latency + chunk / SR + 1e-9
    delta_lookahead = acoustic.lookahead_frames() / FPS + 0.5 / 30
    assert algorithmic_latency_s(SR, FPS, SETTINGS, low_latency=True) == pytest.approx(
        delta_lookahead, abs=2 / SR
    )
    assert algorithmic_latency_s(SR, FPS, SETTINGS) >= 0.128 + 0.005


def test_low_latency_mode_keeps_everything_but_f0_exact(bundle, speech):
    part = speech[: 3 * SR]
    n = frame_count(part.size, SR, FPS, rounding="ceil")
    whole = acoustic.acoustic_features(part, SR, frame_times(n, FPS), **SETTINGS)
    frames = _stream(
        Streamer(bundle, low_latency=True), part, [SR // 50] * (part.size // (SR // 50) + 1)
    )
    rows = np.stack([f.features for f in frames])
    np.testing.assert_allclose(rows[:, :39], whole[:, :39], rtol=0, atol=1e-4)
    f0_off = np.abs(rows[:, 39] - whole[:, 39]) > 1.0
    assert f0_off.mean() < 0.1


def test_rendered_frames_are_the_decoded_codes(bundle, speech):
    streamer = Streamer(bundle, render=True, frame_size=(64, 80))
    frames = list(stream_signal(streamer, speech[: SR // 2], SR // 50))
    codes = np.stack([f.code for f in frames])
    images = np.stack([f.image for f in frames])
    assert images.shape == (len(frames), 64, 80, 3)
    np.testing.assert_array_equal(images, aam.decode(bundle.aam, codes, frame_size=(64, 80)))


def test_buffer_stays_bounded_on_a_long_stream(bundle, speechlike):
    streamer = Streamer(bundle)
    rng = np.random.default_rng(1)
    largest = 0
    for _ in range(10):
        for chunk in np.array_split(speechlike(rng, 1.0), 10):
            streamer.push(chunk)
            largest = max(largest, streamer._buf.size)
    assert streamer.frames_out > 9 * FPS
    assert largest < 1.0 * SR  # under a second of audio held, after 10 s streamed


def test_push_after_flush_is_reported_until_reset(bundle):
    streamer = Streamer(bundle)
    assert streamer.flush() == []  # nothing pushed
    with pytest.raises(InputError, match="push after flush"):
        streamer.push(np.zeros(10, np.float32))
    streamer.reset()
    assert len(streamer.push(np.zeros(SR // 2, np.float32)) + streamer.flush()) == 30


def _without_causal(bundle, synth_bundle):
    from talkinghead.bundle import load_bundle

    Streamer(load_bundle(synth_bundle["no_causal"]))


MISUSE = [
    ("NaN samples", lambda b, _: Streamer(b).push(np.array([0.0, np.nan], np.float32)), "NaN"),
    (
        "a bidirectional network",
        lambda b, _: Streamer(model=b.network, meta=b.network_meta),
        "not causal",
    ),
    ("a bundle without a causal network", _without_causal, "no causal network"),
    ("the latency of no frames", lambda b, _: latency_summary(Streamer(b), [], 160), "no frames"),
]


@pytest.mark.parametrize("misuse, message", [c[1:] for c in MISUSE], ids=[c[0] for c in MISUSE])
def test_misuse_is_reported(bundle, synth_bundle, misuse, message):
    with pytest.raises(InputError, match=message):
        misuse(bundle, synth_bundle)


def test_a_network_with_input_delay_streams_its_offline_codes_sooner(bundle, speech):
    """Input delay d: frame i's code needs row i - d only, so it comes out d frame periods
    earlier than the features' look-ahead, with the offline network's code (exact mode)."""
    from talkinghead.blockwise import blockwise_features
    from talkinghead.models import build_model
    from talkinghead.training import predict_codes

    _, meta = bundle.network_for(causal=True)
    model = build_model("UUF", 40, 16, 16, dropout=0.0, seed=3, input_delay=2).eval()
    part = speech[: 2 * SR]
    n = frame_count(part.size, SR, FPS, rounding="ceil")
    rows = blockwise_features(part, SR, n, FPS, bundle.features)
    (offline,) = predict_codes(model, [rows], meta["input_stats"], meta["code_stats"])
    chunk = SR // 100
    for low in (False, True):
        streamer = Streamer(model=model, meta=meta, sample_rate=SR, low_latency=low)
        frames = _stream(streamer, part, [chunk] * (part.size // chunk + 1))
        assert [f.index for f in frames] == list(range(n))
        latency = algorithmic_latency_s(SR, FPS, SETTINGS, low_latency=low)
        assert streamer.latency_s == pytest.approx(latency - 2 / FPS)
        waits = np.array([f.available_s - f.time for f in frames])
        assert waits[2:-8].max() <= streamer.latency_s + chunk / SR + 1e-9
        used = np.stack([f.features for f in frames])  # frame i's code read row i - 2
        np.testing.assert_allclose(used[2:, :39], rows[:-2, :39], rtol=0, atol=1e-4)
        if not low:
            np.testing.assert_allclose(
                np.stack([f.code for f in frames]), offline, rtol=0, atol=1e-4
            )
    assert offline.std(axis=0).max() > 0.01


def test_low_latency_mode_shares_f0_analyses(bundle, speech):
    """SWIPE' costs about the same for any length, so one analysis serves several rows."""

    part = speech[: 3 * SR]
    chunk = SR // 100
    streamer = Streamer(bundle, low_latency=True)
    frames = _stream(streamer, part, [chunk] * (part.size // chunk + 1))
    assert streamer.f0_analyses < len(frames) / 2
    every_row = Streamer(bundle, low_latency=True, f0_lookahead_s=streamer.latency_s)
    _stream(every_row, part, [chunk] * (part.size // chunk + 1))
    assert every_row.f0_analyses > 2 * streamer.f0_analyses
    with pytest.raises(InputError, match="f0_lookahead_s"):
        Streamer(bundle, low_latency=True, f0_lookahead_s=0.5)
    from talkinghead.models import build_model

    _, meta = bundle.network_for(causal=True)
    late = build_model("UUF", 40, 16, 16, input_delay=5)
    with pytest.raises(InputError, match="input delay of 5"):
        Streamer(model=late, meta=meta, sample_rate=SR)


def test_latency_counts_the_backlog_of_a_slow_chunk():
    """One core fed in real time: a chunk that computes long delays the frames after it."""
    from types import SimpleNamespace

    def log(received_s, seconds, frames):
        return {
            "received_s": received_s,
            "seconds": seconds,
            "cpu_seconds": seconds,
            "frames": frames,
            "samples": 160,
        }

    streamer = SimpleNamespace(
        chunk_log=[log(0.01, 0.050, 1), log(0.02, 0.001, 1), log(0.20, 0.001, 1)],
        latency_s=0.0,
        sample_rate=SR,
        received_s=0.2,
        model=SimpleNamespace(input_delay=1),
    )
    frames = [StreamFrame(i, t, np.zeros(16), None, 0.0) for i, t in enumerate((0.0, 0.005, 0.15))]
    summary = latency_summary(streamer, frames, 160)
    # 60 ms; then 56 ms (waits for the first chunk's computing); then 51 ms (idle core)
    assert summary.end_to_end_max_ms == pytest.approx(60.0)
    assert summary.end_to_end_p50_ms == pytest.approx(56.0)
    assert summary.end_to_end_max_steady_ms == pytest.approx(56.0)  # frame 0: start-up
