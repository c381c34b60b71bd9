"""Acoustic features (paper 3.1): layout, HTK definitions, F0, odd inputs, streaming."""

import numpy as np
import pytest
import soundfile as sf

from talkinghead import acoustic as A
from talkinghead import pitch
from talkinghead.errors import InputError
from talkinghead.frames import frame_count, frame_times


def harmonic(sr, f0_of_t, dur, amp=0.3, seed=None):
    """Sum of harmonics (1/k amplitudes up to ~0.9 Nyquist) following an F0 contour in Hz."""
    t = np.arange(int(round(dur * sr))) / sr
    f = f0_of_t(t) * np.ones_like(t)
    phase = 2 * np.pi * np.cumsum(f) / sr
    n_harm = int(min(30, 0.45 * sr // f.max()))
    x = sum(np.cos(k * phase) / k for k in range(1, n_harm + 1))
    return amp * x / np.abs(x).max()


def noise(sr, dur, seed=0, amp=0.1):
    return amp * np.random.default_rng(seed).standard_normal(int(round(dur * sr)))


@pytest.mark.parametrize("sr", [8000, 16000, 44100, 48000])
def test_shape_dtype_and_row_count(sr):
    x = harmonic(sr, lambda t: 150.0, 0.7) + noise(sr, 0.7, amp=0.01)
    times = frame_times(frame_count(x.size, sr, 60, rounding="ceil"), 60)
    feats = A.acoustic_features(x, sr, times)
    assert feats.shape == (len(times), 40) == (42, 40)
    assert feats.dtype == np.float32
    assert np.all(np.isfinite(feats))
    odd_times = np.array([0.1, 0.25, 0.26, 0.69])
    assert A.acoustic_features(x, sr, odd_times).shape == (4, 40)


def test_feature_names_layout():
    names = A.FEATURE_NAMES
    assert len(names) == A.FEATURE_DIM == 40 and len(set(names)) == 40
    assert names[:12] == tuple(f"c{j}" for j in range(1, 13))
    assert names[12] == "e" and names[13] == "d_c1" and names[25] == "d_e"
    assert names[26] == "dd_c1" and names[38] == "dd_e" and names[39] == "f0"


def test_columns_are_laid_out_as_documented():
    sr = 16000
    x = harmonic(sr, lambda t: 120 + 80 * t, 1.0) * np.hanning(sr)
    times = frame_times(60, 60)
    feats = A.acoustic_features(x, sr, times).astype(np.float64)
    base = A.mfcc_energy(x, sr, times)
    d1 = A.deltas(base, 2)
    np.testing.assert_allclose(feats[:, :13], base, rtol=1e-5, atol=1e-4)
    np.testing.assert_allclose(feats[:, 13:26], d1, rtol=1e-5, atol=1e-4)
    np.testing.assert_allclose(feats[:, 26:39], A.deltas(d1, 2), rtol=1e-5, atol=1e-4)
    np.testing.assert_allclose(feats[:, 39], A.f0(x, sr, times), rtol=1e-5)
    assert np.std(feats[:, :12], axis=0).min() > 0.1  # cepstra vary with the moving spectrum


def test_deltas_match_htk_regression_by_hand():
    x = np.array([1.0, 2.0, 4.0, 7.0, 11.0])
    # denominator 2 * (1 + 4) = 10; edges replicate x[0] and x[-1]
    expected = np.array(
        [
            (1 * (2 - 1) + 2 * (4 - 1)) / 10,
            (1 * (4 - 1) + 2 * (7 - 1)) / 10,
            (1 * (7 - 2) + 2 * (11 - 1)) / 10,
            (1 * (11 - 4) + 2 * (11 - 2)) / 10,
            (1 * (11 - 7) + 2 * (11 - 4)) / 10,
        ]
    )
    np.testing.assert_allclose(A.deltas(x[:, None], 2)[:, 0], expected)
    np.testing.assert_allclose(A.deltas(x, 1), [0.5, 1.5, 2.5, 3.5, 2.0])
    ramp = np.arange(20.0)[:, None] * np.array([[0.5, -2.0]])
    np.testing.assert_allclose(A.deltas(ramp, 2)[2:-2], np.tile([0.5, -2.0], (16, 1)))
    with pytest.raises(InputError):
        A.deltas(x, 0)


def _htk_filterbank_loop(n_chans, fft_n, sr):
    """Transcription of HTK's InitFBank/Wave2FBank weights (1-based bins, no lo/hi pass)."""
    nby2 = fft_n // 2
    fres = sr / (fft_n * 700.0)

    def mel(k):
        return 1127.0 * np.log(1 + (k - 1) * fres)

    mlo, mhi = 0.0, mel(nby2 + 1)
    max_chan = n_chans + 1
    cf = [0.0] + [chan / max_chan * (mhi - mlo) + mlo for chan in range(1, max_chan + 1)]
    fb = np.zeros((n_chans, nby2 + 1))
    chan = 1
    for k in range(2, nby2 + 1):  # klo = 2, khi = nby2
        while chan <= max_chan and cf[chan] < mel(k):
            chan += 1
        lo = chan - 1
        lo_wt = (cf[lo + 1] - mel(k)) / (cf[lo + 1] - (cf[lo] if lo > 0 else mlo))
        if lo > 0:
            fb[lo - 1, k - 1] += lo_wt
        if lo < n_chans:
            fb[lo, k - 1] += 1 - lo_wt
    return fb


@pytest.mark.parametrize("sr,nfft", [(16000, 1024), (44100, 2048), (8000, 512)])
def test_filterbank_is_htks(sr, nfft):
    np.testing.assert_allclose(
        A.htk_mel_filterbank(20, nfft, sr), _htk_filterbank_loop(20, nfft, sr), atol=1e-12
    )


def test_gain_moves_energy_only():
    sr = 16000
    x = noise(sr, 1.0, amp=0.05) + harmonic(sr, lambda t: 140.0, 1.0, amp=0.1)
    times = frame_times(50, 60)
    a = A.mfcc_energy(x, sr, times)
    b = A.mfcc_energy(2 * x, sr, times)
    np.testing.assert_allclose(b[:, :12], a[:, :12], atol=1e-8)  # log gain lives in c0 only
    np.testing.assert_allclose(b[:, 12] - a[:, 12], 2 * np.log(2), atol=1e-9)


def test_energy_tracks_rms():
    sr = 16000
    t = np.arange(2 * sr) / sr
    envelope = 0.02 + 0.3 * (0.5 + 0.5 * np.sin(2 * np.pi * 0.7 * t)) ** 2
    x = envelope * np.random.default_rng(3).standard_normal(t.size)
    times = frame_times(118, 60)[1:]
    e = A.mfcc_energy(x, sr, times)[:, 12]
    n = A.window_length(sr)
    rms = np.array(
        [np.sqrt(np.mean(x[int(c * sr) - n // 2 : int(c * sr) + n // 2] ** 2)) for c in times]
    )
    slope, _ = np.polyfit(2 * np.log(rms), e, 1)
    assert np.corrcoef(e, 2 * np.log(rms))[0, 1] > 0.999
    assert 0.97 < slope < 1.03
    order = np.argsort(rms)
    assert np.all(np.diff(e[order]) > -0.05)


@pytest.mark.parametrize("sr", [8000, 44100])
@pytest.mark.parametrize("method", ["swipe", "rapt"])
def test_f0_glide_recovered_within_2_percent_and_zero_on_silence(sr, method):
    contour = lambda t: 110.0 + 150.0 * t  # noqa: E731  110 -> 260 Hz over 1 s
    x = harmonic(sr, contour, 1.0)
    x[int(0.6 * sr) : int(0.75 * sr)] = 0.0
    times = frame_times(60, 60)
    z = A.f0(x, sr, times, method=method)
    voiced = (times > 0.05) & (times < 0.93) & ((times < 0.56) | (times > 0.79))
    rel = np.abs(z[voiced] - contour(times[voiced])) / contour(times[voiced])
    assert rel.max() < 0.02
    silent = (times > 0.63) & (times < 0.72)
    assert silent.sum() >= 4 and np.all(z[silent] == 0)


def test_f0_step_is_aligned_to_frame_times():
    # A pitch step at exactly 0.5 s: frames centred just before/after it (0.4917 s, 0.5083 s)
    # must take the old/new pitch; a one-frame shift would put 130 where 210 belongs.
    sr = 44100
    step = lambda t: np.where(t < 0.5, 130.0, 210.0)  # noqa: E731
    x = harmonic(sr, step, 1.0)
    times = frame_times(60, 60)
    z = A.f0(x, sr, times)
    rel = np.abs(z - step(times)) / step(times)
    assert rel.max() < 0.02


def test_f0_log_interp_mode():
    sr = 16000
    x = harmonic(sr, lambda t: 100.0 + 100 * t, 1.0)
    x[int(0.4 * sr) : int(0.6 * sr)] = 0.0
    times = frame_times(60, 60)
    raw = A.f0(x, sr, times)
    lg = A.f0(x, sr, times, mode="log_interp")
    v = raw > 0
    assert (~v).sum() >= 8
    np.testing.assert_allclose(lg[v], np.log(raw[v]))
    gap = np.nonzero(~v[5:-5])[0] + 5
    before, after = np.log(raw[gap[0] - 1]), np.log(raw[gap[-1] + 1])
    assert np.all((lg[gap] > before) & (lg[gap] < after))  # interpolated, rising
    assert np.all(pitch.log_interp(np.zeros(5), 60.0) == np.log(60.0))
    with pytest.raises(InputError):
        A.f0(x, sr, times, mode="lf0")
    with pytest.raises(InputError):
        A.f0(x, sr, times, method="yin")


def test_silence_quiet_and_clipped_audio_are_finite():
    sr = 44100
    times = frame_times(30, 60)
    silence = np.zeros(sr // 2)
    f_sil = A.acoustic_features(silence, sr, times)
    assert np.all(np.isfinite(f_sil)) and np.all(f_sil[:, 39] == 0)
    assert np.all(f_sil[:, :12] == 0) and np.all(f_sil[:, 12] == 0)  # HTK-style floors
    quiet = 1e-6 * noise(sr, 0.5, amp=1.0)
    assert np.all(np.isfinite(A.acoustic_features(quiet, sr, times)))
    clipped = np.clip(10 * harmonic(sr, lambda t: 150.0, 0.5), -1, 1)
    f_clip = A.acoustic_features(clipped, sr, times)
    assert np.all(np.isfinite(f_clip))
    assert np.median(f_clip[5:-5, 39]) == pytest.approx(150, rel=0.02)


@pytest.mark.parametrize(
    "signal, times, message",
    [
        (np.zeros(160), frame_times(1, 60), "shorter than one"),
        (np.full(16000, np.nan), frame_times(5, 60), "NaN"),
        (np.zeros(16000), np.array([[0.1]]), "frame_times must be a finite 1-D array"),
    ],
    ids=["shorter than a window", "NaN samples", "2-D frame times"],
)
def test_bad_inputs_raise_input_error(signal, times, message):
    with pytest.raises(InputError, match=message):
        A.acoustic_features(signal, 16000, times)


def test_stereo_is_averaged():
    sr = 16000
    stereo = np.stack([noise(sr, 0.5), noise(sr, 0.5, seed=1)], axis=1)
    times = frame_times(10, 60)
    np.testing.assert_allclose(
        A.acoustic_features(stereo, sr, times),
        A.acoustic_features(stereo.mean(1), sr, times),
        rtol=1e-5,
        atol=1e-4,
    )


def test_from_file_stereo_rates_and_tiny_file(tmp_path):
    sr = 48000
    left = harmonic(sr, lambda t: 180.0, 0.8)
    stereo = np.stack([left, 0.5 * left], axis=1)
    sf.write(tmp_path / "st.wav", stereo, sr, subtype="FLOAT")
    feats = A.acoustic_features_from_file(tmp_path / "st.wav", fps=60)
    assert feats.shape == (48, 40)
    mono = A.acoustic_features(0.75 * left, sr, frame_times(48, 60))
    np.testing.assert_allclose(feats, mono, rtol=1e-4, atol=1e-3)
    sf.write(tmp_path / "r8k.wav", harmonic(8000, lambda t: 180.0, 0.5), 8000)
    assert A.acoustic_features_from_file(tmp_path / "r8k.wav", fps=25).shape == (13, 40)
    sf.write(tmp_path / "tiny.wav", np.zeros(441), 44100)  # 10 ms
    with pytest.raises(InputError, match="tiny.wav"):
        A.acoustic_features_from_file(tmp_path / "tiny.wav")
    with pytest.raises(InputError, match="missing.wav"):
        A.acoustic_features_from_file(tmp_path / "missing.wav")


def test_chunk_with_context_reproduces_offline_values():
    sr, fps = 44100, 60
    x = harmonic(sr, lambda t: 120 + 60 * np.sin(3 * t), 2.0) * (
        1 + np.sin(5 * np.arange(2 * sr) / sr)
    )
    x += noise(sr, 2.0, amp=0.02)
    times = frame_times(frame_count(x.size, sr, fps, rounding="ceil"), fps)
    offline = A.acoustic_features(x, sr, times)[:, :39]
    ctx = A.lookahead_frames(2)
    assert ctx == 4
    first, last = 40, 80  # frames to reproduce
    lo_f, hi_f = first - ctx, last + ctx  # frames the chunk computes
    half = A.window_length(sr) // 2 + 1
    s0 = int(np.floor(times[lo_f] * sr)) - half
    s1 = int(np.ceil(times[hi_f - 1] * sr)) + half
    chunk = A.acoustic_features(x[s0:s1], sr, times[lo_f:hi_f] - s0 / sr)[:, :39]
    np.testing.assert_allclose(chunk[ctx:-ctx], offline[first:last], rtol=1e-5, atol=1e-4)
    # with one frame less context the Δ² columns differ: the look-ahead is really needed
    short = A.acoustic_features(x[s0:s1], sr, times[lo_f : hi_f - 1] - s0 / sr)[:, :39]
    assert not np.allclose(short[ctx : last - lo_f], offline[first:last], atol=1e-3)


def test_acoustic_settings_are_one_record():
    """AcousticSettings: the defaults are the paper's, the config maps onto it (unknown keys
    refused), as_dict round-trips, and the feature functions take it or keywords alike."""
    from talkinghead.acoustic_settings import AcousticSettings

    s = AcousticSettings()
    assert (s.window_s, s.n_filters, s.f0_min, s.f0_max, s.variant) == (
        1 / 30,
        20,
        60.0,
        400.0,
        "paper",
    )
    config = {"preemphasis": 0.97, "f0_method": "rapt", "f0_mode": "log_interp", "nfft": None}
    r = AcousticSettings.from_config(config, window_s=0.025)
    assert r.f0_method == "rapt" and r.window_s == 0.025 and r.nfft is None
    assert AcousticSettings.from_config(r.as_dict()) == r
    with pytest.raises(InputError, match="unknown key"):
        AcousticSettings.from_config({"f0_hop": 0.01})
    assert AcousticSettings.from_config({"f0_hop": 0.01}, strict=False) == s
    sr = 16000
    x = np.random.default_rng(0).standard_normal(sr).astype(np.float32) * 0.1
    t = frame_times(frame_count(x.size, sr, 60.0, rounding="ceil"), 60.0)
    by_keywords = A.acoustic_features(
        x, sr, t, f0_method="rapt", f0_mode="log_interp", window_s=0.025
    )
    np.testing.assert_array_equal(A.acoustic_features(x, sr, t, r), by_keywords)
    np.testing.assert_array_equal(A.acoustic_features(x, sr, t, r.as_dict()), by_keywords)
    np.testing.assert_array_equal(
        A.mfcc_energy(x, sr, t, r), A.mfcc_energy(x, sr, t, window_s=0.025)
    )
    with pytest.raises(TypeError, match="f0_hop"):
        A.acoustic_features(x, sr, t, f0_hop=0.01)
    with pytest.raises(TypeError, match="delta_window"):
        A.mfcc_energy(x, sr, t, delta_window=3)


def test_the_corpus_measures_f0_through_the_one_f0_path():
    """synthetic.corpus.measure_f0 is pitch.f0_track + f0_at (16-bit scale, nearest frame),
    with the numbers of the formula it replaced (SWIPE' on the 16-bit-scaled 16 kHz copy,
    the nearest 5 ms frame)."""
    import pysptk

    from talkinghead.audio import resample
    from talkinghead.simulated.corpus import measure_f0

    sr = 44100
    n = int(1.2 * sr)
    t = np.arange(n) / sr
    glide = 120.0 + 60.0 * t
    x = (0.3 * np.sin(2 * np.pi * np.cumsum(glide) / sr)).astype(np.float32)
    x[: sr // 4] = 0.0
    times = frame_times(frame_count(n, sr, 60.0, rounding="ceil"), 60.0)
    x16 = resample(x, sr, 16000).astype(np.float64) * 32768.0
    track = pysptk.swipe(x16, fs=16000, hopsize=80, min=60.0, max=400.0, threshold=0.3, otype="f0")
    expected = track[np.clip(np.round(times * 16000 / 80).astype(int), 0, track.size - 1)]
    measured = measure_f0(x, sr, times)
    np.testing.assert_array_equal(measured, expected)
    assert np.all(measured[times < 0.2] == 0) and np.median(measured[times > 0.5]) > 100


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_resample_keeps_scipys_output_with_its_filter_designed_once(dtype):
    from math import gcd

    from scipy.signal import resample_poly

    from talkinghead.audio import resample

    x = np.random.default_rng(3).standard_normal(4411).astype(dtype)
    for sr_in, sr_out in ((44100, 16000), (8000, 16000), (48000, 16000), (16000, 22050)):
        g = gcd(sr_in, sr_out)
        expected = resample_poly(x, sr_out // g, sr_in // g).astype(np.float32)
        for _ in range(2):  # the second call uses the cached filter
            assert resample(x, sr_in, sr_out).tobytes() == expected.tobytes()
    ints = (x * 1000).astype(np.int16)  # integer input: scipy's own path
    assert resample(ints, 8000, 16000).shape == (8822,)
