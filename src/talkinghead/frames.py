"""Clips split into paired audio and image frames at the video rate (paper 2.1, Fig. 2).

Video frame ``i`` covers ``[i/fps, (i+1)/fps)`` and is time-stamped at its centre,
``t_i = (i + 0.5) / fps``. Its paired audio frame is the window of ``window_s``
seconds (paper: 33.3 ms) centred on ``t_i``; at 60 fps consecutive windows are
16.7 ms apart, the paper's stride. Audio and video of a clip differ in length by
a few frames: both are trimmed to the shorter and the trim is recorded.

The images and the speech stay in the clip's own files: a paired clip is stored as a small
``.npz`` of what the clip does not hold (no decoded frames, no audio samples), and its frames
are decoded from the video when they are read (:func:`iter_images`, :func:`load_images`):

=================  ==========================  ======================================
key                shape, dtype                meaning
=================  ==========================  ======================================
``video``          str                         the clip's video file
``audio_source``   str                         its separate wav ("": the video's track)
``frame_times``    (F,) float64                t_i in seconds
``window_starts``  (F,) int64                  first sample of each paired audio frame
``window``         scalar                      audio frame length in samples
``n_samples``      scalar                      audio samples kept (F / fps seconds)
``frame_size``     (2,) int                    (H, W) of the video frames
``sr``, ``fps``    scalars                     sample rate (Hz), frame rate (frames/s)
``n_video``        scalar                      video frames before trimming
``n_audio``        scalar                      audio frames before trimming
=================  ==========================  ======================================

The two paths are stored relative to the ``.npz``'s folder (lexically, as
:func:`os.path.relpath` gives them), so the record can be read from any working directory and
moves with the tree it sits in.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from talkinghead.audio import load_audio
from talkinghead.errors import InputError
from talkinghead.io import write_npz
from talkinghead.video import iter_frames, probe_video

PAPER_WINDOW_S = 1.0 / 30.0  # 33.3 ms


def frame_times(n_frames: int, fps: float, start: int = 0) -> np.ndarray:
    """Centre times ``(i + 0.5) / fps`` of the ``n_frames`` video frames ``start, start + 1,
    ...``, in seconds, ``(n,)`` float64 (a stream asks for its newest frames only).

    This is the one clock of the project: the corpus pairing, the features, the networks'
    outputs, synthesis and streaming all stamp frame ``i`` at its centre.
    """
    if n_frames < 0 or not fps > 0:
        raise InputError(f"frame_times: need n_frames >= 0 and fps > 0, got {n_frames}, {fps}")
    return (np.arange(start, start + int(n_frames), dtype=np.float64) + 0.5) / float(fps)


#: The two roundings of :func:`frame_count`.
ROUNDINGS = ("floor", "ceil")


def frame_count(n_samples: int, sr: int, fps: float, *, rounding: str) -> int:
    """How many video frames ``n_samples`` of audio at ``sr`` Hz make at ``fps``.

    ``rounding="floor"``: the whole frame intervals ``[i/fps, (i+1)/fps)`` the audio covers.
    The corpus pairing uses it (:func:`pair_clip`, SAVEE's index): a paired frame needs its
    whole interval of speech, so a recording's partial last interval is no frame.

    ``rounding="ceil"``: the frames whose start ``i/fps`` lies inside the audio. Synthesis
    and streaming use it: every instant of the recording gets a face, the last frame's
    audio window running into the zero padding.

    A tolerance (1e-6 frames for floor, 1e-9 for ceil) keeps an exact multiple of the frame
    period from rounding the wrong way through floating-point error.
    """
    if rounding == "floor":
        return int(np.floor(n_samples / sr * fps + 1e-6))
    if rounding == "ceil":
        return int(np.ceil(n_samples * float(fps) / sr - 1e-9))
    raise ValueError(f"frame_count: rounding must be one of {ROUNDINGS}, got {rounding!r}")


def _window_length(window_s: float, sr: int) -> int:
    width = int(round(window_s * sr))
    if width < 1:
        raise InputError(f"audio window of {window_s} s is shorter than one sample at {sr} Hz")
    return width


def window_starts(times: np.ndarray, sr: int, window_s: float = PAPER_WINDOW_S) -> np.ndarray:
    """First sample ``(F,)`` int64 of the ``window_s`` windows centred on ``times`` (seconds);
    negative at the start of the clip (the window runs into the zero padding)."""
    width = _window_length(window_s, sr)
    return np.round(np.asarray(times) * sr).astype(np.int64) - width // 2


def windows_at(signal: np.ndarray, starts: np.ndarray, width: int) -> np.ndarray:
    """The ``width``-sample windows of ``signal`` from ``starts``, zero-padded outside it:
    ``(len(starts), width)`` float32."""
    padded = np.concatenate([np.zeros(width, np.float32), signal.astype(np.float32)])
    padded = np.concatenate([padded, np.zeros(width, np.float32)])
    index = np.asarray(starts)[:, None] + width + np.arange(width)[None, :]
    return padded[index]


def audio_frames(
    signal: np.ndarray, sr: int, times: np.ndarray, window_s: float = PAPER_WINDOW_S
) -> np.ndarray:
    """Windows of ``window_s`` seconds centred on ``times`` (zero-padded at the edges).

    Returns ``(len(times), round(window_s * sr))`` float32.
    """
    width = _window_length(window_s, sr)
    return windows_at(signal, window_starts(times, sr, window_s), width)


def _relative_to(target: str, folder: Path) -> str:
    if not target:
        return ""
    return os.path.relpath(os.path.abspath(target), os.path.abspath(folder))


def _resolved_from(stored: str, folder: Path) -> str:
    if not stored or os.path.isabs(stored):
        return stored
    return os.path.normpath(os.path.join(folder, stored))


@dataclass
class PairedClip:
    """A clip as paired frames; see the module docstring for the fields.

    The images and the audio are read from the clip's files on first use (``images``,
    ``audio``, ``audio_frames``); :func:`iter_images` streams the images instead.
    """

    video: str
    audio_source: str
    frame_times: np.ndarray
    window_starts: np.ndarray
    window: int
    n_samples: int
    frame_size: tuple[int, int]
    sr: int
    fps: float
    n_video: int
    n_audio: int
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def n_frames(self) -> int:
        return len(self.frame_times)

    @property
    def images(self) -> np.ndarray:
        """All ``(F, H, W, 3)`` uint8 RGB frames, decoded from the video (:func:`load_images`)."""
        return load_images(self)

    @property
    def audio(self) -> np.ndarray:
        """The speech ``(n_samples,)`` float32, read from the clip and trimmed to F / fps s."""
        if "audio" not in self._cache:
            signal, sr = load_audio(self.audio_source or self.video)
            if sr != self.sr or len(signal) < self.n_samples:
                raise InputError(
                    f"{self.audio_source or self.video}: the audio changed since the clip was "
                    f"paired ({len(signal)} samples at {sr} Hz; paired: {self.n_samples} at "
                    f"{self.sr} Hz); pair the clip again"
                )
            self._cache["audio"] = signal[: self.n_samples]
        return self._cache["audio"]

    @property
    def audio_frames(self) -> np.ndarray:
        """The paired audio frames ``(F, window)`` float32."""
        return windows_at(self.audio, self.window_starts, self.window)

    def save(self, path: str | os.PathLike) -> None:
        """Write the clip's ``.npz`` (no images, no audio), atomically."""
        path = Path(path)
        write_npz(
            path,
            {
                "video": np.array(_relative_to(self.video, path.parent)),
                "audio_source": np.array(_relative_to(self.audio_source, path.parent)),
                "frame_times": self.frame_times,
                "window_starts": self.window_starts,
                "window": self.window,
                "n_samples": self.n_samples,
                "frame_size": np.array(self.frame_size),
                "sr": self.sr,
                "fps": self.fps,
                "n_video": self.n_video,
                "n_audio": self.n_audio,
            },
        )


def pair_clip(
    video_path: str | os.PathLike,
    audio_path: str | os.PathLike | None = None,
    window_s: float = PAPER_WINDOW_S,
) -> PairedClip:
    """Split a clip into paired audio and image frames.

    ``audio_path`` is the separate wav (SAVEE ``AudioData``); ``None`` takes the
    video's own audio track. The frame rate and frame count are read from the video file
    (its frames are not kept: they are decoded again when read).
    """
    info = probe_video(video_path)
    fps = info["fps"]
    signal, sr = load_audio(audio_path if audio_path is not None else video_path)
    n_aud = frame_count(len(signal), sr, fps, rounding="floor")
    if n_aud < 1:
        raise InputError(f"{audio_path or video_path}: audio shorter than one video frame")
    if info["n_frames"] < 1:
        raise InputError(f"{video_path}: the video holds no frames")
    n = min(info["n_frames"], n_aud)
    times = frame_times(n, fps)
    width, height = info["size"]
    clip = PairedClip(
        video=str(video_path),
        audio_source="" if audio_path is None else str(audio_path),
        frame_times=times,
        window_starts=window_starts(times, sr, window_s),
        window=_window_length(window_s, sr),
        n_samples=int(round(n / fps * sr)),
        frame_size=(int(height), int(width)),
        sr=int(sr),
        fps=float(fps),
        n_video=int(info["n_frames"]),
        n_audio=n_aud,
    )
    clip._cache["audio"] = signal[: clip.n_samples]
    return clip


def load_paired(path: str | os.PathLike) -> PairedClip:
    """Read a clip written by :meth:`PairedClip.save` (its images stay in the video until
    read: :func:`iter_images`, :func:`load_images` or ``.images``)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: frames file not found")
    try:
        with np.load(path, allow_pickle=False) as data:
            return PairedClip(
                video=_resolved_from(str(data["video"]), path.parent),
                audio_source=_resolved_from(str(data["audio_source"]), path.parent),
                frame_times=data["frame_times"],
                window_starts=data["window_starts"],
                window=int(data["window"]),
                n_samples=int(data["n_samples"]),
                frame_size=tuple(int(v) for v in data["frame_size"]),
                sr=int(data["sr"]),
                fps=float(data["fps"]),
                n_video=int(data["n_video"]),
                n_audio=int(data["n_audio"]),
            )
    except (OSError, KeyError, ValueError) as exc:
        raise InputError(f"{path}: not a frames file ({exc})") from exc


def _paired(clip: PairedClip | str | os.PathLike) -> PairedClip:
    return clip if isinstance(clip, PairedClip) else load_paired(clip)


def iter_images(
    clip: PairedClip | str | os.PathLike, indices: Sequence[int] | None = None
) -> Iterator[np.ndarray]:
    """The clip's video frames, decoded from its video one at a time: ``(H, W, 3)`` uint8 RGB.

    ``clip``: a :class:`PairedClip` or the path of its ``.npz``. ``indices``: ascending frame
    numbers below ``n_frames`` (``None``: all ``n_frames``, the video's trailing unpaired
    frames left out). This is the one reader of a clip's frames; nothing is kept in memory.
    """
    clip = _paired(clip)
    n = clip.n_frames
    if indices is None:
        wanted = np.arange(n)
    else:
        wanted = np.asarray(indices, dtype=np.int64).reshape(-1)
        if wanted.size and (wanted.min() < 0 or wanted.max() >= n):
            bad = wanted[(wanted < 0) | (wanted >= n)][0]
            raise InputError(f"{clip.video}: frame {bad} out of range (clip has {n})")
    for frame in iter_frames(clip.video, wanted):
        if frame.shape[:2] != tuple(clip.frame_size):
            raise InputError(
                f"{clip.video}: frames are {frame.shape[1]}x{frame.shape[0]}, but the clip was "
                f"paired at {clip.frame_size[1]}x{clip.frame_size[0]}; pair the clip again"
            )
        yield frame


def load_images(
    clip: PairedClip | str | os.PathLike, indices: Sequence[int] | None = None
) -> np.ndarray:
    """:func:`iter_images` stacked: ``(len(indices) or F, H, W, 3)`` uint8 RGB."""
    clip = _paired(clip)
    frames = list(iter_images(clip, indices))
    if not frames:
        return np.zeros((0, *clip.frame_size, 3), np.uint8)
    return np.stack(frames)


def load_frame(clip: PairedClip | str | os.PathLike, index: int) -> np.ndarray:
    """Frame ``index`` of a paired clip as ``(H, W, 3)`` uint8."""
    return load_images(clip, [int(index)])[0]
