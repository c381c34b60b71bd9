"""The synthesis part on anyone's speech (paper section 2, Fig. 1): recording -> facial codes ->
talking-head video.

Pipeline, for a recording of any length, rate and channel count:

1. the audio is read as mono and resampled once to the rate the network was trained at
   (:attr:`talkinghead.bundle.Bundle.sample_rate`; :func:`load_speech`);
2. the 40-dim acoustic features of every video frame are computed in blocks, each from a
   stretch of signal holding the context its rows need
   (:func:`talkinghead.blockwise.blockwise_features`), so memory does not grow with the input
   beyond the signal itself and the (small) feature matrix;
3. the acoustic network maps the whole standardised feature sequence to standardised codes (a
   bidirectional network needs the whole utterance); the codes are mapped back to AAM units
   (:func:`talkinghead.training.predict_codes`; both steps: :func:`speech_codes`);
4. if another frame rate is asked for, the code sequence is resampled in time
   (:func:`resample_codes`: linear interpolation between the network's frame centres); the
   user's controls, if any, act on these codes (:mod:`talkinghead.controls`), so the video
   and both tables show the same controlled face;
5. the AAM decodes the codes into frames lazily (:func:`talkinghead.aam.iter_decode`), and the
   frames are streamed to ffmpeg with the input audio, so no more than one frame is held at a
   time; the video and the tables are written all or nothing
   (:func:`talkinghead.outputs.write_outputs`, shared with the streaming command).

The model bundle (its files, manifest and checks) is :mod:`talkinghead.bundle`; the streaming
mode, on the bundle's causal network, :mod:`talkinghead.streaming`.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from talkinghead import aam as aam_module
from talkinghead import acoustic
from talkinghead.audio import load_audio, resample, to_mono
from talkinghead.blockwise import blockwise_features
from talkinghead.bundle import Bundle, check_sample_rate
from talkinghead.errors import InputError
from talkinghead.frames import frame_count, frame_times
from talkinghead.outputs import (
    Progress,
    check_outputs,
    timed_frames,
    video_pixel_format,
    write_outputs,
)
from talkinghead.training import predict_codes

#: Input limits: the longest recording synthesized by default (the CLI's --max-duration), s,
#: and the largest sample magnitude a float recording may hold (+36 dB over full scale).
MAX_DURATION_S = 3600.0
MAX_ABS_SAMPLE = 64.0


def resample_codes(codes: np.ndarray, fps_in: float, fps_out: float, n_out: int) -> np.ndarray:
    """Codes at ``fps_out``: each output frame centre ``(j + 0.5) / fps_out`` gets the linear
    interpolation of the two input frames around it (the first/last code beyond the ends).
    ``(n_out, D)`` float32."""
    codes = np.asarray(codes, dtype=np.float64)
    if fps_in == fps_out and n_out == len(codes):
        return codes.astype(np.float32)
    t_in, t_out = frame_times(len(codes), fps_in), frame_times(n_out, fps_out)
    out = np.empty((n_out, codes.shape[1]), np.float32)
    for d in range(codes.shape[1]):
        out[:, d] = np.interp(t_out, t_in, codes[:, d])
    return out


def speech_codes(
    bundle: Bundle,
    signal: np.ndarray,
    sr: int,
    *,
    causal: bool = False,
    progress=None,
    timings: dict | None = None,
) -> np.ndarray:
    """Codes ``(F, D)`` float32 at the network's frame rate for mono ``signal`` at ``sr``
    (resampled to the bundle's rate if needed); F = frames whose start lies inside the signal.
    ``progress(rows_done)`` is called as the features are computed; ``timings`` gets the
    seconds of ``"features"`` and ``"network"``."""
    if sr != bundle.sample_rate:
        signal, sr = resample(signal, sr, bundle.sample_rate), bundle.sample_rate
    model, meta = bundle.network_for(causal)
    settings = bundle.settings
    n_frames = max(1, frame_count(signal.size, sr, bundle.fps, rounding="ceil"))
    signal = np.asarray(signal, np.float32)
    n_win = acoustic.window_length(sr, float(settings.window_s))
    if signal.size < n_win:  # shorter than one window: zero-padded to one
        signal = np.concatenate([signal, np.zeros(n_win - signal.size, np.float32)])
    t0 = time.perf_counter()
    features = blockwise_features(signal, sr, n_frames, bundle.fps, settings, progress=progress)
    t1 = time.perf_counter()
    (codes,) = predict_codes(model, [features], meta["input_stats"], meta["code_stats"])
    if timings is not None:
        timings["features"] = t1 - t0
        timings["network"] = time.perf_counter() - t1
    return codes.astype(np.float32)


@dataclass
class SynthesisResult:
    """What :func:`synthesize` made: the codes at the output rate and where things went."""

    codes: np.ndarray  # (F, D) at fps
    fps: float
    frame_size: tuple[int, int]  # (H, W)
    duration_s: float  # of the input audio
    outputs: dict = field(default_factory=dict)  # "video"/"codes"/"landmarks" -> Path
    timings: dict = field(default_factory=dict)  # seconds: load, features, network, decode, encode

    @property
    def n_frames(self) -> int:
        return len(self.codes)


def _streams_without_audio(path: str | os.PathLike) -> bool:
    """True when ffmpeg sees media streams in the file but none of them is audio."""
    import subprocess

    from talkinghead.audio import ffmpeg_exe

    try:
        proc = subprocess.run(
            [ffmpeg_exe(), "-hide_banner", "-nostdin", "-i", str(path)],
            capture_output=True,
            timeout=30,
        )
    except (OSError, subprocess.SubprocessError):
        return False
    text = proc.stderr.decode(errors="replace")
    return "Stream #" in text and "Audio:" not in text


def check_signal(signal: np.ndarray, sr: int, where: str, max_duration_s: float | None) -> None:
    """Refuse audio that cannot be speech: NaN or infinite samples, magnitudes above
    :data:`MAX_ABS_SAMPLE`, more than ``max_duration_s`` seconds, a rate outside the limits."""
    check_sample_rate(sr, f"{where}: sample rate")
    if max_duration_s is not None and signal.size / sr > max_duration_s:
        raise InputError(
            f"{where}: {signal.size / sr:.1f} s of audio exceeds the limit of {max_duration_s:g} s"
        )
    if signal.size == 0:
        return
    low, high = float(signal.min()), float(signal.max())  # (NaN propagates; no copies)
    if not (math.isfinite(low) and math.isfinite(high)):
        raise InputError(f"{where}: the audio holds NaN or infinite samples")
    peak = max(-low, high)
    if peak > MAX_ABS_SAMPLE:
        raise InputError(
            f"{where}: sample values up to {peak:.3g}, far outside [-1, 1] (limit "
            f"{MAX_ABS_SAMPLE:g}); not a recording"
        )


def load_speech(
    path: str | os.PathLike,
    sr: int,
    *,
    max_duration_s: float | None = MAX_DURATION_S,
    allow_truncated: bool = False,
) -> np.ndarray:
    """Mono float32 speech of any readable file at ``sr`` Hz; no audio / silence-only files are
    fine, an empty, unreadable, truncated (unless ``allow_truncated``), too long or
    non-finite one raises :class:`InputError` (:func:`check_signal`)."""
    try:
        signal, _ = load_audio(  # (the file's own rate is checked from its header)
            path, sr=sr, max_duration_s=max_duration_s, allow_truncated=allow_truncated
        )
    except InputError as exc:
        if _streams_without_audio(path):
            raise InputError(f"{path}: the file has no audio track (only video)") from exc
        raise
    signal = to_mono(signal)
    check_signal(signal, sr, str(path), max_duration_s)
    return signal


def synthesize(
    audio: str | os.PathLike | tuple[np.ndarray, int],
    bundle: Bundle,
    *,
    video: str | os.PathLike | None = None,
    fps: float | None = None,
    frame_size: tuple[int, int] | None = None,
    codes_path: str | os.PathLike | None = None,
    landmarks_path: str | os.PathLike | None = None,
    causal: bool = False,
    progress: bool | None = None,
    stream=None,
    max_duration_s: float | None = MAX_DURATION_S,
    allow_truncated: bool = False,
    controls=None,
    photo=None,
) -> SynthesisResult:
    """Turn a recording (a file, or ``(signal, sr)``) into codes and, if asked, an MP4/AVI
    talking head with the input's sound, a code table and a landmark table.

    ``fps``: output frame rate (default: the network's; others resample the codes in time).
    ``frame_size``: ``(H, W)`` of the video and landmarks (default: the AAM's training size).
    ``progress``: draw progress bars on ``stream`` (stderr); ``None``: only on a terminal.
    ``max_duration_s``: refuse longer recordings (:func:`check_signal`); ``allow_truncated``:
    accept a WAV/FLAC shorter than its header says (:func:`talkinghead.audio.load_audio`).
    ``controls``: a :class:`talkinghead.controls.Controls` (``None`` or neutral: the network's
    codes unchanged).
    ``photo``: a :class:`talkinghead.photo_face.PhotoFace` to animate instead of the AAM's face
    (:mod:`talkinghead.photo_face`: the frame is the photo's size, the landmark table holds
    the retargeted points; ``frame_size`` must then be left out).
    The outputs are checked writable before any work; every output is
    written all or nothing (:func:`talkinghead.io.atomic_output`): a failure leaves none.
    """
    timings: dict = {}
    t0 = time.perf_counter()
    wanted = {"video": video, "codes": codes_path, "landmarks": landmarks_path}
    wanted = {k: Path(v) for k, v in wanted.items() if v is not None}
    check_outputs(wanted)
    if isinstance(audio, tuple):
        signal, sr = audio
        signal = to_mono(np.asarray(signal, np.float32))
        if signal.size == 0:
            raise InputError("the audio is empty")
        check_signal(signal, sr, "the audio", max_duration_s)
        if sr != bundle.sample_rate:
            signal = resample(signal, int(sr), bundle.sample_rate)
    else:
        signal = load_speech(
            audio,
            bundle.sample_rate,
            max_duration_s=max_duration_s,
            allow_truncated=allow_truncated,
        )
    sr = bundle.sample_rate
    timings["load"] = time.perf_counter() - t0
    out_fps = float(fps) if fps is not None else bundle.fps
    if not (0 < out_fps <= 240):
        raise InputError(f"fps={fps!r}: expected a frame rate in (0, 240]")
    size = tuple(frame_size) if frame_size is not None else tuple(bundle.aam.frame_size)
    renderer = None
    if photo is not None:
        from talkinghead.photo_face import PhotoRenderer

        if frame_size is not None:
            raise InputError("--size and --face: the photo sets the frame size; give one")
        size, renderer = photo.size, PhotoRenderer(bundle.aam, photo)
    controller = None
    if controls is not None and not controls.is_neutral():  # (checked before any work)
        from talkinghead import controls as controls_module

        data = controls_module.bundle_control_data(bundle, causal)
        controller = controls_module.Controller(data, controls, out_fps)
    n_net = max(1, frame_count(signal.size, sr, bundle.fps, rounding="ceil"))
    bar = Progress("features", n_net, stream, progress)
    codes = speech_codes(bundle, signal, sr, causal=causal, progress=bar.update, timings=timings)
    bar.close()
    n_out = max(1, frame_count(signal.size, sr, out_fps, rounding="ceil"))
    codes = resample_codes(codes, bundle.fps, out_fps, n_out)
    if controller is not None:
        levels = controls_module.frame_levels_db(
            signal, sr, n_out, out_fps, float(bundle.settings.window_s)
        )
        codes = controller.process(codes, levels, lookahead=True)
    result = SynthesisResult(codes, out_fps, size, signal.size / sr, timings=timings)
    frames = spent = bar = None
    if "video" in wanted:  # decoded lazily, straight into the encoder's pixel format
        spent, bar = [0.0], Progress("video", n_out, stream, progress)
        pixel_format = video_pixel_format(wanted["video"], size)
        if renderer is not None:
            decoded = renderer.frames(codes, pixel_format)
        else:
            decoded = aam_module.iter_decode(
                bundle.aam, codes, frame_size=size, pixel_format=pixel_format
            )
        frames = timed_frames(decoded, spent, bar)
    audio_track = (signal, sr)
    paths, extra = wanted, None
    if renderer is not None:
        from talkinghead.photo_face import photo_outputs

        paths, extra = photo_outputs(wanted, renderer, out_fps, size, codes)
    took = write_outputs(
        paths, bundle.aam, out_fps, size, audio_track, codes=codes, frames=frames, extra=extra
    )
    if bar is not None:
        bar.close()
        timings["decode"] = spent[0]
        timings["encode"] = took["video"] - spent[0]
    result.outputs.update(wanted)
    timings["total"] = time.perf_counter() - t0
    return result
