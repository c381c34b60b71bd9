"""Augmentation of training speech: other voices, levels and recording paths (issue 16).

Plain functions over mono ``(samples,)`` float arrays at a sample rate ``sr`` (Hz); each returns
a float32 signal of the *same length*, so a clip's face track stays time-aligned with every
rendition. Randomness only through a ``numpy.random.Generator`` the caller seeds
(:func:`augment_clip` draws one rendition from a seed), so the same seed gives the same audio.

- :func:`pitch_shift`: F0 and the whole spectrum scaled by ``2 ** (semitones / 12)`` at constant
  duration (phase-vocoder time stretch, then resampling back to the original length): a voice
  with a proportionally higher or lower pitch and shorter or longer vocal tract;
- :func:`vocal_tract_warp`: the spectral envelope alone warped in frequency by ``alpha`` (the
  harmonics stay, so F0 stays): vocal-tract-length perturbation;
- :func:`gain`: loudness in dB;
- :func:`resample_path`: through another sample rate and back (an 8 kHz recording is a 4 kHz
  low-pass, 16 kHz an 8 kHz low-pass, ...);
- :func:`add_noise`: white noise at a signal-to-noise ratio over the active speech;
- :func:`dither`: +-1 LSB triangular dither and quantisation to ``bits`` bits.

The workflow augments training and validation clips only; the test clips are never augmented.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import istft, stft
from scipy.signal import resample as fft_resample

from talkinghead.audio import resample
from talkinghead.errors import InputError

#: STFT of the pitch shift and the envelope warp: window and hop in seconds.
STFT_WINDOW_S = 0.032
STFT_HOP_S = 0.008
#: Quefrency below which the log spectrum counts as the envelope (vocal_tract_warp), s.
ENVELOPE_QUEFRENCY_S = 0.0025


def _check(signal: np.ndarray, sr: int) -> np.ndarray:
    signal = np.asarray(signal, dtype=np.float64)
    if signal.ndim != 1:
        raise InputError(f"augment: signal must be (samples,), got shape {signal.shape}")
    if not isinstance(sr, int | np.integer) or sr <= 0:
        raise InputError(f"augment: sample rate must be a positive integer, got {sr!r}")
    if not np.all(np.isfinite(signal)):
        raise InputError("augment: the signal holds NaN or infinite samples")
    return signal


def _stft(signal: np.ndarray, sr: int) -> tuple[np.ndarray, int, int]:
    n = 1 << int(np.ceil(np.log2(STFT_WINDOW_S * sr)))
    hop = max(1, int(round(STFT_HOP_S * sr)))
    _, _, spec = stft(signal, sr, nperseg=n, noverlap=n - hop, boundary="even", padded=True)
    return spec, n, hop


def _istft(spec: np.ndarray, sr: int, n: int, hop: int, length: int) -> np.ndarray:
    _, out = istft(spec, sr, nperseg=n, noverlap=n - hop, boundary=True)
    out = out[:length]
    return np.pad(out, (0, length - out.size)) if out.size < length else out


def time_stretch(signal: np.ndarray, sr: int, factor: float) -> np.ndarray:
    """Phase-vocoder time stretch: ``factor`` times longer at the same pitch: ``(round(N *
    factor),)`` float64."""
    x = _check(signal, sr)
    if not 0.25 <= factor <= 4.0:
        raise InputError(f"time_stretch: factor {factor!r} outside [0.25, 4]")
    spec, n, hop = _stft(x, sr)
    steps = np.arange(0, spec.shape[1] - 1, 1.0 / factor)
    mag = np.abs(spec)
    phase = np.angle(spec)
    expected = 2 * np.pi * hop * np.arange(spec.shape[0]) / n
    out = np.empty((spec.shape[0], steps.size), np.complex128)
    acc = phase[:, 0].copy()
    for j, step in enumerate(steps):
        k = int(step)
        w = step - k
        out[:, j] = ((1 - w) * mag[:, k] + w * mag[:, k + 1]) * np.exp(1j * acc)
        dphi = phase[:, k + 1] - phase[:, k] - expected
        dphi -= 2 * np.pi * np.round(dphi / (2 * np.pi))
        acc += expected + dphi
    return _istft(out, sr, n, hop, int(round(x.size * factor)))


def pitch_shift(signal: np.ndarray, sr: int, semitones: float) -> np.ndarray:
    """F0 and spectrum scaled by ``2 ** (semitones / 12)``, duration kept: ``(N,)`` float32."""
    x = _check(signal, sr)
    if not -12.0 <= semitones <= 12.0:
        raise InputError(f"pitch_shift: {semitones!r} semitones outside [-12, 12]")
    if semitones == 0:
        return x.astype(np.float32)
    stretched = time_stretch(x, sr, 2.0 ** (semitones / 12.0))
    return fft_resample(stretched, x.size).astype(np.float32)


def vocal_tract_warp(signal: np.ndarray, sr: int, alpha: float) -> np.ndarray:
    """Spectral envelope warped in frequency by ``alpha`` (> 1: formants up, a shorter vocal
    tract), harmonics and phases kept (F0 unchanged): ``(N,)`` float32. The envelope is the
    log spectrum's part below :data:`ENVELOPE_QUEFRENCY_S` (cepstral liftering), per frame."""
    x = _check(signal, sr)
    if not 0.7 <= alpha <= 1.4:
        raise InputError(f"vocal_tract_warp: alpha {alpha!r} outside [0.7, 1.4]")
    if alpha == 1:
        return x.astype(np.float32)
    spec, n, hop = _stft(x, sr)
    log_mag = np.log(np.abs(spec) + 1e-9)
    ceps = np.fft.irfft(log_mag, n=n, axis=0)
    cut = max(1, int(ENVELOPE_QUEFRENCY_S * sr))
    ceps[cut : n - cut + 1] = 0.0
    envelope = np.fft.rfft(ceps, n=n, axis=0).real
    bins = np.arange(spec.shape[0], dtype=np.float64)
    warped = np.empty_like(envelope)
    for j in range(envelope.shape[1]):
        warped[:, j] = np.interp(bins / alpha, bins, envelope[:, j])
    out = spec * np.exp(warped - envelope)
    return _istft(out, sr, n, hop, x.size).astype(np.float32)


def gain(signal: np.ndarray, db: float) -> np.ndarray:
    """``signal * 10 ** (db / 20)``: ``(N,)`` float32."""
    return (np.asarray(signal, np.float64) * 10.0 ** (db / 20.0)).astype(np.float32)


def resample_path(signal: np.ndarray, sr: int, via_sr: int) -> np.ndarray:
    """Through ``via_sr`` Hz and back to ``sr`` (a band limit at ``via_sr / 2`` when it is
    lower, the resampler's ripple when higher): ``(N,)`` float32."""
    x = _check(signal, sr)
    if via_sr <= 0:
        raise InputError(f"resample_path: rate {via_sr!r} must be positive")
    back = resample(resample(x, sr, int(via_sr)), int(via_sr), sr)
    back = back[: x.size]
    return np.pad(back, (0, x.size - back.size)).astype(np.float32)


def active_power(signal: np.ndarray, sr: int, range_db: float = 30.0) -> float:
    """Mean power of the 20 ms frames within ``range_db`` of the loudest (the speech, not the
    pauses); 0 for digital silence."""
    x = _check(signal, sr)
    n = max(1, int(0.02 * sr))
    frames = x[: x.size // n * n].reshape(-1, n) if x.size >= n else x[None, :]
    power = np.mean(frames**2, axis=1)
    if power.max() <= 0:
        return 0.0
    return float(power[power >= power.max() * 10.0 ** (-range_db / 10.0)].mean())


def add_noise(signal: np.ndarray, sr: int, snr_db: float, rng: np.random.Generator) -> np.ndarray:
    """White Gaussian noise at ``snr_db`` below the active speech power
    (:func:`active_power`); digital silence stays silent. ``(N,)`` float32."""
    x = _check(signal, sr)
    power = active_power(x, sr)
    if power == 0:
        return x.astype(np.float32)
    noise = rng.standard_normal(x.size) * np.sqrt(power * 10.0 ** (-snr_db / 10.0))
    return (x + noise).astype(np.float32)


def dither(signal: np.ndarray, rng: np.random.Generator, bits: int = 16) -> np.ndarray:
    """Triangular +-1 LSB dither and rounding to a ``bits``-bit grid, clipped to full scale:
    ``(N,)`` float32 (what a careful format conversion does)."""
    if not 8 <= bits <= 24:
        raise InputError(f"dither: {bits!r} bits outside 8..24")
    x = np.asarray(signal, np.float64)
    lsb = 2.0 ** (1 - bits)
    tpdf = rng.uniform(-0.5, 0.5, x.size) + rng.uniform(-0.5, 0.5, x.size)
    q = np.round(x / lsb + tpdf) * lsb
    return np.clip(q, -1.0, 1.0 - lsb).astype(np.float32)


#: Default ranges of :func:`augment_clip` (the workflow's ``augment`` config overrides them).
DEFAULT_RANGES = {
    "pitch_semitones": 4.0,  # shift drawn uniformly in [-x, x]
    "warp": 0.12,  # vocal-tract warp alpha in [1 - x, 1 + x]
    "gain_db": [-30.0, 0.0],  # peak level after the gain, dB full scale
    "via_rates": [8000, 16000, 22050, 48000],  # one drawn, or none (the original path)
    "snr_db": [15.0, 45.0],  # noise SNR drawn in this range, with probability 1/2
}


def draw_rendition(rng: np.random.Generator, ranges: dict | None = None) -> dict:
    """One voice and recording path drawn from ``ranges`` (:data:`DEFAULT_RANGES`): pitch
    shift (semitones), vocal-tract warp ``alpha``, path rate ``via_sr`` (0: none), noise
    ``snr_db`` (None half the time) and peak level ``peak_db``."""
    r = DEFAULT_RANGES | dict(ranges or {})
    return {
        "semitones": float(rng.uniform(-r["pitch_semitones"], r["pitch_semitones"])),
        "alpha": float(rng.uniform(1 - r["warp"], 1 + r["warp"])),
        "via_sr": int(rng.choice([0, *r["via_rates"]])),
        "snr_db": float(rng.uniform(*r["snr_db"])) if rng.uniform() < 0.5 else None,
        "peak_db": float(rng.uniform(*r["gain_db"])),
    }


def apply_rendition(
    signal: np.ndarray, sr: int, drawn: dict, rng: np.random.Generator
) -> np.ndarray:
    """A clip through a :func:`draw_rendition` voice and path: pitch shift, vocal-tract warp,
    the path's rate, noise, the peak level and 16-bit dither (noise and dither from ``rng``).
    ``(N,)`` float32."""
    x = _check(signal, sr)
    y = vocal_tract_warp(pitch_shift(x, sr, drawn["semitones"]), sr, drawn["alpha"])
    if drawn["via_sr"]:
        y = resample_path(y, sr, drawn["via_sr"])
    if drawn["snr_db"] is not None:
        y = add_noise(y, sr, drawn["snr_db"], rng)
    peak = float(np.abs(y).max())
    if peak > 0:
        y = gain(y / peak, drawn["peak_db"])
    return dither(y, rng)


def augment_clip(
    signal: np.ndarray, sr: int, seed: int | list[int], ranges: dict | None = None
) -> tuple[np.ndarray, dict]:
    """One seeded rendition of a clip (``seed``: anything ``numpy.random.default_rng`` takes):
    :func:`draw_rendition` then :func:`apply_rendition`. ``(signal (N,) float32, the drawn
    parameters)``."""
    rng = np.random.default_rng(seed)
    drawn = draw_rendition(rng, ranges)
    return apply_rendition(signal, sr, drawn, rng), drawn
