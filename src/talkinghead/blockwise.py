"""Acoustic features of synthesis, offline and streaming: rows computed from stretches of signal.

The one place the feature rows of the synthesis pipeline are computed. Offline synthesis
(:func:`blockwise_features`, called by :func:`talkinghead.synthesize.speech_codes`) computes
them in blocks of :data:`BLOCK_FRAMES` frames, each from a stretch of signal holding the
context its rows need, so memory does not grow with the input beyond the signal itself and the
(small, 40 floats a frame) feature matrix; the streaming mode (:mod:`talkinghead.streaming`)
computes them with the same :func:`segment_features` and :class:`FeatureContext` from a
rolling buffer as audio arrives.

Exactness of the blocked features. MFCC and energy of a frame depend only on the samples of
its window and Δ/Δ² on the 4 frames either side, so blocks reproduce the whole-signal values
exactly. F0 (SPTK's SWIPE') at a frame depends on the samples within its largest analysis
window (``2 ** round(log2(8 * 16000 / f0_min))`` samples at 16 kHz, 128 ms for 60 Hz) plus one
5 ms F0 hop either side, provided the stretch of signal starts on the grid SWIPE' places its
windows on (:func:`f0_alignment`); blocks are cut that way, which makes the blocked F0 equal the
whole-signal F0 for the default settings (measured: swipe, 60-400 Hz; tested). Other F0 settings
(RAPT, a different ``f0_min``) may give slightly different F0 near block edges. The robust
feature set (``variant="robust"``) computes the same local rows in blocks and then carries one
causal running normalisation (:func:`feature_normaliser`) over the joined rows, block after
block, as the streaming mode does chunk after chunk.

F0 here comes from :data:`SYNTHESIS_F0_IMPL` (:mod:`talkinghead.swipe`, SPTK's SWIPE' without
its per-call set-up), the workflow's features from SPTK itself.

Settings are an :class:`~talkinghead.acoustic_settings.AcousticSettings` (a mapping of its
fields is accepted too).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from talkinghead import acoustic, pitch
from talkinghead.acoustic_settings import AcousticSettings
from talkinghead.frames import frame_times

#: Feature rows computed per block by :func:`blockwise_features` (20 s at 60 fps).
BLOCK_FRAMES = 1200
#: Whose SWIPE' synthesis and streaming use (:func:`talkinghead.pitch.f0_track`'s ``impl``):
#: :mod:`talkinghead.swipe`, SPTK's algorithm without its fixed cost of about 20 ms a call.
#: The workflow's features (the networks' training data, Table 1) keep SPTK's own.
SYNTHESIS_F0_IMPL = "numpy"
#: Extra samples of context (seconds) around what the F0 analysis needs, for the resampler.
RESAMPLER_MARGIN_S = 0.002

Settings = AcousticSettings | Mapping | None


def _f0_window(sr: int, settings: Settings) -> int:
    """Largest SWIPE' window in samples at the F0 analysis rate."""
    s = AcousticSettings.coerce(settings)
    f0_sr = pitch.f0_analysis_rate(sr, s.f0_method)
    return int(2 ** round(math.log2(8.0 * f0_sr / float(s.f0_min))))


def f0_context_s(sr: int, settings: Settings) -> float:
    """Seconds of signal either side of a frame centre its F0 depends on: the largest SWIPE'
    window, one F0 hop and a resampler margin (133 ms at 60 Hz)."""
    f0_sr = pitch.f0_analysis_rate(sr, AcousticSettings.coerce(settings).f0_method)
    return _f0_window(sr, settings) / f0_sr + pitch.F0_HOP_S + RESAMPLER_MARGIN_S


def f0_alignment(sr: int, settings: Settings) -> int:
    """Stretches of signal must start at a multiple of this many samples (at ``sr``) for F0 to
    equal the whole-signal analysis: the F0 hop and half the largest SWIPE' window on the F0
    analysis grid, and a whole step of the polyphase resampler to 16 kHz."""
    f0_sr = pitch.f0_analysis_rate(sr, AcousticSettings.coerce(settings).f0_method)
    hop = max(1, int(round(pitch.F0_HOP_S * f0_sr)))
    grid = math.lcm(hop, _f0_window(sr, settings) // 2)
    if f0_sr == sr:
        return grid
    g = math.gcd(int(sr), f0_sr)
    up, down = f0_sr // g, int(sr) // g
    return down * grid // math.gcd(grid, up)


@dataclass
class FeatureContext:
    """What a block of feature rows needs around it, in samples and frames at ``sr``."""

    sr: int
    fps: float
    settings: AcousticSettings
    n_win: int = 0
    rows: int = 0  # feature rows either side a row's deltas need (lookahead_frames)
    f0_samples: int = 0  # samples either side of a frame centre its F0 needs
    align: int = 1  # segment starts are multiples of this
    f0_impl: str = SYNTHESIS_F0_IMPL  # whose SWIPE' (talkinghead.pitch.f0_track's impl)

    def __post_init__(self):
        self.settings = AcousticSettings.coerce(self.settings)
        self.n_win = acoustic.window_length(self.sr, float(self.settings.window_s))
        self.rows = acoustic.lookahead_frames(int(self.settings.delta_window))
        self.f0_samples = int(math.ceil(f0_context_s(self.sr, self.settings) * self.sr))
        self.align = f0_alignment(self.sr, self.settings)

    def window_start(self, frame: int) -> int:
        """First sample of frame ``frame``'s analysis window (may be negative)."""
        t = frame_times(1, self.fps, start=frame)[0]
        return int(math.floor(t * self.sr - self.n_win / 2 + 0.5 + 1e-6))

    def centre(self, frame: int) -> float:
        return frame_times(1, self.fps, start=frame)[0] * self.sr

    def segment_start(self, first: int) -> int:
        """Aligned first sample of a stretch that gives exact rows from frame ``first`` on."""
        need = min(
            self.window_start(max(first - self.rows, 0)), self.centre(first) - self.f0_samples
        )
        return max(0, int(math.floor(need / self.align)) * self.align)

    def samples_needed(self, last: int, exact_f0: bool = True) -> int:
        """Samples (from 0) that must exist for rows up to frame ``last`` to be final."""
        need = self.window_start(last + self.rows) + self.n_win
        if exact_f0:
            need = max(need, int(math.ceil(self.centre(last) + self.f0_samples)))
        return need


def segment_features(
    segment: np.ndarray,
    seg_start: int,
    first: int,
    last: int,
    n_frames: int | None,
    ctx: FeatureContext,
    include_f0: bool = True,
) -> np.ndarray:
    """Rows ``first..last`` (inclusive) of the features of a signal, from the stretch
    ``segment`` that starts at sample ``seg_start`` of it. ``n_frames``: the signal's total
    frame count when ``segment`` reaches its end (edge rows replicated there, as offline),
    else None. ``(last - first + 1, 40)`` float32 (F0 column 0 with ``include_f0=False``)."""
    lo = max(0, first - ctx.rows)
    hi = last + ctx.rows if n_frames is None else min(n_frames - 1, last + ctx.rows)
    times = frame_times(hi - lo + 1, ctx.fps, start=lo) - seg_start / ctx.sr
    seg = segment
    if seg.size < ctx.n_win:  # shorter than one window (only at the very end): zero-pad
        seg = np.concatenate([seg, np.zeros(ctx.n_win - seg.size, seg.dtype)])
    rows = acoustic.acoustic_features(
        seg,
        ctx.sr,
        times,
        ctx.settings,
        include_f0=include_f0,
        normalise=False,
        f0_impl=ctx.f0_impl,
    )
    return rows[first - lo : last - lo + 1]


def feature_normaliser(settings: Settings, fps: float) -> Callable[[np.ndarray], np.ndarray] | None:
    """The causal running normalisation the settings' feature set applies to joined local rows
    (:class:`talkinghead.acoustic.RunningNorm` for the robust set, a fresh state), or None."""
    if not AcousticSettings.coerce(settings).robust:
        return None
    return acoustic.RunningNorm(fps)


def blockwise_features(
    signal: np.ndarray,
    sr: int,
    n_frames: int,
    fps: float,
    settings: Settings,
    block_frames: int = BLOCK_FRAMES,
    progress: Callable[[int], None] | None = None,
    f0_impl: str = SYNTHESIS_F0_IMPL,
) -> np.ndarray:
    """:func:`talkinghead.acoustic.acoustic_features` of frames ``0..n_frames-1`` computed in
    blocks of ``block_frames`` rows, each from the stretch of signal its rows need: ``(F, 40)``
    float32 (the robust set normalised over the whole sequence, :func:`feature_normaliser`).
    ``progress(rows_done)`` is called after each block; ``f0_impl``: whose SWIPE'
    (:func:`talkinghead.pitch.f0_track`'s ``impl``)."""
    ctx = FeatureContext(int(sr), float(fps), AcousticSettings.coerce(settings), f0_impl=f0_impl)
    norm = feature_normaliser(ctx.settings, ctx.fps)
    out = np.empty((n_frames, acoustic.FEATURE_DIM), np.float32)
    for first in range(0, n_frames, block_frames):
        last = min(first + block_frames, n_frames) - 1
        start = ctx.segment_start(first)
        end = signal.size if last + ctx.rows >= n_frames - 1 else ctx.samples_needed(last)
        final = end >= signal.size
        seg = signal[start : min(end, signal.size)]
        rows = segment_features(seg, start, first, last, n_frames if final else None, ctx)
        out[first : last + 1] = rows if norm is None else norm(rows)
        if progress is not None:
            progress(last + 1)
    return out
