"""The outputs of synthesis: code and landmark tables, the video, progress bars.

Offline synthesis (:func:`talkinghead.synthesize.synthesize`) and the streaming command
(``talkinghead stream``) write their files through :func:`write_outputs`: every output is
checked writable before any work (:func:`check_outputs`) and written all or nothing, together
(:func:`all_or_nothing`, on :func:`talkinghead.io.atomic_output`).

Tables (``.csv`` or ``.npz``): codes (:func:`write_codes`: ``frame,time,p1..pS,a1..aA``, the
AAM's S shape and A appearance components) and 68-point landmarks (:func:`write_landmarks`),
time-stamped at the frame centres (:func:`talkinghead.frames.frame_times`).
"""

from __future__ import annotations

import csv
import os
import sys
import time
from collections.abc import Callable, Iterable
from contextlib import ExitStack, contextmanager
from pathlib import Path

import numpy as np

from talkinghead import aam as aam_module
from talkinghead.errors import InputError
from talkinghead.frames import frame_times
from talkinghead.io import atomic_output, check_writable


def code_names(n_shape: int, n_appearance: int) -> list[str]:
    """Column names of a code of ``n_shape`` shape and ``n_appearance`` appearance components
    (the AAM's split): ``p1..p<n_shape>``, then ``a1..a<n_appearance>``."""
    shape = [f"p{i}" for i in range(1, n_shape + 1)]
    return shape + [f"a{i}" for i in range(1, n_appearance + 1)]


def _check_table_path(path: Path, what: str) -> str:
    suffix = path.suffix.lower()
    if suffix not in (".csv", ".npz"):
        raise InputError(f"{what} file {path}: use a .csv or .npz name")
    return suffix


def write_codes(
    path: str | os.PathLike,
    codes: np.ndarray,
    fps: float,
    n_shape: int,
) -> Path:
    """Write the code sequence ``codes`` (F, D) with time stamps; its first ``n_shape`` dims
    are the AAM's shape components, the rest its appearance components. CSV: header
    ``frame,time,p1..,a1..`` (:func:`code_names`), one row a frame; NPZ: ``codes`` (F, D)
    float32, ``times`` (F,) s, ``fps``, ``names``."""
    path = Path(path)
    suffix = _check_table_path(path, "codes")
    codes = np.asarray(codes, np.float32)
    if codes.ndim != 2 or not 0 < n_shape < codes.shape[1]:
        raise InputError(
            f"codes file {path}: codes {codes.shape} do not split at n_shape={n_shape} into "
            "shape and appearance components"
        )
    names = code_names(n_shape, codes.shape[1] - n_shape)
    times = frame_times(len(codes), fps)
    with atomic_output(path, "codes file") as tmp:
        if suffix == ".npz":
            with open(tmp, "wb") as f:
                np.savez(f, codes=codes, times=times, fps=np.float64(fps), names=np.array(names))
        else:
            with open(tmp, "w", newline="") as f:
                writer = csv.writer(f)
                writer.writerow(["frame", "time", *names])
                for i, row in enumerate(codes):
                    writer.writerow([i, f"{times[i]:.6f}", *(f"{v:.6g}" for v in row)])
    return path


def write_landmarks(
    path: str | os.PathLike, landmarks: np.ndarray, fps: float, frame_size: tuple[int, int]
) -> Path:
    """Write 68-point landmarks per frame (x, y pixels, 0-based, in a frame of ``frame_size``
    (H, W)). CSV: ``frame,time,x0,y0,...,x67,y67``; NPZ: ``landmarks`` (F, 68, 2) float32,
    ``times``, ``fps``, ``frame_size`` (H, W)."""
    path = Path(path)
    suffix = _check_table_path(path, "landmarks")
    landmarks = np.asarray(landmarks, np.float32)
    times = frame_times(len(landmarks), fps)
    with atomic_output(path, "landmarks file") as tmp:
        if suffix == ".npz":
            with open(tmp, "wb") as f:
                np.savez(
                    f,
                    landmarks=landmarks,
                    times=times,
                    fps=np.float64(fps),
                    frame_size=np.array(frame_size, np.int64),
                )
        else:
            header = ["frame", "time"]
            header += [f"{c}{k}" for k in range(landmarks.shape[1]) for c in "xy"]
            with open(tmp, "w", newline="") as f:
                writer = csv.writer(f)
                writer.writerow(header)
                for i, pts in enumerate(landmarks):
                    writer.writerow([i, f"{times[i]:.6f}", *(f"{v:.3f}" for v in pts.ravel())])
    return path


def read_codes(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """``(codes (F, D), times (F,))`` from a file written by :func:`write_codes`."""
    path = Path(path)
    if path.suffix.lower() == ".npz":
        with np.load(path) as data:
            return data["codes"], data["times"]
    table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return table[:, 2:].astype(np.float32), table[:, 1]


class Progress:
    """A one-line progress bar on a stream (stderr), drawn only when it is a terminal."""

    def __init__(self, label: str, total: int, stream=None, enabled: bool | None = None):
        self.stream = stream if stream is not None else sys.stderr
        isatty = getattr(self.stream, "isatty", lambda: False)()
        self.enabled = isatty if enabled is None else enabled
        self.label, self.total, self.last_draw, self.done = label, max(int(total), 1), 0.0, 0

    def update(self, done: int) -> None:
        self.done = done
        now = time.perf_counter()
        if not self.enabled or (now - self.last_draw < 0.1 and done < self.total):
            return
        self.last_draw = now
        frac = min(done / self.total, 1.0)
        bar = "#" * int(30 * frac)
        self.stream.write(f"\r{self.label:<10} [{bar:<30}] {100 * frac:5.1f}% {done}/{self.total}")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.update(self.total)
            self.stream.write("\n")
            self.stream.flush()


def timed_frames(frames: Iterable[np.ndarray], spent: list[float], progress: Progress | None):
    """Yield from ``frames``, adding the time spent producing them to ``spent[0]``."""
    iterator = iter(frames)
    count = 0
    while True:
        t0 = time.perf_counter()
        try:
            frame = next(iterator)
        except StopIteration:
            spent[0] += time.perf_counter() - t0
            return
        spent[0] += time.perf_counter() - t0
        count += 1
        if progress is not None:
            progress.update(count)
        yield frame


def parse_size(text: str) -> tuple[int, int]:
    """``"WxH"`` -> ``(H, W)`` (even, 16..4096 pixels), as the decoder's ``frame_size``."""
    try:
        w_text, h_text = text.lower().split("x")
        width, height = int(w_text), int(h_text)
    except ValueError:
        raise InputError(f"size {text!r}: expected WIDTHxHEIGHT, e.g. 320x256") from None
    if not (16 <= width <= 4096 and 16 <= height <= 4096) or width % 2 or height % 2:
        raise InputError(f"size {text!r}: width and height must be even, 16..4096 pixels")
    return height, width


def check_outputs(paths: dict) -> None:
    """Before any work: every output (name -> path) can be written, and no two are the same
    file; :class:`InputError` naming the first that cannot."""
    seen: dict = {}
    for name, path in paths.items():
        check_writable(path, f"{name} file")
        key = os.path.abspath(path)
        if key in seen:
            raise InputError(f"{path}: given as both the {seen[key]} and the {name} file")
        seen[key] = name


@contextmanager
def all_or_nothing(paths: dict):
    """Yield name -> temporary path for each output (name -> path); when the block ends
    without an error all are renamed into place, else all are removed
    (:func:`talkinghead.io.atomic_output`)."""
    with ExitStack() as stack:
        yield {
            name: stack.enter_context(atomic_output(path, f"{name} file"))
            for name, path in paths.items()
        }


def video_pixel_format(path: str | os.PathLike, frame_size: tuple[int, int]) -> str:
    """The pixel format to hand the encoder frames in: ``"yuv420p"`` (no colour conversion)
    for an ``.mp4`` of even size, else ``"rgb24"``."""
    even = frame_size[0] % 2 == 0 and frame_size[1] % 2 == 0
    return "yuv420p" if even and Path(path).suffix.lower() == ".mp4" else "rgb24"


def write_outputs(
    paths: dict,
    face: aam_module.FaceModel,
    fps: float,
    frame_size: tuple[int, int],
    audio: tuple[np.ndarray, int],
    *,
    codes: np.ndarray | Callable[[], np.ndarray],
    frames: Iterable[np.ndarray] | None = None,
    extra: dict[str, Callable[[Path], None]] | None = None,
) -> dict:
    """Write the outputs of a synthesis run (name -> path in ``paths``), all or nothing:
    ``"video"`` (``frames`` encoded at ``fps`` with ``audio`` = ``(signal, sr)``, H.264 + AAC
    or MJPEG; :func:`talkinghead.video.write_video`), ``"codes"`` (:func:`write_codes`),
    ``"landmarks"`` (:func:`write_landmarks`, decoded from the codes at ``frame_size``), and
    each ``extra`` name's file by its writer (called with the temporary path). ``codes``: the
    codes ``(F, D)`` (the ``face``'s shape, then appearance components), or a function giving
    them once ``frames`` is exhausted (a stream).
    ``frames`` must be consumed exactly once for ``"video"``; without a video it is drained.
    Returns the seconds spent: ``{"video": ..., "tables": ...}``."""
    spent = {}
    with all_or_nothing(paths) as tmp:  # the outputs appear together, or none does
        t0 = time.perf_counter()
        if "video" in tmp:
            from talkinghead.video import write_video

            write_video(tmp["video"], frames, fps, audio=audio, quality="fast")
        elif frames is not None:
            for _ in frames:
                pass
        t1 = time.perf_counter()
        table = codes() if callable(codes) else codes
        if "codes" in tmp:
            write_codes(tmp["codes"], table, fps, face.n_shape)
        if "landmarks" in tmp:
            shapes = aam_module.decode_landmarks(face, table, frame_size=frame_size)
            write_landmarks(tmp["landmarks"], shapes, fps, frame_size)
        for name, write in (extra or {}).items():
            write(tmp[name])
        spent.update(video=t1 - t0, tables=time.perf_counter() - t1)
    return spent
