"""F0 (pitch) of speech: the one F0 path of the project (paper 3.1: SPTK).

:func:`f0_track` runs SPTK's SWIPE' (default) or RAPT via ``pysptk`` on the whole signal,
resampled to :func:`f0_analysis_rate` (16 kHz), at a 5 ms hop (``impl="numpy"``: SWIPE' by
:func:`talkinghead.swipe.swipe` instead, the same track without SPTK's fixed cost per call);
:func:`f0_at` samples a track at frame times. Both the acoustic features
(:func:`talkinghead.acoustic.f0`, the F0 column) and the generated corpus's ground truth
(:func:`talkinghead.simulated.corpus.measure_f0`) go through
them; they differ only in their settings:

- the features: samples in [-1, 1] (``scale=1``), linear interpolation between the two
  neighbouring voiced track frames (``nearest=False``);
- the corpus's ground truth: 16-bit-scaled samples (``scale=INT16_SCALE``; SWIPE' is not
  scale invariant, so this setting is kept to leave the corpus's numbers unchanged), the
  nearest track frame (``nearest=True``).

Defaults (method, F0 range) are :class:`talkinghead.acoustic_settings.AcousticSettings`'.
"""

from __future__ import annotations

import warnings

import numpy as np

from talkinghead.acoustic_settings import DEFAULT_SETTINGS as _D
from talkinghead.audio import INT16_SCALE, resample
from talkinghead.errors import InputError

with warnings.catch_warnings():
    warnings.simplefilter("ignore")  # pysptk imports pkg_resources, which warns
    import pysptk

F0_HOP_S = 0.005
F0_MAX_SR = 16000
F0_METHODS = ("swipe", "rapt")
F0_MODES = ("raw", "log_interp")
F0_IMPLS = ("sptk", "numpy")


def f0_analysis_rate(sr: int, method: str = _D.f0_method) -> int:
    """Sample rate (Hz) the F0 of a signal at ``sr`` is analysed at: 16 kHz for SWIPE' (signals
    below it upsampled: SPTK's SWIPE' on 8 kHz input returned tracks that differ from process to
    process, measured with pysptk 1.0.1, because at 8 kHz its ERB bins reach past a window's
    last FFT bin and it reads past its arrays there (found with valgrind, see
    :mod:`talkinghead.swipe`); 16 kHz with ``f0_min`` 60 Hz is clear of it and repeatable),
    ``min(sr, 16 kHz)`` for RAPT."""
    return F0_MAX_SR if method == "swipe" else min(int(sr), F0_MAX_SR)


def f0_track(
    signal: np.ndarray,
    sr: int,
    *,
    method: str = _D.f0_method,
    f0_min: float = _D.f0_min,
    f0_max: float = _D.f0_max,
    hop_s: float = F0_HOP_S,
    scale: float = 1.0,
    impl: str = "sptk",
) -> tuple[np.ndarray, float]:
    """Raw SPTK F0 track of a whole signal: ``(track (K,) Hz with 0 unvoiced, period s)``, frame
    ``k`` at ``k * period`` seconds from the first sample, analysed at
    :func:`f0_analysis_rate`. ``scale``: SWIPE' analyses ``signal * scale`` (RAPT always the
    16-bit-scaled signal). ``impl``: SWIPE' by ``pysptk`` (``"sptk"``) or by
    :func:`talkinghead.swipe.swipe` (``"numpy"``: the same track, without SPTK's fixed cost per
    call); RAPT is always SPTK's."""
    if impl not in F0_IMPLS:
        raise InputError(f"f0 impl must be one of {F0_IMPLS}, got {impl!r}")
    f0_sr = f0_analysis_rate(sr, method)
    x = resample(signal, sr, f0_sr).astype(np.float64) if f0_sr != sr else signal
    hop = max(1, int(round(hop_s * f0_sr)))
    if method == "swipe":
        if scale != 1.0:
            x = np.asarray(x, dtype=np.float64) * scale
        if impl == "numpy":
            from talkinghead.swipe import swipe  # numba: imported only when asked for

            x = np.asarray(x)  # pysptk's wrapper hands its track back in the input's dtype
            track = swipe(x.astype(np.float64), f0_sr, hop, f0_min, f0_max).astype(x.dtype)
        else:
            track = pysptk.swipe(x, f0_sr, hop, min=f0_min, max=f0_max, otype="f0")
    else:
        xi = np.clip(x * INT16_SCALE, -INT16_SCALE, INT16_SCALE - 1).astype(np.float32)
        try:
            track = pysptk.rapt(xi, f0_sr, hop, min=f0_min, max=f0_max, otype="f0")
        except ValueError as err:  # SPTK refuses very short input
            raise InputError(f"RAPT cannot analyse this signal: {err}") from err
    track = np.nan_to_num(np.asarray(track, dtype=np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    track[track < 0] = 0.0
    return track, hop / f0_sr


def f0_at(
    track: np.ndarray,
    period: float,
    times: np.ndarray,
    mode: str = _D.f0_mode,
    f0_min: float = _D.f0_min,
    *,
    nearest: bool = False,
) -> np.ndarray:
    """F0 of a :func:`f0_track` at ``times`` (s, on the track's clock): ``(F,)``. Linear
    between the two neighbouring track frames when both are voiced, else the nearer frame's
    value (unvoiced stays 0); ``mode="log_interp"`` then applies :func:`log_interp`.
    ``nearest``: the nearest track frame's value (times beyond the track: its end frames)."""
    if nearest:
        idx = np.round(np.asarray(times) / period).astype(int)
        out = np.asarray(track, np.float64)[np.clip(idx, 0, track.size - 1)]
        return log_interp(out, f0_min) if mode == "log_interp" else out
    pos = np.asarray(times, dtype=np.float64) / period
    k0 = np.floor(pos).astype(np.int64)
    w = pos - k0
    n = track.size

    def at(k: np.ndarray) -> np.ndarray:
        ok = (k >= 0) & (k < n)
        return np.where(ok, track[np.clip(k, 0, n - 1)], 0.0)

    a, b = at(k0), at(k0 + 1)
    both = (a > 0) & (b > 0)
    out = np.where(both, (1 - w) * a + w * b, np.where(w < 0.5, a, b))
    if mode == "log_interp":
        out = log_interp(out, f0_min)
    return out


def check_f0_settings(sr: int, method: str, mode: str, f0_min: float, f0_max: float) -> None:
    """Raise :class:`InputError` for F0 settings SPTK cannot use on ``sr`` Hz audio."""
    if method not in F0_METHODS:
        raise InputError(f"f0 method must be one of {F0_METHODS}, got {method!r}")
    if mode not in F0_MODES:
        raise InputError(f"f0 mode must be one of {F0_MODES}, got {mode!r}")
    if not 0 < f0_min < f0_max:
        raise InputError(f"need 0 < f0_min < f0_max, got {f0_min}, {f0_max}")
    if f0_max >= min(sr, F0_MAX_SR) / 2:
        raise InputError(f"f0_max={f0_max} Hz is not below the Nyquist rate of {sr} Hz audio")


def log_interp(f0_hz: np.ndarray, fill_hz: float = _D.f0_min) -> np.ndarray:
    """Natural-log F0 with unvoiced (0) frames linearly interpolated between voiced neighbours,
    held at the ends; ``log(fill_hz)`` everywhere if nothing is voiced. ``(F,)``."""
    f0_hz = np.asarray(f0_hz, dtype=np.float64)
    voiced = np.nonzero(f0_hz > 0)[0]
    if voiced.size == 0:
        return np.full(f0_hz.shape, np.log(fill_hz))
    idx = np.arange(f0_hz.size)
    return np.interp(idx, voiced, np.log(f0_hz[voiced]))
