"""The recording-path-robust feature set: floor, band, causal running normalisation."""

from __future__ import annotations

import numpy as np
import pytest

from talkinghead import acoustic
from talkinghead.audio import resample
from talkinghead.frames import frame_count, frame_times

SR, FPS = 16000, 60.0  # the conftest bundle's (synth_bundle)

ROBUST = {"window_s": 1 / 30, "variant": "robust"}


def _features(signal, sr=SR, **kw):
    n = frame_count(signal.size, sr, FPS, rounding="ceil")
    return acoustic.acoustic_features(signal, sr, frame_times(n, FPS), **kw)


def _tpdf_dither(n: int, seed: int = 0) -> np.ndarray:
    """+-1 LSB (16-bit) triangular dither."""
    rng = np.random.default_rng(seed)
    return ((rng.uniform(-0.5, 0.5, n) + rng.uniform(-0.5, 0.5, n)) / 32768.0).astype(np.float32)


def test_dither_on_digital_silence_changes_no_robust_feature():
    silence = np.zeros(SR, np.float32)
    dithered = silence + _tpdf_dither(silence.size)
    robust = _features(silence, **ROBUST)
    np.testing.assert_array_equal(_features(dithered, **ROBUST), robust)
    assert np.ptp(robust, axis=0).max() == 0  # every silent frame is the floored frame
    # the paper's features do move with the dither: the test tells the two apart
    paper = _features(silence, window_s=1 / 30)
    assert np.abs(_features(dithered, window_s=1 / 30) - paper).max() > 1.0


def test_band_limiting_above_the_upper_edge_leaves_the_robust_features(speechlike):
    sr = 44100
    rng = np.random.default_rng(1)
    voice = resample(speechlike(rng, 2.0), SR, sr)
    hiss = np.zeros(voice.size, np.float32)  # broadband noise up to 22 kHz while voiced
    hiss[np.abs(voice) > 0] = 0.02 * rng.standard_normal(int(np.sum(np.abs(voice) > 0)))
    full = voice + hiss
    limited = resample(resample(full, sr, 16000), 16000, sr)[: full.size]  # an 8 kHz low-pass
    a, b = _features(full, sr, **ROBUST), _features(limited, sr, **ROBUST)
    paper_a = _features(full, sr, window_s=1 / 30)
    paper_b = _features(limited, sr, window_s=1 / 30)
    cep = slice(0, 12)
    robust_change = np.abs(a[:, cep] - b[:, cep]).mean()
    paper_change = np.abs(paper_a[:, cep] - paper_b[:, cep]).mean() / paper_a[:, cep].std()
    assert robust_change / a[:, cep].std() < 0.05
    assert paper_change > 5 * robust_change / a[:, cep].std()


def test_running_normalisation_is_causal_and_chunk_independent(speechlike):
    rng = np.random.default_rng(2)
    signal = speechlike(rng, 3.0)
    local = _features(signal, variant="robust", normalise=False, window_s=1 / 30)
    whole = acoustic.RunningNorm(FPS)(local)
    np.testing.assert_array_equal(whole, _features(signal, **ROBUST))
    t = len(local) // 2
    changed = local.copy()
    changed[t + 1 :] = local[t + 1 :] * 3.0 + 5.0
    np.testing.assert_array_equal(acoustic.RunningNorm(FPS)(changed)[: t + 1], whole[: t + 1])
    assert np.abs(acoustic.RunningNorm(FPS)(changed)[t + 1 :] - whole[t + 1 :]).max() > 0.1
    norm = acoustic.RunningNorm(FPS)
    pieces = [norm(local[a : a + 37]) for a in range(0, len(local), 37)]
    np.testing.assert_array_equal(np.concatenate(pieces), whole)


def test_robust_features_ignore_the_recording_level_in_speech_and_silence(speechlike):
    rng = np.random.default_rng(3)
    signal = speechlike(rng, 3.0)
    loud = _features(signal / np.abs(signal).max(), **ROBUST)
    quiet = _features(0.1 * signal / np.abs(signal).max(), **ROBUST)
    # weak frames lose channels to the floor 20 dB sooner; the rest stays
    assert np.median(np.abs(loud[:, :13] - quiet[:, :13])) < 0.05
    assert np.corrcoef(loud[:, :13].ravel(), quiet[:, :13].ravel())[0, 1] > 0.98
    # the same with the paper's features: energy moves by log(100)
    paper = _features(signal, window_s=1 / 30)
    assert np.abs(_features(0.1 * signal, window_s=1 / 30)[:, 12] - paper[:, 12]).max() > 4


def test_an_unknown_variant_is_one_clear_error():
    from talkinghead.errors import InputError

    with pytest.raises(InputError, match="variant"):
        _features(np.zeros(SR, np.float32), window_s=1 / 30, variant="fancy")


def test_streamed_robust_rows_and_codes_equal_the_offline_causal_network(synth_bundle, speechlike):
    """The running normalisation carries its state across blocks and chunks: blocked, streamed
    and whole-signal rows agree, and so do the causal network's codes (exact mode)."""
    from talkinghead.blockwise import blockwise_features
    from talkinghead.bundle import load_bundle
    from talkinghead.streaming import Streamer, stream_signal
    from talkinghead.training import predict_codes

    bundle = load_bundle(synth_bundle["bundle"])
    model, meta = bundle.network_for(causal=True)
    meta = dict(meta, features=dict(ROBUST))
    signal = speechlike(np.random.default_rng(4), 3.0)
    n = frame_count(signal.size, SR, FPS, rounding="ceil")
    whole = _features(signal, **ROBUST)
    blocked = blockwise_features(signal, SR, n, FPS, ROBUST, block_frames=50)
    np.testing.assert_allclose(blocked, whole, rtol=0, atol=1e-4)
    (offline,) = predict_codes(model, [blocked], meta["input_stats"], meta["code_stats"])
    frames = list(stream_signal(Streamer(model=model, meta=meta, sample_rate=SR), signal, 800))
    np.testing.assert_allclose(np.stack([f.features for f in frames]), whole, rtol=0, atol=1e-4)
    codes = np.stack([f.code for f in frames])
    np.testing.assert_allclose(codes, offline, rtol=0, atol=1e-4)
    assert offline.std(axis=0).max() > 0.05


def test_a_session_carries_the_normalisation_from_clip_to_clip(speechlike):
    rng = np.random.default_rng(6)
    signals = [speechlike(rng, 1.5), speechlike(rng, 2.0)]
    clips = [
        (s, SR, frame_times(frame_count(s.size, SR, FPS, rounding="ceil"), FPS)) for s in signals
    ]
    rows = acoustic.session_features(clips, FPS, **ROBUST)
    local = [acoustic.acoustic_features(*c, normalise=False, **ROBUST) for c in clips]
    # (the training sessions: the normalisation without the start gate)
    joined = acoustic.RunningNorm(FPS, start_gate=False)(np.concatenate(local))
    np.testing.assert_array_equal(np.concatenate(rows), joined)
    # the second clip is not normalised as if heard alone
    assert np.abs(rows[1] - _features(signals[1], **ROBUST)).max() > 0.1
    paper = acoustic.session_features(clips, FPS, window_s=1 / 30)
    np.testing.assert_array_equal(paper[1], _features(signals[1], window_s=1 / 30))


def test_renditions_depend_only_on_seed_copy_session_and_clip():
    """The seeding scheme the robust features' determinism rests on (talkinghead.renditions):
    copy k of session j draws its voice from default_rng([seed, k, j]) and clip i its noise
    and dither from default_rng([seed, k, j, i]); nothing else moves a rendition."""
    from talkinghead import renditions
    from talkinghead.augment import apply_rendition, draw_rendition

    rng = np.random.default_rng(5)
    clips = [(0.1 * rng.standard_normal(n).astype(np.float32), SR, np.zeros(3))
             for n in (SR // 4, SR // 5)]  # fmt: skip
    ranges = {"pitch_semitones": 2.0, "snr_db": [20.0, 30.0]}
    drawn = renditions.draw_session(ranges, 3, 1, 2)
    assert drawn == draw_rendition(np.random.default_rng([3, 1, 2]), ranges)
    assert drawn == renditions.draw_session(ranges, 3, 1, 2)  # a rerun draws the same
    others = [renditions.draw_session(ranges, *key) for key in ((4, 1, 2), (3, 2, 2), (3, 1, 0))]
    assert all(o != drawn for o in others)  # seed, copy and session each move the draw
    heard = renditions.render_session(clips, drawn, 3, 1, 2)
    for i, ((signal, sr, times), (out, out_sr, out_times)) in enumerate(
        zip(clips, heard, strict=True)
    ):
        want = apply_rendition(signal, sr, drawn, np.random.default_rng([3, 1, 2, i]))
        np.testing.assert_array_equal(out, want)
        assert out_sr == sr and out_times is times
    # a clip's rendition does not depend on the clips before it in the session
    alone = renditions.render_session(clips[:1], drawn, 3, 1, 2)
    np.testing.assert_array_equal(alone[0][0], heard[0][0])
    again = renditions.render_session(clips, drawn, 3, 1, 2)
    np.testing.assert_array_equal(again[1][0], heard[1][0])


def test_rendition_keys_and_table_follow_the_outputs():
    from talkinghead import renditions

    assert renditions.rendition_keys(2, ["a1", "n3"]) == [(1, "a1"), (1, "n3"), (2, "a1"),
                                                         (2, "n3")]  # fmt: skip
    assert renditions.rendition_keys(0, ["a1"]) == []
    header = renditions.table_header().split("\t")
    assert header == ["session", "copy", "clips", "semitones", "alpha", "via_sr", "snr_db",
                      "peak_db"]  # fmt: skip
    drawn = renditions.draw_session(None, 0, 1, 0)
    row = renditions.table_row(0, 1, ["a1", "a2"], drawn).split("\t")
    assert row[:3] == ["0", "1", "a1,a2"] and len(row) == len(header)


def _noise_then_speech(speechlike, seed: int) -> np.ndarray:
    """0.5 s of a -60 dBFS white noise floor, then speech-like bursts over the same floor."""
    rng = np.random.default_rng(seed)
    speech = speechlike(rng, 2.0)
    speech = 0.3 * speech / np.abs(speech).max()
    signal = np.concatenate([np.zeros(SR // 2, np.float32), speech])
    return (signal + 1e-3 * rng.standard_normal(signal.size)).astype(np.float32)


def test_the_start_gate_keeps_a_leading_noise_floor_silent(speechlike):
    """Issue 26 item 5: a recording that opens on its noise floor (every real one) set the
    running peak with its first frame, so its leading pause passed the gate as speech."""
    signal = _noise_then_speech(speechlike, 7)
    local = _features(signal, variant="robust", normalise=False, window_s=1 / 30)
    silent = acoustic.SILENT_ROW.astype(np.float32)
    lead = int(0.45 * FPS)  # frames whose windows hold the noise floor only
    gated = acoustic.RunningNorm(FPS)(local)
    legacy = acoustic.RunningNorm(FPS, start_gate=False)(local)
    assert np.all(gated[:lead] == silent)
    assert not np.any(np.all(legacy[:lead] == silent, axis=1))  # the old start: "speech"
    speech = ~np.all(gated == silent, axis=1)
    assert speech[lead:].mean() > 0.3  # the words still pass the gate
    # the whole-signal features are the gated ones, and chunking does not change them
    np.testing.assert_array_equal(gated, _features(signal, **ROBUST))
    norm = acoustic.RunningNorm(FPS)
    pieces = [norm(local[a : a + 5]) for a in range(0, len(local), 5)]
    np.testing.assert_array_equal(np.concatenate(pieces), gated)


def test_a_noise_floor_after_a_decoders_leading_zeros_is_gated_too(speechlike):
    """30 ms of digital zeros (a decoder's priming), then the noise floor, then speech."""
    noisy = _noise_then_speech(speechlike, 9)
    signal = np.concatenate([np.zeros(int(0.03 * SR), np.float32), noisy])
    rows = _features(signal, **ROBUST)
    lead = int(0.47 * FPS)
    assert np.all(rows[:lead] == acoustic.SILENT_ROW.astype(np.float32))


def test_a_word_after_digital_silence_starts_at_most_two_frames_later(speechlike):
    rng = np.random.default_rng(8)
    signal = np.concatenate([np.zeros(SR // 2, np.float32), speechlike(rng, 2.0)])
    local = _features(signal, variant="robust", normalise=False, window_s=1 / 30)
    silent = acoustic.SILENT_ROW.astype(np.float32)
    gated = ~np.all(acoustic.RunningNorm(FPS)(local) == silent, axis=1)
    legacy = ~np.all(acoustic.RunningNorm(FPS, start_gate=False)(local) == silent, axis=1)
    assert legacy.any() and 0 <= np.argmax(gated) - np.argmax(legacy) <= 2
