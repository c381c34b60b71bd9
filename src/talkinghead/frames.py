"""Clips split into paired audio and image frames at the video rate (paper 2.1, Fig. 2).

Video frame ``i`` covers ``[i/fps, (i+1)/fps)`` and is time-stamped at its centre,
``t_i = (i + 0.5) / fps``. Its paired audio frame is the window of ``window_s``
seconds (paper: 33.3 ms) centred on ``t_i``; at 60 fps consecutive windows are
16.7 ms apart, the paper's stride. Audio and video of a clip differ in length by
a few frames: both are trimmed to the shorter and the trim is recorded.

A clip's frames are stored as one compressed ``.npz`` (no loose images):

=================  ==========================  ======================================
key                shape, dtype                meaning
=================  ==========================  ======================================
``images``         (F, H, W, 3) uint8          RGB video frames
``audio``          (N,) float32                mono speech, trimmed to F / fps seconds
``audio_frames``   (F, W) float32              the paired audio frames
``frame_times``    (F,) float64                t_i in seconds
``sr``, ``fps``    scalars                     sample rate (Hz), frame rate (frames/s)
``n_video``        scalar                      video frames before trimming
``n_audio``        scalar                      audio frames before trimming
=================  ==========================  ======================================
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from talkinghead.audio import load_audio
from talkinghead.errors import InputError
from talkinghead.video import read_video

PAPER_WINDOW_S = 1.0 / 30.0  # 33.3 ms


def frame_times(n_frames: int, fps: float) -> np.ndarray:
    """Centre times ``(i + 0.5) / fps`` of ``n_frames`` video frames, in seconds, ``(n,)``."""
    return (np.arange(n_frames) + 0.5) / float(fps)


def n_audio_frames(n_samples: int, sr: int, fps: float) -> int:
    """How many whole video-frame intervals the audio covers."""
    return int(np.floor(n_samples / sr * fps + 1e-6))


def audio_frames(
    signal: np.ndarray, sr: int, times: np.ndarray, window_s: float = PAPER_WINDOW_S
) -> np.ndarray:
    """Windows of ``window_s`` seconds centred on ``times`` (zero-padded at the edges).

    Returns ``(len(times), round(window_s * sr))`` float32.
    """
    width = int(round(window_s * sr))
    if width < 1:
        raise InputError(f"audio window of {window_s} s is shorter than one sample at {sr} Hz")
    starts = np.round(np.asarray(times) * sr).astype(int) - width // 2
    padded = np.concatenate([np.zeros(width, np.float32), signal.astype(np.float32)])
    padded = np.concatenate([padded, np.zeros(width, np.float32)])
    index = starts[:, None] + width + np.arange(width)[None, :]
    return padded[index]


@dataclass
class PairedClip:
    """A clip as paired frames; see the module docstring for the fields."""

    images: np.ndarray
    audio: np.ndarray
    audio_frames: np.ndarray
    frame_times: np.ndarray
    sr: int
    fps: float
    n_video: int
    n_audio: int

    @property
    def n_frames(self) -> int:
        return len(self.images)

    def save(self, path: str | os.PathLike) -> None:
        """Write the clip as compressed ``.npz``, atomically."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".part.npz")
        np.savez_compressed(
            tmp,
            images=self.images,
            audio=self.audio,
            audio_frames=self.audio_frames,
            frame_times=self.frame_times,
            sr=self.sr,
            fps=self.fps,
            n_video=self.n_video,
            n_audio=self.n_audio,
        )
        os.replace(tmp, path)


def pair_clip(
    video_path: str | os.PathLike,
    audio_path: str | os.PathLike | None = None,
    window_s: float = PAPER_WINDOW_S,
) -> PairedClip:
    """Split a clip into paired audio and image frames.

    ``audio_path`` is the separate wav (SAVEE ``AudioData``); ``None`` takes the
    video's own audio track. The frame rate is read from the video file.
    """
    images, fps = read_video(video_path)
    signal, sr = load_audio(audio_path if audio_path is not None else video_path)
    n_aud = n_audio_frames(len(signal), sr, fps)
    if n_aud < 1:
        raise InputError(f"{audio_path or video_path}: audio shorter than one video frame")
    n = min(len(images), n_aud)
    times = frame_times(n, fps)
    trimmed = signal[: int(round(n / fps * sr))]
    return PairedClip(
        images=images[:n],
        audio=trimmed,
        audio_frames=audio_frames(trimmed, sr, times, window_s),
        frame_times=times,
        sr=int(sr),
        fps=float(fps),
        n_video=len(images),
        n_audio=n_aud,
    )


def load_paired(path: str | os.PathLike) -> PairedClip:
    """Read a clip written by :meth:`PairedClip.save`."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: frames file not found")
    try:
        with np.load(path) as data:
            return PairedClip(
                images=data["images"],
                audio=data["audio"],
                audio_frames=data["audio_frames"],
                frame_times=data["frame_times"],
                sr=int(data["sr"]),
                fps=float(data["fps"]),
                n_video=int(data["n_video"]),
                n_audio=int(data["n_audio"]),
            )
    except (OSError, KeyError, ValueError) as exc:
        raise InputError(f"{path}: not a frames file ({exc})") from exc


def load_frame(path: str | os.PathLike, index: int) -> np.ndarray:
    """Frame ``index`` of a stored clip as ``(H, W, 3)`` uint8."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: frames file not found")
    with np.load(path) as data:
        images = data["images"]
    if not 0 <= index < len(images):
        raise InputError(f"{path}: frame {index} out of range (clip has {len(images)})")
    return images[index]
