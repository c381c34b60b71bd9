"""iBUG ``.pts`` landmark files with the 68 Multi-PIE points (paper 3.2).

In memory a shape is a ``(68, 2)`` float array of ``(x, y)`` pixel coordinates,
0-based (pixel centres at integers). On disk ``.pts`` files are 1-based, as the
iBUG annotations and menpo's importer assume.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from talkinghead.errors import InputError

N_POINTS = 68

#: The inner-lip contour of the 68-point iBUG markup (points 60..67).
INNER_LIP = np.arange(60, 68)


def write_pts(path: str | os.PathLike, points: np.ndarray) -> None:
    """Write a ``(n, 2)`` array of 0-based ``(x, y)`` pixels as a 1-based ``.pts`` file.

    The file is written all or nothing (:func:`talkinghead.io.write_text_atomic`), so a
    crash never leaves a half-written annotation behind.
    """
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 2:
        raise InputError(f"{path}: landmarks must be (n, 2), got {points.shape}")
    from talkinghead.io import write_text_atomic

    lines = ["version: 1", f"n_points: {len(points)}", "{"]
    lines += [f"{x + 1:.3f} {y + 1:.3f}" for x, y in points]
    lines.append("}")
    write_text_atomic(path, "\n".join(lines) + "\n", "landmark file")


def read_pts(path: str | os.PathLike) -> np.ndarray:
    """Read a 1-based ``.pts`` file into a ``(n, 2)`` array of 0-based ``(x, y)`` pixels."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise InputError(f"{path}: cannot read landmark file ({exc.strerror})") from exc
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a .pts file (binary data, not text)") from None
    try:
        body = text[text.index("{") + 1 : text.rindex("}")]
        values = [float(v) for v in body.split()]
    except ValueError as exc:
        raise InputError(f"{path}: not a .pts file (expected 'x y' pairs in braces)") from exc
    if len(values) % 2:
        raise InputError(f"{path}: odd number of coordinates ({len(values)})")
    points = np.array(values, dtype=float).reshape(-1, 2) - 1.0
    declared = [ln for ln in text.splitlines() if ln.strip().startswith("n_points")]
    if declared:
        value = declared[0].split(":", 1)[1].strip() if ":" in declared[0] else ""
        if not value.isdigit():
            raise InputError(f"{path}: n_points {value!r} is not a whole number")
        n = int(value)
        if n != len(points):
            raise InputError(f"{path}: header says {n} points, file holds {len(points)}")
    return points


def validate_shape(
    points: np.ndarray, frame_size: tuple[int, int], where: str = "landmarks"
) -> np.ndarray:
    """Check a shape has 68 finite points inside a ``(height, width)`` frame; return it.

    Raises :class:`InputError` naming ``where`` and the first problem found.
    """
    points = np.asarray(points, dtype=float)
    if points.shape != (N_POINTS, 2):
        raise InputError(f"{where}: expected {N_POINTS} points, got {len(points)}")
    if not np.all(np.isfinite(points)):
        raise InputError(f"{where}: landmarks contain NaN or infinite values")
    height, width = frame_size
    outside = (
        (points[:, 0] < -0.5)
        | (points[:, 0] > width - 0.5)
        | (points[:, 1] < -0.5)
        | (points[:, 1] > height - 0.5)
    )
    if outside.any():
        i = int(np.flatnonzero(outside)[0])
        raise InputError(
            f"{where}: point {i + 1} at ({points[i, 0]:.1f}, {points[i, 1]:.1f}) lies outside "
            f"the {width}x{height} frame"
        )
    return points


def interocular_distance(points: np.ndarray) -> np.ndarray:
    """Distance between the outer eye corners (points 37 and 46), for ``(..., 68, 2)`` shapes."""
    points = np.asarray(points, dtype=float)
    return np.linalg.norm(points[..., 36, :] - points[..., 45, :], axis=-1)


def mouth_opening(points: np.ndarray) -> np.ndarray:
    """Inner-lip opening in pixels (mean gap of the three inner-lip point pairs), ``(...,)``."""
    points = np.asarray(points, dtype=float)
    upper = points[..., [61, 62, 63], 1]
    lower = points[..., [67, 66, 65], 1]
    return np.mean(lower - upper, axis=-1)


def annotation_path(folder: str | os.PathLike, speaker: str, clip: str, frame: int) -> Path:
    """Path of the annotation of 0-based ``frame`` of ``clip``: ``<spk>/<clip>/<frame:05d>.pts``."""
    return Path(folder) / speaker / clip / f"{frame:05d}.pts"


def ingest_annotations(
    folder: str | os.PathLike,
    speaker: str,
    clips: dict[str, tuple[int, int, int]],
) -> tuple[list[tuple[str, int]], np.ndarray]:
    """Read and validate every annotation under ``<folder>/<speaker>/<clip>/<frame>.pts``.

    Parameters
    ----------
    folder : the annotations root (SAVEE-layout corpora: ``<root>/Landmarks``).
    speaker : speaker id.
    clips : clip id -> ``(n_frames, height, width)`` of the clips that may be annotated.

    Returns
    -------
    keys : ``(clip, frame)`` of each annotation, sorted.
    shapes : ``(n, 68, 2)`` float32, 0-based ``(x, y)`` pixels.

    Each file is checked (68 finite points inside the frame, a known clip, a frame
    that exists); the first bad file raises :class:`InputError` naming it.
    """
    base = Path(folder) / speaker
    if not base.is_dir():
        raise InputError(f"{base}: annotation folder not found")
    keys, shapes = [], []
    for clip_dir in sorted(p for p in base.iterdir() if p.is_dir()):
        for path in sorted(clip_dir.glob("*.pts")):
            if clip_dir.name not in clips:
                raise InputError(f"{path}: unknown clip {clip_dir.name!r}")
            try:
                frame = int(path.stem)
            except ValueError:
                raise InputError(
                    f"{path}: file name must be the frame index, e.g. 00042.pts"
                ) from None
            n_frames, height, width = clips[clip_dir.name]
            if not 0 <= frame < n_frames:
                raise InputError(
                    f"{path}: frame {frame} does not exist (clip has {n_frames} frames)"
                )
            shapes.append(validate_shape(read_pts(path), (height, width), where=str(path)))
            keys.append((clip_dir.name, frame))
    if not keys:
        raise InputError(f"{base}: no .pts annotations found")
    return keys, np.asarray(shapes, dtype=np.float32)


def annotation_summary(keys: list[tuple[str, int]], split: dict[str, str]):
    """Annotated frames and clips per split: a DataFrame with ``split``, ``annotated_frames``,
    ``annotated_clips``; ``keys``: ``(clip, frame)`` as :func:`ingest_annotations` gives them,
    ``split``: clip -> split name."""
    import pandas as pd

    table = pd.DataFrame(keys, columns=["clip", "frame"])
    table["split"] = table["clip"].map(split)
    return (
        table.groupby("split")
        .agg(annotated_frames=("frame", "size"), annotated_clips=("clip", "nunique"))
        .reset_index()
    )


def annotation_accuracy(
    clips: np.ndarray, frames: np.ndarray, shapes: np.ndarray, truth: dict[str, np.ndarray]
):
    """Annotations against the true landmarks of the same frames (a generated corpus): the
    median and 95th percentile of the point-to-point error in % of the truth's inter-ocular
    distance (outer eye corners), overall and per iBUG region, as a DataFrame (``region``,
    ``median_pct_iod``, ``p95_pct_iod``, ``frames``). ``clips``, ``frames`` ``(n,)`` and
    ``shapes`` ``(n, 68, 2)``: as ``annotations.npz`` holds them; ``truth``: clip -> its true
    landmarks ``(F, 68, 2)``, pixels."""
    import pandas as pd

    from talkinghead.annotate.mapping import error_table, normalised_errors

    missing = sorted(set(np.asarray(clips, dtype=str)) - set(truth))
    if missing:
        raise InputError(f"no true landmarks for the annotated clips {missing[:5]}")
    true = np.stack([truth[c][int(f)] for c, f in zip(clips, frames, strict=True)])
    table = error_table(normalised_errors(shapes, true))
    return pd.DataFrame(
        [
            {"region": name, "median_pct_iod": 100 * row["median"], "p95_pct_iod": 100 * row["p95"]}
            for name, row in table.items()
        ]
    ).assign(frames=len(true))


def select_frames_to_annotate(
    clip_frames: dict[str, int], n: int, seed: int
) -> list[tuple[str, int]]:
    """A seeded random choice of ``n`` distinct ``(clip, frame)`` pairs (paper: 5,400 frames).

    ``clip_frames`` maps each training clip to its frame count. Sorted by clip and frame.
    """
    pool = [(c, f) for c in sorted(clip_frames) for f in range(clip_frames[c])]
    if n > len(pool):
        raise InputError(f"cannot choose {n} frames to annotate from {len(pool)} training frames")
    rng = np.random.default_rng(seed)
    chosen = rng.choice(len(pool), size=n, replace=False)
    return sorted(pool[i] for i in chosen)
