"""Reading and writing video with the bundled ffmpeg (``imageio-ffmpeg``).

Frames are ``(height, width, 3)`` uint8 RGB arrays; a clip is ``(frames, height,
width, 3)``. Writers go to a temporary file that is renamed when complete, so an
interrupted run never leaves a half-written video under the final name.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable
from pathlib import Path

import imageio_ffmpeg
import numpy as np

from talkinghead.audio import write_wav
from talkinghead.errors import InputError


def probe_video(path: str | os.PathLike) -> dict:
    """Frame rate (``fps``), ``size`` (width, height) and ``n_frames`` of a video file."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: video file not found")
    try:
        reader = imageio_ffmpeg.read_frames(str(path))
        meta = next(reader)
        reader.close()
        n_frames, _ = imageio_ffmpeg.count_frames_and_secs(str(path))
    except (RuntimeError, OSError, StopIteration) as exc:
        raise InputError(f"{path}: cannot read video ({str(exc).splitlines()[0]})") from exc
    return {"fps": float(meta["fps"]), "size": tuple(meta["size"]), "n_frames": int(n_frames)}


def read_video(path: str | os.PathLike) -> tuple[np.ndarray, float]:
    """Decode all frames of a video.

    Returns ``(frames, fps)``: ``(n, height, width, 3)`` uint8 RGB and frames per second.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: video file not found")
    try:
        reader = imageio_ffmpeg.read_frames(str(path), pix_fmt="rgb24")
        meta = next(reader)
        width, height = meta["size"]
        frames = [np.frombuffer(buf, np.uint8).reshape(height, width, 3) for buf in reader]
    except (RuntimeError, OSError, StopIteration, ValueError) as exc:
        raise InputError(f"{path}: cannot read video ({str(exc).splitlines()[0]})") from exc
    if not frames:
        raise InputError(f"{path}: the video holds no frames")
    return np.stack(frames), float(meta["fps"])


def write_video(
    path: str | os.PathLike,
    frames: Iterable[np.ndarray],
    fps: float,
    audio: tuple[np.ndarray, int] | None = None,
    quality: str = "high",
) -> Path:
    """Encode RGB frames (each ``(h, w, 3)`` uint8) to ``path``, with optional mono audio.

    ``.mp4`` gets H.264 (yuv420p, browser-playable) with AAC audio; ``.avi`` gets
    MJPEG with PCM audio, as SAVEE's clips carry. ``audio`` is ``(signal, sr)``.
    ``quality="fast"`` trades size for speed (x264 ``ultrafast``, the fast AAC coder), for
    synthesis on the command line; ``"high"`` is for the corpus and the stimuli.
    Encoding is single-threaded so that a rerun writes the same bytes.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    iterator = iter(frames)
    try:
        first = np.asarray(next(iterator))
    except StopIteration:
        raise InputError(f"{path}: no frames to write") from None
    height, width = first.shape[:2]
    suffix = path.suffix.lower()
    if suffix == ".avi":
        codec, audio_codec = "mjpeg", "pcm_s16le"
        params = ["-q:v", "2" if quality == "high" else "5", "-threads", "1"]
        params += ["-fflags", "+bitexact"]
    elif suffix == ".mp4":
        codec, audio_codec = "libx264", "aac"
        if quality == "high":
            params = ["-crf", "18", "-preset", "veryfast", "-threads", "1"]
        else:
            params = ["-crf", "23", "-preset", "ultrafast", "-threads", "1"]
            params += ["-aac_coder", "fast"] if audio is not None else []
        params += ["-fflags", "+bitexact", "-movflags", "+faststart"]
    else:
        raise InputError(f"{path}: unsupported video extension {suffix!r} (use .mp4 or .avi)")
    tmp = path.with_name(path.name + ".part" + suffix)
    with tempfile.TemporaryDirectory() as scratch:
        audio_path = None
        if audio is not None:
            audio_path = os.path.join(scratch, "audio.wav")
            write_wav(audio_path, audio[0], audio[1])
        writer = imageio_ffmpeg.write_frames(
            str(tmp),
            (width, height),
            fps=fps,
            codec=codec,
            pix_fmt_out="yuvj420p" if codec == "mjpeg" else "yuv420p",
            macro_block_size=1 if codec == "mjpeg" else 2,
            audio_path=audio_path,
            audio_codec=audio_codec if audio_path else None,
            output_params=params,
            ffmpeg_log_level="error",
        )
        writer.send(None)
        try:
            writer.send(np.ascontiguousarray(first, dtype=np.uint8))
            for frame in iterator:
                writer.send(np.ascontiguousarray(frame, dtype=np.uint8))
        finally:
            writer.close()
    os.replace(tmp, path)
    return path
