"""Low-latency streaming synthesis with the causal acoustic network.

A bidirectional network has to wait for the end of the utterance. The workflow also trains a
causal variant (layers ``U``/``F`` only, e.g. "UUF"), which :class:`Streamer` runs as audio
arrives: audio is pushed in chunks (10-50 ms) at the network's sample rate (resample a source
once, before streaming), feature rows are computed as soon as they are final, the network steps
through them carrying its LSTM state (:meth:`talkinghead.models.SequenceRegressor.stream`), and
codes (and, if asked, decoded frames) come out frame by frame.

When is a row final? Its Δ and Δ² need the 4 frames after it and their windows, i.e. audio up
to 4 frame periods plus half a window past the frame centre (83.3 ms at 60 fps). Its F0 needs
the largest SWIPE' window plus one F0 hop past the centre (133 ms at ``f0_min`` 60 Hz;
:func:`talkinghead.blockwise.f0_context_s`). Two modes:

- ``low_latency=False`` (default, *exact*): a row is emitted once both are available, so every
  row equals the offline row (:func:`talkinghead.blockwise.blockwise_features`, itself equal to
  :func:`talkinghead.acoustic.acoustic_features` of the whole signal for the default F0 settings)
  and the codes equal the offline causal network's on the same audio, whatever the chunking.
  Algorithmic latency: about 133 ms at 60 fps.
- ``low_latency=True``: a row is emitted once its deltas are final (83.3 ms); its F0 then comes
  from the audio received so far and may differ a little from the offline value near voicing
  changes (the F0 column only; MFCC, energy and deltas stay exact). An analysis of the buffer
  serves every row whose centre lies at least ``f0_lookahead_s`` (default 33 ms) before the
  end of the audio it saw, and the next analysis runs only when a row lies beyond that (SPTK's
  own SWIPE' costs 15-25 ms a call whatever the signal's length, more than a chunk lasts; the
  streamer uses :mod:`talkinghead.swipe`, the same algorithm with that set-up done once).

A causal network trained with an input delay of ``d`` frames
(:class:`talkinghead.models.SequenceRegressor`, the workflow's ``train.causal.input_delay``)
reads row ``i - d`` for frame ``i``, so its frames come out ``d`` frame periods sooner (50 ms of
look-ahead in the low-latency mode for the default ``d = 2``), still equal to the offline
network's.

With the robust feature set the emitted rows then go through the streamer's own causal running
normalisation (:func:`talkinghead.blockwise.feature_normaliser`), row by row as offline, so
the exact mode still equals the offline causal network.

The features of each emission are computed from a rolling buffer that starts on the grid the
F0 analysis needs (:func:`talkinghead.blockwise.f0_alignment`) and holds just the history the
next rows need, so memory and work per chunk stay bounded however long the stream runs.
:func:`algorithmic_latency_s` gives the look-ahead in seconds; ``benchmarks/bench_streaming.py``
measures the end-to-end latency (look-ahead + chunking + computing).
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import torch

from talkinghead import aam as aam_module
from talkinghead import pitch
from talkinghead.acoustic_settings import AcousticSettings
from talkinghead.audio import to_mono
from talkinghead.blockwise import (
    FeatureContext,
    feature_normaliser,
    segment_features,
)
from talkinghead.bundle import Bundle, feature_settings, recorded_sample_rate
from talkinghead.errors import InputError
from talkinghead.frames import frame_count, frame_times
from talkinghead.models import CausalState, SequenceRegressor


@dataclass
class StreamFrame:
    """One frame out of the stream."""

    index: int  # frame number (0-based) at the network's frame rate
    time: float  # frame centre in seconds from the start of the stream
    code: np.ndarray  # (D,) float32, AAM units
    image: np.ndarray | None  # (H, W, 3) uint8 when the streamer renders, else None
    available_s: float  # seconds of audio the streamer had received when it emitted the frame
    # (40,) float32 raw acoustic features the code was computed from: the frame's own row, or
    # with a network input delay of d frames the row of frame index - d (0 at the start)
    features: np.ndarray | None = None


def algorithmic_latency_s(
    sr: int,
    fps: float = 60.0,
    settings: AcousticSettings | dict | None = None,
    low_latency: bool = False,
    input_delay: int = 0,
) -> float:
    """Look-ahead of the streaming mode in seconds: how much audio past a frame's centre must
    have arrived before the frame can be emitted (worst case over frames). 133 ms (exact) or
    83.3 ms (``low_latency``) at 60 fps, 44.1 kHz, default settings, less ``input_delay``
    frame periods for a network that reads its input that many frames late."""
    ctx = FeatureContext(int(sr), float(fps), AcousticSettings.coerce(settings))
    frames = range(ctx.rows, ctx.rows + int(np.ceil(fps)) + 1)
    worst = max(ctx.samples_needed(i, exact_f0=not low_latency) - ctx.centre(i) for i in frames)
    return float(worst) / sr - input_delay / float(fps)


class Streamer:
    """Incremental synthesis: ``push(audio chunk) -> [StreamFrame]``, then ``flush()``.

    Give a :class:`~talkinghead.bundle.Bundle` (its causal network and AAM are used), or a
    causal ``model`` with its checkpoint ``meta`` (and ``face``, an AAM, to render frames).
    ``render``: also decode each code into an image of ``frame_size`` (H, W), ``(H, W, 3)``
    RGB or (``pixel_format="yuv420p"``) planar I420 ``(H * 3 // 2, W)``; with ``photo``
    (a :class:`talkinghead.photo_face.PhotoFace`) the image is that photo animated
    (:mod:`talkinghead.photo_face`), at the photo's size.
    ``controls``: a :class:`talkinghead.controls.Controls` applied to each code before it is
    decoded and returned (:meth:`set_controls` changes them mid-stream; ``None``: unchanged).
    """

    def __init__(
        self,
        bundle: Bundle | None = None,
        *,
        model: SequenceRegressor | None = None,
        meta: dict | None = None,
        face: aam_module.FaceModel | None = None,
        sample_rate: int | None = None,
        render: bool = False,
        frame_size: tuple[int, int] | None = None,
        low_latency: bool = False,
        f0_lookahead_s: float = 0.033,
        controls=None,
        photo=None,
        pixel_format: str = "rgb24",
    ):
        fps = None
        self._bundle = bundle
        if bundle is not None:
            model, meta = bundle.network_for(causal=True)
            face = face or bundle.aam
            sample_rate = sample_rate or bundle.sample_rate
            fps = bundle.fps
        if model is None or meta is None:
            raise InputError("Streamer: give a bundle, or a causal model and its meta")
        if not model.causal:
            raise InputError(
                f"Streamer: network layout {model.arch!r} is not causal (it has a B layer)"
            )
        if render and face is None:
            raise InputError("Streamer: render=True needs an AAM (face)")
        self.model, self.meta, self.face = model.eval(), meta, face
        self.sample_rate = int(sample_rate or recorded_sample_rate(meta))
        self.fps = float(fps or meta.get("fps") or 60.0)
        self.settings = feature_settings(meta)
        self.ctx = FeatureContext(self.sample_rate, self.fps, self.settings)
        self.render = bool(render)
        if pixel_format not in aam_module.PIXEL_FORMATS:
            raise InputError(
                f"Streamer: pixel_format must be one of {aam_module.PIXEL_FORMATS}, "
                f"got {pixel_format!r}"
            )
        self.pixel_format = pixel_format
        self.frame_size = tuple(frame_size) if frame_size is not None else None
        self.photo_renderer = None
        if self.render and photo is not None:
            from talkinghead.photo_face import PhotoRenderer

            if frame_size is not None:
                raise InputError("--size and --face: the photo sets the frame size; give one")
            self.photo_renderer, self.frame_size = PhotoRenderer(face, photo), photo.size
        if self.render and self.frame_size is None:
            self.frame_size = tuple(face.frame_size)
        self.low_latency = bool(low_latency)
        lookahead_cap = algorithmic_latency_s(self.sample_rate, self.fps, self.settings, True)
        if not 0.0 <= f0_lookahead_s <= lookahead_cap + 1e-9:
            raise InputError(
                f"Streamer: f0_lookahead_s={f0_lookahead_s!r} must be in [0, "
                f"{lookahead_cap:.3f}] s (the look-ahead the deltas need)"
            )
        self.f0_lookahead_s = float(f0_lookahead_s)
        if model.input_delay > self.ctx.rows:  # else frames past the audio's end could come out
            raise InputError(
                f"Streamer: the network's input delay of {model.input_delay} frames exceeds the "
                f"{self.ctx.rows} frames of look-ahead the features have"
            )
        self.latency_s = algorithmic_latency_s(
            self.sample_rate, self.fps, self.settings, self.low_latency, model.input_delay
        )
        if self.render:  # the decoder builds its tables on first use (a few 100 ms): now
            blank = np.zeros((1, face.n_code), np.float32)
            next(self._decode(blank))
        if self.settings.f0_method == "swipe":  # so does SWIPE' (numba's code, tables: 0.4 s)
            silence = np.zeros(self.ctx.n_win + self.ctx.align, np.float32)
            kwargs = self.settings.f0_kwargs()
            pitch.f0_track(silence, self.sample_rate, impl=self.ctx.f0_impl, **kwargs)
        self._control_data = self._controller = None
        self.controls = controls
        self.reset()
        if controls is not None:
            self.set_controls(controls)

    def _decode(self, codes: np.ndarray) -> Iterator[np.ndarray]:
        """Frames of ``codes``: the photo's (``photo``) or the AAM's own face."""
        if self.photo_renderer is not None:
            return self.photo_renderer.frames(codes, self.pixel_format)
        return aam_module.iter_decode(
            self.face, codes, frame_size=self.frame_size, pixel_format=self.pixel_format
        )

    def set_controls(self, controls) -> None:
        """Apply :class:`talkinghead.controls.Controls` to the frames from now on."""
        from talkinghead import controls as controls_module

        if self._control_data is None:
            if self.face is None:
                raise InputError("Streamer: controls need an AAM (face)")
            mean = self.meta["code_stats"].mean
            extra = getattr(self._bundle, "controls", None)
            self._control_data = controls_module.control_data(self.face, mean, extra)
        if self._controller is None:
            self._controller = controls_module.Controller(self._control_data, controls, self.fps)
        else:
            self._controller.set_controls(controls)
        self.controls = controls

    def reset(self) -> None:
        """Forget all audio and network state (start a new stream)."""
        self._buf = np.zeros(0, np.float32)
        self._buf_start = 0  # absolute index of self._buf[0]
        self._received = 0  # samples pushed so far
        self._next = 0  # next feature row to compute
        self._frames = 0  # frames emitted (the network's input delay puts them ahead of rows)
        self._state: CausalState = self.model.initial_state()
        self._done = False
        self._norm = feature_normaliser(self.settings, self.fps)  # robust set: running state
        if getattr(self, "_controller", None) is not None:  # a new stream: new blink clock
            self._controller = None
            self.set_controls(self.controls)
        # low-latency F0: the last analysis (track, its period, where it starts and ends, s)
        self._f0: tuple[np.ndarray, float, float, float] | None = None
        self.f0_analyses = 0
        # per push: samples, frames, seconds of computing (wall clock and this thread's CPU)
        self.chunk_log: list[dict] = []

    @property
    def received_s(self) -> float:
        """Seconds of audio pushed so far."""
        return self._received / self.sample_rate

    @property
    def frames_out(self) -> int:
        """Frames emitted so far."""
        return self._frames

    def push(self, chunk: np.ndarray) -> list[StreamFrame]:
        """Add ``chunk`` (``(samples,)`` or ``(samples, channels)``, float in [-1, 1], at
        :attr:`sample_rate`); return the frames that became ready, in order."""
        if self._done:
            raise InputError("Streamer: push after flush; call reset() to start a new stream")
        t0, c0 = time.perf_counter(), time.thread_time()
        chunk = to_mono(np.asarray(chunk, dtype=np.float32)).ravel()
        if not np.all(np.isfinite(chunk)):
            raise InputError("Streamer: the audio chunk holds NaN or infinite samples")
        self._buf = np.concatenate([self._buf, chunk]) if self._buf.size else chunk.copy()
        self._received += chunk.size
        last = self._next - 1
        exact = not self.low_latency
        while self.ctx.samples_needed(last + 1, exact_f0=exact) <= self._received:
            last += 1
        frames = self._emit(last, final=False) if last >= self._next else []
        self._log(chunk.size, len(frames), t0, c0)
        return frames

    def _log(self, samples: int, frames: int, t0: float, c0: float) -> None:
        self.chunk_log.append(
            {
                "samples": samples,
                "frames": frames,
                "received_s": self.received_s,
                "seconds": time.perf_counter() - t0,
                "cpu_seconds": time.thread_time() - c0,
            }
        )

    def flush(self) -> list[StreamFrame]:
        """End of the stream: emit the remaining frames (edge frames handled as offline)."""
        if self._done:
            return []
        t0, c0 = time.perf_counter(), time.thread_time()
        self._done = True
        if self._received == 0:
            return []
        total = max(1, frame_count(self._received, self.sample_rate, self.fps, rounding="ceil"))
        frames = self._emit(total - 1, final=True, total=total) if total > self._next else []
        frames = [f for f in frames if f.index < total]
        self._frames = min(self._frames, total)
        self._log(0, len(frames), t0, c0)
        return frames

    def _low_latency_f0(self, first: int, last: int) -> np.ndarray:
        """F0 of rows ``first..last`` from the latest analysis of the buffer, analysing it
        anew when the latest saw less than ``f0_lookahead_s`` past the last row's centre."""
        centres = frame_times(last - first + 1, self.fps, start=first)
        if self._f0 is None or centres[-1] > self._f0[3] - self.f0_lookahead_s:
            kwargs = self.settings.f0_kwargs()
            track, period = pitch.f0_track(
                self._buf, self.sample_rate, impl=self.ctx.f0_impl, **kwargs
            )
            start = self._buf_start / self.sample_rate
            self._f0 = (track, period, start, self.received_s)
            self.f0_analyses += 1
        track, period, start, _ = self._f0
        return pitch.f0_at(
            track, period, centres - start, self.settings.f0_mode, self.settings.f0_min
        )

    def _emit(self, last: int, final: bool, total: int | None = None) -> list[StreamFrame]:
        first = self._next
        batched = self.low_latency and not final
        rows = segment_features(
            self._buf,
            self._buf_start,
            first,
            last,
            total if final else None,
            self.ctx,
            include_f0=not batched,
        )
        if batched:
            rows[:, -1] = self._low_latency_f0(first, last)
        if self._norm is not None:
            rows = self._norm(rows)
        x = self.meta["input_stats"].apply(rows)
        with torch.inference_mode():
            y, self._state = self.model.stream(x, self._state)
        codes = self.meta["code_stats"].invert(y).astype(np.float32)
        if self._controller is not None and not self._controller.neutral_controls:
            from talkinghead.controls import frame_levels_db

            levels = frame_levels_db(
                self._buf,
                self.sample_rate,
                len(codes),
                self.fps,
                float(self.settings.window_s),
                start=self._frames,
                offset=self._buf_start,
            )
            codes = self._controller.process(codes, levels)
        images: list = [None] * len(codes)
        if self.render:
            images = list(self._decode(codes))
        available = self._received / self.sample_rate
        delay = self.model.input_delay
        out = []
        times = frame_times(len(codes), self.fps, start=self._frames)
        for k in range(len(codes)):
            index = self._frames + k
            row = rows[max(index - delay, 0) - first]  # the input row its code read
            out.append(StreamFrame(index, float(times[k]), codes[k], images[k], available, row))
        self._frames += len(codes)
        self._next = last + 1
        keep_from = self.ctx.segment_start(self._next)
        if keep_from > self._buf_start:
            self._buf = self._buf[keep_from - self._buf_start :].copy()
            self._buf_start = keep_from
        return out


def stream_signal(
    streamer: Streamer, signal: np.ndarray, chunk_samples: int
) -> Iterator[StreamFrame]:
    """Feed ``signal`` (at the streamer's rate) in chunks as a live microphone would, yielding
    frames as they come out; flushes at the end."""
    if chunk_samples < 1:
        raise InputError(f"chunk of {chunk_samples} samples: expected at least 1")
    for start in range(0, signal.size, chunk_samples):
        yield from streamer.push(signal[start : start + chunk_samples])
    yield from streamer.flush()


@dataclass
class LatencySummary:
    """Latency of a streamed run, in milliseconds."""

    algorithmic_ms: float  # look-ahead of the features (see algorithmic_latency_s)
    chunk_ms: float  # duration of one pushed chunk
    compute_mean_ms: float  # computing time per push (features + network [+ decode]), wall
    compute_max_ms: float
    end_to_end_p50_ms: float  # sound at a frame's centre -> frame out, per frame (wall compute)
    end_to_end_p95_ms: float
    end_to_end_max_ms: float
    # the max over frames from index input_delay on: frames 0..d-1 of a network with input
    # delay d all wait for the first feature row (83 ms), a start-up cost paid once per stream
    end_to_end_max_steady_ms: float
    compute_cpu_mean_ms: float  # the same with CPU time: what a dedicated core would take
    compute_cpu_max_ms: float
    end_to_end_cpu_p50_ms: float
    end_to_end_cpu_p95_ms: float
    end_to_end_cpu_max_ms: float
    end_to_end_cpu_max_steady_ms: float
    n_frames: int
    n_chunks: int
    realtime_factor: float  # audio seconds / computing seconds (wall)

    def lines(self) -> list[str]:
        return [
            f"algorithmic latency (look-ahead): {self.algorithmic_ms:.1f} ms",
            f"chunk: {self.chunk_ms:.1f} ms; computing per chunk: mean {self.compute_mean_ms:.2f}"
            f" ms, max {self.compute_max_ms:.2f} ms ({self.n_chunks} chunks)",
            f"audio in -> frame out: median {self.end_to_end_p50_ms:.1f} ms, 95th percentile "
            f"{self.end_to_end_p95_ms:.1f} ms, max {self.end_to_end_max_ms:.1f} ms "
            f"({self.end_to_end_max_steady_ms:.1f} ms after the start-up frames; "
            f"{self.n_frames} frames)",
            f"with CPU time instead of wall time (a dedicated core): computing per chunk mean "
            f"{self.compute_cpu_mean_ms:.2f} ms, max {self.compute_cpu_max_ms:.2f} ms; audio in "
            f"-> frame out median {self.end_to_end_cpu_p50_ms:.1f} ms, 95th percentile "
            f"{self.end_to_end_cpu_p95_ms:.1f} ms, max {self.end_to_end_cpu_max_ms:.1f} ms",
            f"speed: {self.realtime_factor:.1f}x real time",
        ]


def latency_summary(
    streamer: Streamer, frames: list[StreamFrame], chunk_samples: int
) -> LatencySummary:
    """End-to-end latency of each frame on one core fed in real time: chunk ``k`` is complete
    when its last sample has arrived, its computing starts then or when the previous chunk's
    computing ends, whichever is later (a backlog delays what follows), and a frame is out when
    the computing of the chunk that emitted it ends. Latency = that moment - the frame's centre.
    """
    log = streamer.chunk_log
    if not frames or not log:
        raise InputError("latency_summary: no frames were streamed")
    centres = np.array([f.time for f in frames])
    steady = np.array([f.index for f in frames]) >= streamer.model.input_delay
    stats = {}
    for key, name in (("seconds", ""), ("cpu_seconds", "_cpu")):
        compute = np.array([c[key] for c in log])
        done, out = 0.0, []
        for chunk, seconds in zip(log, compute, strict=True):
            done = max(done, chunk["received_s"]) + seconds
            out += [done] * chunk["frames"]
        total = (np.array(out[: len(centres)]) - centres) * 1000.0
        stats[f"compute{name}_mean_ms"] = float(compute.mean() * 1000.0)
        stats[f"compute{name}_max_ms"] = float(compute.max() * 1000.0)
        stats[f"end_to_end{name}_p50_ms"] = float(np.percentile(total, 50))
        stats[f"end_to_end{name}_p95_ms"] = float(np.percentile(total, 95))
        stats[f"end_to_end{name}_max_ms"] = float(total.max())
        stats[f"end_to_end{name}_max_steady_ms"] = float(
            total[steady].max() if steady.any() else total.max()
        )
    busy = sum(c["seconds"] for c in log)
    return LatencySummary(
        algorithmic_ms=streamer.latency_s * 1000.0,
        chunk_ms=chunk_samples / streamer.sample_rate * 1000.0,
        n_frames=len(frames),
        n_chunks=len(log),
        realtime_factor=float(streamer.received_s / max(busy, 1e-9)),
        **stats,
    )


def streaming_lookahead_ms(model, meta: dict, sr: int) -> float | None:
    """Algorithmic latency of a causal network in the low-latency streaming mode (ms): the
    features' look-ahead less its input delay; None for a network that needs the whole
    utterance (a B layer)."""
    if not model.causal:
        return None
    fps = float(meta.get("fps") or 60.0)
    seconds = algorithmic_latency_s(
        int(sr), fps, feature_settings(meta), low_latency=True, input_delay=model.input_delay
    )
    return round(1000.0 * seconds, 1)
