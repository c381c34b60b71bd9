"""The stored features, codes and annotations paired up for learning (paper 4.1-4.2).

The workflow stores one ``.npy`` of input features (frames x dims) and one ``.npz`` of facial
codes (key ``codes``, frames x D: the AAM's shape, then its appearance components) per clip.
This module pairs them by clip and split (:func:`load_split_data`), standardises them with the
training clips' statistics, and pairs the landmark annotations of the training clips with their
frames for the AAM (:func:`annotated_training_frames`). A clip excluded from an input (an empty
feature file: no phone labels) is left out by name.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from talkinghead.errors import InputError
from talkinghead.savee import EMOTION_CODES
from talkinghead.training import NormStats, fit_stats

log = logging.getLogger(__name__)


@dataclass
class SplitData:
    """Inputs and codes of the clips of one split, in clip order."""

    clips: list[str]
    inputs: list[np.ndarray]  # (frames, n_in) each
    codes: list[np.ndarray]  # (frames, D) each


def clip_of(path: str | os.PathLike) -> str:
    return Path(path).name.split(".")[0]


def load_codes(path: str | os.PathLike) -> np.ndarray:
    """The ``(frames, D)`` facial codes stored for a clip."""
    with np.load(path) as data:
        return np.asarray(data["codes"], dtype=np.float64)


def load_split_data(
    feature_paths: Sequence[str], code_paths: Sequence[str], split: dict[str, str]
) -> dict[str, SplitData]:
    """Pair features and codes by clip and group them by split (``train``/``val``/``test``)."""
    codes = {clip_of(p): p for p in code_paths}
    out = {name: SplitData([], [], []) for name in ("train", "val", "test")}
    for path in feature_paths:
        clip = clip_of(path)
        x = np.load(path)
        if len(x) == 0:
            log.warning("%s: no input features (excluded from this input)", clip)
            continue
        y = load_codes(codes[clip])
        if len(x) != len(y):
            raise InputError(f"{path}: {len(x)} feature frames but {len(y)} code frames")
        part = out[split[clip]]
        part.clips.append(clip)
        part.inputs.append(np.asarray(x, dtype=np.float64))
        part.codes.append(y)
    for name, part in out.items():
        if not part.clips and name != "test":
            raise InputError(f"no {name} clips with features and codes")
    return out


def load_stats(path: str | os.PathLike) -> NormStats:
    """Normalisation statistics stored by the feature_stats rule."""
    with np.load(path) as data:
        return NormStats(np.asarray(data["mean"]), np.asarray(data["std"]))


def without_emotion(
    data: dict[str, SplitData], x_stats: NormStats, n_emotions: int = len(EMOTION_CODES)
) -> tuple[dict[str, SplitData], NormStats]:
    """Phonetic inputs without their last ``n_emotions`` columns, the emotion one-hot (the
    phones-only baseline), with the statistics cut to match."""
    if len(x_stats.mean) <= n_emotions:
        raise InputError(f"inputs of {len(x_stats.mean)} dims have no emotion one-hot to drop")
    keep = len(x_stats.mean) - n_emotions
    cut = {
        name: SplitData(part.clips, [x[:, :keep] for x in part.inputs], part.codes)
        for name, part in data.items()
    }
    return cut, NormStats(x_stats.mean[:keep], x_stats.std[:keep])


def standardised(data: SplitData, x_stats: NormStats, y_stats: NormStats):
    return [x_stats.apply(x) for x in data.inputs], [y_stats.apply(y) for y in data.codes]


def code_stats(train: SplitData) -> NormStats:
    """Facial-code statistics of the training clips (paper: predictions mapped back with them)."""
    return fit_stats(train.codes)


def annotated_training_frames(
    annotations: str | os.PathLike, frame_paths: Sequence[str], max_frames: int, seed: int
) -> tuple[Iterator[np.ndarray], np.ndarray]:
    """The annotated frames of the training clips (``frame_paths``: their paired ``.npz``) with
    their shapes.

    At most ``max_frames`` (a seeded random choice) are returned; annotations of other clips
    (validation, test) are never used. Returns ``(frames, shapes)``: the RGB frames as an
    iterator that decodes them from the clips' videos one at a time (clip by clip, in clip
    and frame order; :func:`talkinghead.frames.iter_images`), and their ``(n, 68, 2)``
    shapes in the same order.
    """
    from talkinghead.frames import iter_images, load_paired

    with np.load(annotations) as data:
        clips, frames, shapes = data["clips"], data["frames"], data["shapes"]
    paths = {clip_of(p): p for p in frame_paths}
    keep = np.flatnonzero(np.isin(clips, list(paths)))
    if len(keep) == 0:
        raise InputError(f"{annotations}: no annotated frame belongs to a training clip")
    if len(keep) > max_frames:
        keep = np.sort(np.random.default_rng(seed).choice(keep, size=max_frames, replace=False))
    order = sorted(keep.tolist(), key=lambda i: (str(clips[i]), int(frames[i])))
    by_clip: dict[str, list[int]] = {}
    for i in order:
        by_clip.setdefault(str(clips[i]), []).append(int(frames[i]))
    for clip, numbers in by_clip.items():
        if len(set(numbers)) != len(numbers):
            raise InputError(f"{annotations}: clip {clip} has a frame annotated twice")
    paired = {clip: load_paired(paths[clip]) for clip in by_clip}

    def stream() -> Iterator[np.ndarray]:
        for clip, numbers in by_clip.items():
            yield from iter_images(paired[clip], numbers)

    return stream(), shapes[order]
