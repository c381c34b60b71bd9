"""Acoustic input features of the proposed method (paper section 3.1): 40 dims per video frame.

One feature row per video frame. Row ``i`` is computed from the 33.3 ms window centred on the
frame's time stamp ``t_i = (i + 0.5) / fps`` (zero-padded at the signal edges), so at 60 fps the
windows overlap by half (stride 16.7 ms), as in the paper. The row is

    (c; e; Δc; Δe; Δ²c; Δ²e; z)   = 12 + 1 + 12 + 1 + 12 + 1 + 1 = 40 dims

with ``c`` the mel-frequency cepstral coefficients c1..c12, ``e`` the log energy, ``Δ``/``Δ²``
their first and second regression coefficients over neighbouring frames and ``z`` the F0 (see
:data:`FEATURE_NAMES` for the exact column order).

MFCC and energy follow HTK's definition (the paper used HTK's HCopy; HTK itself is not
redistributable, so the computation is written here with numpy, reusing the cepstral lifter of
``python_speech_features``). Settings given by the paper: pre-emphasis 0.97, 20 mel channels,
12 cepstra with energy separate (HTK's ``MFCC_E_D_A``). HTK defaults the paper leaves implicit and
that are used here: Hamming window, cepstral liftering 22 (``CEPLIFTER``), delta and acceleration
windows 2 (``DELTAWINDOW``/``ACCWINDOW``), raw log energy (``RAWENERGY = T``), magnitude rather
than power spectrum in the filterbank (``USEPOWER = F``), no DC removal (``ZMEANSOURCE = F``),
mel filterbank over 0 Hz..Nyquist.

Per frame, exactly as HTK does it:

1. samples scaled to the 16-bit integer range (x 32768), since HTK reads integer samples and its
   floors below assume that scale;
2. energy ``e = log(sum s_n^2)`` of the raw frame, before pre-emphasis and windowing;
3. pre-emphasis within the frame: ``s_n -= k s_{n-1}`` and ``s_0 *= 1 - k`` (HTK's per-frame form;
   it also makes each frame independent of samples outside its window);
4. Hamming window ``0.54 - 0.46 cos(2 pi n / (N - 1))``;
5. FFT of length ``nfft`` (HTK: the next power of two >= N; 2048 at 44.1 kHz) and magnitude;
6. HTK's mel filterbank: ``mel(f) = 1127 ln(1 + f / 700)``, channel centres equally spaced in mel,
   triangles that are linear *in mel* (not in FFT bins), the DC and Nyquist bins left out;
   outputs floored at 1.0 (HTK's ``melfloor``) then logged;
7. DCT ``c_j = sqrt(2/M) sum_m f_m cos(pi j (m - 0.5) / M)``, j = 1..12;
8. lifter ``c_j *= 1 + L/2 sin(pi j / L)``, L = 22.

Differences from HTK's own output, all deliberate:

- Framing: HTK's frame k covers samples ``[k*step, k*step + N)`` starting at the first sample and
  drops a trailing partial frame; here frames are centred on the video frame times (shared time
  convention) and zero-padded at both ends, so there is exactly one row per video frame.
  N = round(window_s * sr) samples (HTK truncates the window to whole samples too).
- Energy: HTK's default ``ENORMALISE = T`` rescales log energy per utterance relative to its
  maximum (``1 - (Emax - e) * ESCALE``, silence floor 50 dB). That needs the whole utterance and
  so breaks streaming; energy is left un-normalised here (the caller standardises every dimension
  with training-set statistics anyway). HTK returns ``LZERO = -1e10`` for a frame of digital
  silence; here the energy sum is floored at 1.0 (one LSB squared), so ``e >= 0`` and finite.
- Deltas at the utterance edges replicate the first/last frame, as HTK does offline; frame rate is
  the video frame rate (HTK's ``TARGETRATE`` would be set to 166000 for the same result).
- ``python_speech_features.mfcc`` itself is not used: it pre-emphasises the whole signal, uses
  the power spectrum scaled by 1/nfft, computes energy after pre-emphasis, builds triangles in FFT
  bin units, floors at machine epsilon and replaces c0 by energy -- each of those differs from
  HTK, hence the explicit steps above.

F0 comes from SPTK (paper's choice) via ``pysptk`` (SWIPE' by default, or RAPT), computed at a
5 ms hop on the signal resampled to 16 kHz (kept at its own rate when lower) and sampled at the
frame times: linear interpolation between the two neighbouring F0 frames when both are voiced,
otherwise the nearer frame's value (so unvoiced stays exactly 0). ``f0_mode="raw"``: F0 in Hz,
0 where unvoiced; ``f0_mode="log_interp"``: natural-log F0 interpolated linearly across unvoiced
stretches (held constant before the first and after the last voiced frame; ``log(f0_min)`` when
the clip has no voiced frame at all).

Streaming. MFCC and energy of a frame depend only on the samples inside its window, so a chunk
reproduces the offline values exactly when its signal contains every window it needs.
Δ at frame t needs frames t-2..t+2 and Δ² needs Δ at t-2..t+2, so a frame's 40-dim row is final
once :func:`lookahead_frames` (``2 * delta_window`` = 4) later frames exist, plus half a window
(16.7 ms) of samples beyond the last of them; the same amount of left context is needed.
At 60 fps that is 4 * 16.7 + 16.7 = 83 ms of look-ahead. F0 is not strictly local: SWIPE' uses
windows up to several periods of ``f0_min`` and RAPT a dynamic programme over the whole signal,
so streamed F0 only approximates the offline values.

Robust feature set (``variant="robust"``; the paper's exact features are ``variant="paper"``,
the default). The same 40 columns, made independent of the recording path:

- MFCC band 0 Hz..:data:`ROBUST_HIGH_HZ` (7.6 kHz) instead of 0..Nyquist: every common recording
  keeps it (16 kHz files, whose resampler rolls off just below 8 kHz, and an 8 kHz low-pass), so
  the upper cepstra no longer depend on the source's bandwidth;
- a power floor :data:`ROBUST_FLOOR_DBFS` (-90 dBFS, 1.0 LSB of 16-bit audio): energy is the
  log *mean* square of the frame (rate-independent) floored at the floor's power, and each mel
  channel is the channel's mean magnitude, divided by the window's RMS gain, floored at the same
  level (times the channel's pre-emphasis gain where that exceeds 1: high channels at low
  rates). Digital silence and +-1 LSB triangular dither, quantised (16-bit: 0.5 LSB RMS, under
  half the floor in every channel, averaged over the channel's FFT bins) then give the identical
  frame. (-75 dBFS was tried first: speech 20 dB quieter lost its weak channels to it, measured
  with benchmarks/bench_invariance.py);
- causal running normalisation (:class:`RunningNorm`, applied after the deltas, so the local rows
  stay exact in blocks and streams): cepstra and their deltas by a running mean and variance of
  the speech frames (cepstral mean/variance normalisation), energy relative to the running mean
  level of the speech frames (clipped :data:`ROBUST_LEVEL_RANGE_DB` below it, so silence is the same
  at any recording level), F0 in semitones relative to the running median of the voiced frames
  (:data:`UNVOICED_ST` where unvoiced). Speech frames: within :data:`ROBUST_SPEECH_RANGE_DB`
  of a running peak level (relative, so the same frames at any recording level) and just above
  the floor; every other frame (pauses, hiss, dither, digital silence) is the one fixed
  :data:`SILENT_ROW` -- a noise gate in the feature domain, so a pause looks the same whatever
  the recording's noise floor. Row t uses rows 0..t only.
- the start of a recording (``RunningNorm(start_gate=True)``, what synthesis and streaming
  use): the running peak starts at the first frame's level, so a recording that opens on a
  noise floor above the power floor (room noise, hiss: every real recording) would pass the
  gate with its leading pause, normalised as speech at the running level; the start gate
  keeps every frame silent until one rises :data:`ROBUST_START_RISE_DB` above the quietest
  frame above the floor so far (the first word), then the gate above takes over. Frames at
  the floor (digital silence, dither: a decoder's leading zeros) do not count as the quietest,
  so a noise floor after them is gated too; a word straight after digital silence starts a
  frame or two later (its onset frames within the rise of its first one). The workflow's training
  sessions (:func:`session_features`) run without it (``start_gate=False``), so the trained
  networks' features are unchanged; it matters only at the start of a recording.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Mapping

import numpy as np
from python_speech_features.base import lifter as _pspf_lifter

from talkinghead.acoustic_settings import DEFAULT_SETTINGS, AcousticSettings
from talkinghead.audio import INT16_SCALE, load_audio, to_mono
from talkinghead.errors import InputError
from talkinghead.frames import frame_count
from talkinghead.frames import frame_times as _frame_times
from talkinghead.pitch import F0_HOP_S, check_f0_settings, f0_at, f0_track

N_CEPS = 12
FEATURE_DIM = 40
#: Settings :func:`mfcc_energy` takes from an :class:`AcousticSettings` (or as keywords).
MFCC_KEYS = ("window_s", "preemphasis", "n_filters", "n_ceps", "lifter", "nfft")
#: Feature sets: the paper's (HTK's MFCC_E_D_A + raw F0) and the recording-path-robust one.
VARIANTS = ("paper", "robust")
#: Robust set: upper edge of the mel filterbank, Hz (below the 8 kHz Nyquist rate of 16 kHz audio).
ROBUST_HIGH_HZ = 7600.0
#: Robust set: power floor of energy and mel channels, dB relative to full scale (RMS 1.0).
ROBUST_FLOOR_DBFS = -90.0
#: Robust set: energy is clipped this many dB below the running speech level.
ROBUST_LEVEL_RANGE_DB = 25.0
#: Robust set: a frame counts as speech (updates the running statistics, may be voiced) when
#: it is within this many dB of the running peak level and :data:`ROBUST_ABOVE_FLOOR_DB` above
#: the floor; the peak level decays by :data:`ROBUST_PEAK_DECAY_DB_S` per second.
ROBUST_SPEECH_RANGE_DB = 30.0
ROBUST_ABOVE_FLOOR_DB = 3.0
ROBUST_PEAK_DECAY_DB_S = 1.0
#: Robust set, start of a recording (:class:`RunningNorm` ``start_gate``): no frame is speech
#: until one lies this many dB above the quietest frame above the floor so far (the noise
#: floor before the first word would otherwise set the running peak and pass the gate as
#: speech).
ROBUST_START_RISE_DB = 10.0
#: Robust set: time constant of the running mean and variance, s (cumulative until then).
ROBUST_TIME_CONSTANT_S = 10.0
#: Robust set: voiced frames whose F0 median is the speaker reference, in seconds of voicing.
ROBUST_F0_MEMORY_S = 5.0
#: Robust set: variance floor of the cepstral normalisation (HTK cepstral units squared).
ROBUST_VAR_FLOOR = 1.0
#: Robust set: F0 column of an unvoiced frame, semitones (voiced frames are clipped to
#: ``[UNVOICED_ST + 2, 24]`` semitones around the speaker's median).
UNVOICED_ST = -12.0
#: Robust set: the row of every frame that is not speech (a pause, hiss, dither, digital
#: silence): cepstra at their running mean, energy at the bottom of its range, no deltas,
#: unvoiced.
SILENT_ROW = np.zeros(FEATURE_DIM)
SILENT_ROW[12] = -ROBUST_LEVEL_RANGE_DB * np.log(10.0) / 10.0
SILENT_ROW[39] = UNVOICED_ST
SILENT_ROW.setflags(write=False)


def _names() -> list[str]:
    c = [f"c{j}" for j in range(1, N_CEPS + 1)]
    return c + ["e"] + [f"d_{n}" for n in c] + ["d_e"] + [f"dd_{n}" for n in c] + ["dd_e"] + ["f0"]


#: Column names of :func:`acoustic_features` rows: c1..c12 (0-11), e (12), d_c1..d_c12 (13-24),
#: d_e (25), dd_c1..dd_c12 (26-37), dd_e (38), f0 (39).
FEATURE_NAMES: tuple[str, ...] = tuple(_names())


def lookahead_frames(delta_window: int = 2) -> int:
    """Frames after frame t that its Δ and Δ² need (``2 * delta_window``); add half a window."""
    return 2 * int(delta_window)


def window_length(sr: int, window_s: float = 1 / 30) -> int:
    """Analysis window length in samples: ``round(window_s * sr)``."""
    return int(round(window_s * sr))


def _check_signal(signal: np.ndarray, sr: int, window_s: float) -> np.ndarray:
    if not isinstance(sr, int | np.integer) or sr <= 0:
        raise InputError(f"sample rate must be a positive integer, got {sr!r}")
    signal = np.asarray(signal)
    if signal.ndim == 2:
        signal = to_mono(signal)
    if signal.ndim != 1:
        raise InputError(f"signal must be (samples,) or (samples, channels), got {signal.shape}")
    signal = signal.astype(np.float64)
    if not np.all(np.isfinite(signal)):
        raise InputError("signal contains NaN or infinite samples")
    n_win = window_length(sr, window_s)
    if n_win < 2:
        raise InputError(f"window of {window_s * 1000:.1f} ms is under 2 samples at {sr} Hz")
    if signal.size < n_win:
        raise InputError(
            f"audio is {signal.size / sr * 1000:.1f} ms long, shorter than one "
            f"{window_s * 1000:.1f} ms analysis window"
        )
    return signal


def _check_times(frame_times: np.ndarray) -> np.ndarray:
    t = np.asarray(frame_times, dtype=np.float64)
    if t.ndim != 1 or not np.all(np.isfinite(t)):
        raise InputError(f"frame_times must be a finite 1-D array, got shape {t.shape}")
    return t


def frame_signal(signal: np.ndarray, sr: int, frame_times: np.ndarray, n_win: int) -> np.ndarray:
    """Windows of ``n_win`` samples centred on ``frame_times``, zero-padded: ``(F, n_win)``.

    Frame i starts at sample ``floor(t_i * sr - n_win / 2 + 0.5)``.
    """
    t = _check_times(frame_times)
    starts = np.floor(t * sr - n_win / 2 + 0.5 + 1e-6).astype(np.int64)
    if t.size == 0:
        return np.zeros((0, n_win))
    lo = min(0, int(starts.min()))
    hi = max(signal.size, int(starts.max()) + n_win)
    padded = np.zeros(hi - lo)
    padded[-lo : -lo + signal.size] = signal
    idx = (starts - lo)[:, None] + np.arange(n_win)[None, :]
    return padded[idx]


def htk_mel_filterbank(
    n_filters: int, nfft: int, sr: int, low_freq: float = 0.0, high_freq: float | None = None
) -> np.ndarray:
    """HTK's mel filterbank as a matrix ``(n_filters, nfft // 2 + 1)`` over rFFT bins.

    Channel centres equally spaced on ``1127 ln(1 + f/700)`` between ``low_freq`` and
    ``high_freq`` (default Nyquist); each bin's weight is linear in mel between the two centres
    around it; bins outside ``[low, high]``, DC and the Nyquist bin get weight 0 (HTK's
    ``klo = 2``, ``khi = N/2`` in 1-based bins).
    """
    high_freq = sr / 2 if high_freq is None else float(high_freq)
    if not 0 <= low_freq < high_freq <= sr / 2:
        raise InputError(f"mel filterbank range {low_freq}..{high_freq} Hz invalid at {sr} Hz")
    half = nfft // 2
    bins = np.arange(half + 1)
    mel = 1127.0 * np.log1p(bins * sr / nfft / 700.0)
    mlo = 1127.0 * np.log1p(low_freq / 700.0)
    mhi = 1127.0 * np.log1p(high_freq / 700.0)
    edges = mlo + (mhi - mlo) * np.arange(n_filters + 2) / (n_filters + 1)
    lo, ce, hi = edges[:-2, None], edges[1:-1, None], edges[2:, None]
    up = (mel[None, :] - lo) / (ce - lo)
    down = (hi - mel[None, :]) / (hi - ce)
    fb = np.clip(np.minimum(up, down), 0.0, None)
    k_lo = 1 if low_freq == 0 else int(low_freq * nfft / sr + 1.5)
    k_hi = half - 1 if high_freq >= sr / 2 else min(int(high_freq * nfft / sr - 0.5), half - 1)
    keep = (bins >= k_lo) & (bins <= k_hi)
    fb[:, ~keep] = 0.0
    return fb


def _dct_matrix(n_ceps: int, n_filters: int) -> np.ndarray:
    j = np.arange(1, n_ceps + 1)[:, None]
    m = np.arange(1, n_filters + 1)[None, :]
    return np.sqrt(2.0 / n_filters) * np.cos(np.pi * j * (m - 0.5) / n_filters)


@functools.lru_cache(maxsize=16)
def _mfcc_tables(n_filters, nfft, sr, low_freq, high_freq, n_ceps, n_win):
    """Filterbank, DCT matrix and Hamming window of one setting (cached: the streaming mode
    computes a few rows at a time)."""
    tables = (
        htk_mel_filterbank(n_filters, nfft, sr, low_freq, high_freq),
        _dct_matrix(n_ceps, n_filters),
        np.hamming(n_win),
    )
    for table in tables:
        table.setflags(write=False)
    return tables


def _emphasis_gain(fb: np.ndarray, nfft: int, preemphasis: float) -> np.ndarray:
    """Per mel channel: the pre-emphasis filter's RMS magnitude gain over the channel's weights,
    at least 1: ``(n_filters,)``."""
    omega = 2 * np.pi * np.arange(fb.shape[1]) / nfft
    response = np.abs(1.0 - preemphasis * np.exp(-1j * omega)) ** 2
    mean = (fb @ response) / np.maximum(fb.sum(axis=1), 1e-12)
    return np.maximum(np.sqrt(mean), 1.0)


def _settings(settings, overrides: dict, allowed, where: str) -> AcousticSettings:
    """``settings`` (:class:`AcousticSettings`, a mapping, or None) with keyword overrides;
    a keyword that is not one of ``allowed`` is a TypeError, as for any function."""
    unknown = sorted(set(overrides) - set(allowed))
    if unknown:
        raise TypeError(f"{where}() got unexpected keyword argument(s) {', '.join(unknown)}")
    s = AcousticSettings.coerce(settings)
    return s.replace(**overrides) if overrides else s


def mfcc_energy(
    signal: np.ndarray,
    sr: int,
    frame_times: np.ndarray,
    settings: AcousticSettings | Mapping | None = None,
    *,
    low_freq: float = 0.0,
    high_freq: float | None = None,
    floor_dbfs: float | None = None,
    block: int = 2048,
    **overrides,
) -> np.ndarray:
    """HTK-style MFCC c1..c{n_ceps} and raw log energy: ``(F, n_ceps + 1)`` float64.

    Column ``n_ceps`` is the log energy (natural log of the sum of squared 16-bit-scaled samples
    of the raw frame). See the module docstring for the steps and the differences from HTK.
    ``settings`` (:class:`AcousticSettings`, default the paper's) gives the window, pre-emphasis,
    mel channels, cepstra, lifter and FFT length; keyword ``overrides`` (any of
    :data:`MFCC_KEYS`, e.g. ``window_s=0.025``) replace single settings.
    ``floor_dbfs`` (the robust set): energy is the log mean square instead, each mel channel its
    mean magnitude over the window's RMS gain, both floored at ``floor_dbfs`` dB full scale.
    """
    s = _settings(settings, overrides, MFCC_KEYS, "mfcc_energy")
    window_s, preemphasis, n_filters, n_ceps = s.window_s, s.preemphasis, s.n_filters, s.n_ceps
    lifter, nfft = s.lifter, s.nfft
    signal = _check_signal(signal, sr, window_s)
    t = _check_times(frame_times)
    n_win = window_length(sr, window_s)
    if nfft is None:
        nfft = 1 << int(np.ceil(np.log2(n_win)))
    if nfft < n_win:
        raise InputError(f"nfft={nfft} is shorter than the window ({n_win} samples at {sr} Hz)")
    if n_ceps >= n_filters:
        raise InputError(f"n_ceps={n_ceps} must be below n_filters={n_filters}")
    fb, dct, window = _mfcc_tables(n_filters, nfft, sr, low_freq, high_freq, n_ceps, n_win)
    x = signal * INT16_SCALE
    out = np.empty((t.size, n_ceps + 1))
    for b0 in range(0, t.size, block):
        frames = frame_signal(x, sr, t[b0 : b0 + block], n_win)
        emph = frames.copy()
        emph[:, 1:] -= preemphasis * frames[:, :-1]
        emph[:, 0] *= 1.0 - preemphasis
        mag = np.abs(np.fft.rfft(emph * window, n=nfft, axis=1))
        if floor_dbfs is None:
            energy = np.log(np.maximum(np.sum(frames**2, axis=1), 1.0))
            logfb = np.log(np.maximum(mag @ fb.T, 1.0))
        else:
            floor = INT16_SCALE * 10.0 ** (floor_dbfs / 20.0)  # RMS in 16-bit units
            energy = np.log(np.maximum(np.mean(frames**2, axis=1), floor**2))
            # white noise of RMS 1 gives about 0.89 in every channel (Rayleigh mean), times
            # the pre-emphasis gain; the floor rises with that gain where it exceeds 1
            gain = np.maximum(fb.sum(axis=1), 1e-12) * np.sqrt(np.sum(window**2))
            logfb = np.log(
                np.maximum((mag @ fb.T) / gain, floor * _emphasis_gain(fb, nfft, preemphasis))
            )
        ceps = logfb @ dct.T
        # python_speech_features' lifter indexes from c0; prepend a dummy c0 column.
        ceps = _pspf_lifter(np.hstack([np.zeros((len(ceps), 1)), ceps]), lifter)[:, 1:]
        out[b0 : b0 + block, :n_ceps] = ceps
        out[b0 : b0 + block, n_ceps] = energy
    return out


def deltas(x: np.ndarray, window: int = 2) -> np.ndarray:
    """HTK regression coefficients along axis 0, same shape as ``x``.

    ``d_t = sum_{k=1..W} k (x_{t+k} - x_{t-k}) / (2 sum_{k=1..W} k^2)``, with the first and last
    rows replicated beyond the edges.
    """
    x = np.asarray(x, dtype=np.float64)
    if window < 1:
        raise InputError(f"delta window must be >= 1, got {window}")
    if x.shape[0] == 0:
        return x.copy()
    n = x.shape[0]
    pad = np.concatenate([np.repeat(x[:1], window, axis=0), x, np.repeat(x[-1:], window, axis=0)])
    num = np.zeros_like(x)
    for k in range(1, window + 1):
        num += k * (pad[window + k : window + k + n] - pad[window - k : window - k + n])
    return num / (2.0 * sum(k * k for k in range(1, window + 1)))


def f0(
    signal: np.ndarray,
    sr: int,
    frame_times: np.ndarray,
    *,
    method: str = DEFAULT_SETTINGS.f0_method,
    f0_min: float = DEFAULT_SETTINGS.f0_min,
    f0_max: float = DEFAULT_SETTINGS.f0_max,
    mode: str = DEFAULT_SETTINGS.f0_mode,
    hop_s: float = F0_HOP_S,
    window_s: float = DEFAULT_SETTINGS.window_s,
    impl: str = "sptk",
) -> np.ndarray:
    """F0 at ``frame_times``: ``(F,)`` float64, Hz with 0 unvoiced (``mode="raw"``) or
    interpolated natural-log F0 (``mode="log_interp"``). ``method``: "swipe" or "rapt";
    ``impl``: SWIPE' from SPTK or from :mod:`talkinghead.swipe`
    (:func:`talkinghead.pitch.f0_track`)."""
    check_f0_settings(sr, method, mode, f0_min, f0_max)
    signal = _check_signal(signal, sr, window_s)
    t = _check_times(frame_times)
    track, period = f0_track(
        signal, sr, method=method, f0_min=f0_min, f0_max=f0_max, hop_s=hop_s, impl=impl
    )
    return f0_at(track, period, t, mode, f0_min)


def check_variant(variant: str) -> None:
    """Raise :class:`InputError` unless ``variant`` is one of :data:`VARIANTS`."""
    if variant not in VARIANTS:
        raise InputError(f"acoustic feature variant must be one of {VARIANTS}, got {variant!r}")


class RunningNorm:
    """Causal running normalisation of robust feature rows (module docstring), carried across
    calls: ``norm(rows)`` maps local rows ``(F, 40)`` (from ``acoustic_features(...,
    variant="robust", normalise=False)``, F0 in Hz) to normalised rows, row by row, each from
    the statistics of the rows before it and itself. Feeding a sequence in pieces gives the
    same rows as feeding it whole (the streaming mode relies on it). ``start_gate`` (module
    docstring): no frame is speech before the first one :data:`ROBUST_START_RISE_DB` above
    the quietest frame above the floor so far; without it, the first frame above the floor
    starts the statistics.
    """

    def __init__(self, fps: float = 60.0, start_gate: bool = True):
        if not fps > 0:
            raise InputError(f"RunningNorm: fps must be positive, got {fps!r}")
        self.max_count = max(1.0, ROBUST_TIME_CONSTANT_S * float(fps))
        self.f0_memory = max(1, int(round(ROBUST_F0_MEMORY_S * float(fps))))
        db = np.log(10.0) / 10.0  # natural-log power units per dB
        floor = INT16_SCALE * 10.0 ** (ROBUST_FLOOR_DBFS / 20.0)
        self.above_floor = np.log(floor**2) + ROBUST_ABOVE_FLOOR_DB * db
        self.speech_range = ROBUST_SPEECH_RANGE_DB * db
        self.decay = ROBUST_PEAK_DECAY_DB_S * db / float(fps)
        self.level_range = ROBUST_LEVEL_RANGE_DB * db
        self.start_rise = ROBUST_START_RISE_DB * db
        self.start_gate = bool(start_gate)
        self.started = False  # a frame has counted as speech
        self.quietest = np.inf  # lowest energy before that
        self.peak = -np.inf
        self.count = 0.0
        self.mean = np.zeros(N_CEPS + 1)  # c1..c12 and e
        self.var = np.zeros(N_CEPS)
        self.voiced: list[float] = []

    def __call__(self, rows: np.ndarray) -> np.ndarray:
        rows = np.asarray(rows, dtype=np.float64)
        if rows.ndim != 2 or rows.shape[1] != FEATURE_DIM:
            raise InputError(f"RunningNorm: rows must be (F, {FEATURE_DIM}), got {rows.shape}")
        out = np.empty_like(rows)
        n = N_CEPS
        for i, row in enumerate(rows):
            e = row[n]
            self.peak = max(e, self.peak - self.decay)
            speech = e > self.above_floor and e > self.peak - self.speech_range
            if not self.started:
                if e > self.above_floor:  # (digital silence and dither do not count)
                    self.quietest = min(self.quietest, e)
                if self.start_gate and e < self.quietest + self.start_rise:
                    speech = False
                self.started = speech
            if speech:
                self.count = min(self.count + 1.0, self.max_count)
                alpha = 1.0 / self.count
                diff = row[: n + 1] - self.mean
                self.mean += alpha * diff
                self.var += alpha * ((1.0 - alpha) * diff[:n] ** 2 - self.var)
            if not speech:  # pauses, hiss, dither, digital silence: one fixed row
                out[i] = SILENT_ROW
                continue
            scale = 1.0 / np.sqrt(self.var + ROBUST_VAR_FLOOR)
            out[i, :n] = (row[:n] - self.mean[:n]) * scale
            out[i, n] = max(e - self.mean[n], -self.level_range)
            out[i, n + 1 : 2 * n + 1] = row[n + 1 : 2 * n + 1] * scale
            out[i, 2 * n + 1] = row[2 * n + 1]
            out[i, 2 * n + 2 : 3 * n + 2] = row[2 * n + 2 : 3 * n + 2] * scale
            out[i, 3 * n + 2] = row[3 * n + 2]
            out[i, -1] = self._semitones(row[-1])
        return out.astype(np.float32)

    def _semitones(self, f0_hz: float) -> float:
        if not f0_hz > 0:
            return UNVOICED_ST
        self.voiced.append(float(f0_hz))
        if len(self.voiced) > self.f0_memory:
            del self.voiced[0]
        st = 12.0 * np.log2(f0_hz / float(np.median(self.voiced)))
        return float(np.clip(st, UNVOICED_ST + 2.0, 24.0))


def frame_rate_of(frame_times: np.ndarray, default: float = 60.0) -> float:
    """Frame rate (frames/s) of evenly spaced ``frame_times``; ``default`` for under 2 frames."""
    t = np.asarray(frame_times, dtype=np.float64)
    if t.size < 2:
        return float(default)
    step = (t[-1] - t[0]) / (t.size - 1)
    return 1.0 / step if step > 0 else float(default)


def acoustic_features(
    signal: np.ndarray,
    sr: int,
    frame_times: np.ndarray,
    settings: AcousticSettings | Mapping | None = None,
    *,
    include_f0: bool = True,
    normalise: bool = True,
    f0_impl: str = "sptk",
    **overrides,
) -> np.ndarray:
    """The paper's 40-dim input: ``(len(frame_times), 40)`` float32, columns :data:`FEATURE_NAMES`.

    ``signal``: ``(samples,)`` (or ``(samples, channels)``, averaged), any rate ``sr`` in Hz.
    ``frame_times``: window centres in seconds (normally :func:`talkinghead.frames.frame_times`);
    deltas treat consecutive entries as consecutive frames. ``settings``: an
    :class:`AcousticSettings` (or a mapping of its fields; default the paper's); keyword
    ``overrides`` (its field names, e.g. ``f0_method="rapt"``) replace single settings.
    ``include_f0=False`` leaves the F0 column 0 and skips its analysis, for callers that track
    F0 themselves (the streaming mode). ``f0_impl``: whose SWIPE' (:func:`f0`'s ``impl``).
    ``variant="robust"``: the recording-path-robust set (module docstring; F0 in Hz, raw mode);
    ``normalise=False`` then returns the local rows before :class:`RunningNorm` (for blocks and
    streams, which normalise the joined rows). Raises :class:`InputError` for audio shorter
    than one window or non-finite samples.
    """
    s = _settings(settings, overrides, AcousticSettings.keys(), "acoustic_features")
    if s.n_ceps != N_CEPS:
        raise InputError(f"the 40-dim layout needs n_ceps={N_CEPS}, got {s.n_ceps}")
    check_variant(s.variant)
    robust = s.robust
    if robust and s.f0_mode != "raw":
        raise InputError(
            f"the robust feature set takes F0 in Hz (f0_mode 'raw'), got {s.f0_mode!r}"
        )
    base = mfcc_energy(
        signal,
        sr,
        frame_times,
        s,
        high_freq=min(ROBUST_HIGH_HZ, sr / 2) if robust else None,
        floor_dbfs=ROBUST_FLOOR_DBFS if robust else None,
    )
    d1 = deltas(base, s.delta_window)
    d2 = deltas(d1, s.delta_window)
    if not include_f0:
        check_f0_settings(sr, s.f0_method, s.f0_mode, s.f0_min, s.f0_max)
        z = np.zeros(len(base))
    else:
        z = f0(
            signal,
            sr,
            frame_times,
            mode=s.f0_mode,
            window_s=s.window_s,
            impl=f0_impl,
            **s.f0_kwargs(),
        )
    rows = np.hstack([base, d1, d2, z[:, None]]).astype(np.float32)
    if robust and normalise:
        rows = RunningNorm(frame_rate_of(frame_times))(rows)
    return rows


def session_features(
    clips: list[tuple[np.ndarray, int, np.ndarray]],
    fps: float = 60.0,
    settings: AcousticSettings | Mapping | None = None,
    **overrides,
) -> list[np.ndarray]:
    """Features of recordings ``(signal, sr, frame_times)`` heard one after the other as one
    session (one speaker, one recording path): each clip's local rows, with the robust set's
    :class:`RunningNorm` carried from clip to clip (as over the sentences of one long
    recording); the paper's set is per clip anyway. A list of ``(F_i, 40)`` float32."""
    settings = _settings(settings, overrides, AcousticSettings.keys(), "session_features")
    # (the trained networks' features: the running normalisation without the start gate)
    norm = RunningNorm(fps, start_gate=False) if settings.robust else None
    out = []
    for signal, sr, times in clips:
        rows = acoustic_features(signal, sr, times, settings, normalise=False)
        out.append(rows if norm is None else norm(rows))
    return out


def acoustic_features_from_file(
    path: str | os.PathLike, fps: float = 60.0, n_frames: int | None = None, **kw
) -> np.ndarray:
    """Load audio (any format/channels/rate) and compute :func:`acoustic_features` for frames
    ``(i + 0.5) / fps``, ``i < n_frames`` (default: the frames whose start lies inside the audio,
    :func:`talkinghead.frames.frame_count` rounding up).
    ``(F, 40)`` float32; errors name the file."""
    signal, sr = load_audio(path)
    if n_frames is None:
        n_frames = frame_count(signal.size, sr, fps, rounding="ceil")
    try:
        return acoustic_features(signal, sr, _frame_times(n_frames, fps), **kw)
    except InputError as err:
        raise InputError(f"{path}: {err}") from err
