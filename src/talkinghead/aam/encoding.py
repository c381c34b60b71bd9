"""Encoding frames into facial codes: clips tracked frame to frame with re-detection
(:func:`encode_clip`), and codes from known landmarks.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np

from talkinghead import detection
from talkinghead.aam.fitter import FitResult, fit_frame, fitter_levels, sample_texture
from talkinghead.aam.geometry import apply_similarity
from talkinghead.aam.model import DEFAULTS, FaceModel, project_shape, shape_from_box
from talkinghead.errors import InputError
from talkinghead.landmarks import N_POINTS


def _judge(fit: FitResult, size: tuple[int, int], threshold: float, max_std: float):
    """``None`` when a fit is acceptable, else the reason it is not."""
    if not (np.all(np.isfinite(fit.shape)) and np.isfinite(fit.error)):
        return "fit diverged"
    height, width = size
    x, y = fit.shape[:, 0], fit.shape[:, 1]
    if x.min() < -0.5 or y.min() < -0.5 or x.max() > width - 0.5 or y.max() > height - 0.5:
        return "landmarks outside the frame"
    worst = int(np.argmax(np.abs(fit.shape_weights)))
    if abs(fit.shape_weights[worst]) > max_std:
        return (
            f"implausible shape (component {worst + 1} at "
            f"{fit.shape_weights[worst]:.1f} std, limit {max_std:g})"
        )
    if fit.error > threshold:
        return f"fit error {fit.error:.2f} > {threshold:.2f}"
    return None


def encode_clip(
    model: FaceModel,
    frames: Iterable[np.ndarray],
    *,
    detector: Callable[[np.ndarray], np.ndarray | None] = detection.detect_face,
    max_iters: int | Sequence[int] | None = DEFAULTS["max_iters"],
    fail_threshold: float | None = DEFAULTS["fail_threshold"],
    max_shape_std: float = DEFAULTS["max_shape_std"],
) -> dict[str, Any]:
    """Encode every frame of a clip ``(F, H, W, 3)`` uint8 into facial codes.

    ``frames`` may be any iterable of ``(H, W, 3)`` frames, e.g. a clip streamed from its video
    (:func:`talkinghead.frames.iter_images`); it is read once, in order.

    The first frame starts from ``detector``'s face box (mapped to a shape by the
    relation learned at build time), every later frame from the last accepted fit.
    A fit is rejected when its fit error (see :class:`FitResult`) exceeds
    ``fail_threshold`` (``None``: ``model.fail_threshold``), a landmark leaves the
    frame or a shape weight exceeds ``max_shape_std``; the frame is then re-fitted
    from a new detection. A frame that still fails keeps its best fit and is
    flagged; none is dropped or filled in. When the detector finds no face, a fit
    from the training frames' mean pose is tried before the frame is failed.

    Returns a dict: ``codes`` (F, 16) float32 (shape then appearance weights, std
    units), ``landmarks`` (F, 68, 2) float32 (x, y), ``poses`` (F, 4) float32
    (similarity from the model mean shape to the frame), ``errors`` (F,) float32,
    ``status`` (list of F strings: ``"ok"``, ``"reinitialised"`` or
    ``"failed: <reason>"``), ``rejected`` (list of F strings: why the fit from the
    previous frame was rejected, ``""`` when it was not).
    """
    threshold = model.fail_threshold if fail_threshold is None else float(fail_threshold)
    fits: list[FitResult] = []
    status: list[str] = []
    rejected: list[str] = []
    last_good: FitResult | None = None
    for t, frame in enumerate(frames):
        frame = np.asarray(frame)
        if frame.ndim != 3 or frame.shape[2] != 3:
            raise InputError(f"frame {t}: expected an RGB (H, W, 3) array, got {frame.shape}")
        size = frame.shape[:2]
        tried: list[tuple[FitResult, str]] = []
        chosen: tuple[FitResult, str] | None = None
        track_reason = ""
        if last_good is not None:
            fit = fit_frame(model, frame, last_good.shape, max_iters=max_iters)
            track_reason = _judge(fit, size, threshold, max_shape_std) or ""
            if not track_reason:
                chosen = (fit, "ok")
            else:
                tried.append((fit, track_reason))
        if chosen is None:
            box = detector(frame)
            if box is not None:
                start = shape_from_box(model, box)
            else:  # no detection: still try the training frames' mean pose
                start = apply_similarity(model.mean_pose, model.mean_shape)
            fit = fit_frame(model, frame, start, max_iters=max_iters)
            reason = _judge(fit, size, threshold, max_shape_std)
            if reason is None:
                chosen = (fit, "ok" if t == 0 else "reinitialised")
            else:
                tried.append((fit, reason))
                best, why = min(tried, key=lambda item: item[0].error)
                chosen = (best, "failed: no face detected" if box is None else f"failed: {why}")
        fit, state = chosen
        if not state.startswith("failed"):
            last_good = fit
        fits.append(fit)
        status.append(state)
        rejected.append(track_reason)
    return {
        "codes": np.array([f.code for f in fits], np.float32).reshape(-1, model.n_code),
        "landmarks": np.array([f.shape for f in fits], np.float32).reshape(-1, N_POINTS, 2),
        "poses": np.array([f.pose for f in fits], np.float32).reshape(-1, 4),
        "errors": np.array([f.error for f in fits], np.float32),
        "status": status,
        "rejected": rejected,
    }


def shape_code_from_landmarks(model: FaceModel, shapes: np.ndarray) -> np.ndarray:
    """Shape part ``(F, n_shape)`` of the codes of given ``(F, 68, 2)`` shapes (pose removed,
    projected on the shape model, std units)."""
    shapes = np.asarray(shapes, dtype=float).reshape(-1, N_POINTS, 2)
    _, _, eig = model.shape_arrays()
    out = np.array([project_shape(model, s)[1] for s in shapes]).reshape(len(shapes), -1)
    return (out / np.sqrt(eig)).astype(np.float32)


def codes_from_landmarks(
    model: FaceModel, shapes: np.ndarray, frames: Iterable[np.ndarray]
) -> np.ndarray:
    """Codes ``(F, 16)`` from known (e.g. true) landmarks, with no fitting.

    The shape part is :func:`shape_code_from_landmarks`; the appearance part projects
    the frame warped with the given shape onto the appearance model. This is the
    ceiling an encoder can reach. ``frames``: any iterable of the ``F`` frames (read once).
    """
    shapes = np.asarray(shapes, dtype=float).reshape(-1, N_POINTS, 2)
    if hasattr(frames, "__len__") and len(frames) != len(shapes):
        raise InputError(f"{len(frames)} frames but {len(shapes)} shapes")
    shape_codes = shape_code_from_landmarks(model, shapes)
    final = fitter_levels(model)[-1]
    out = np.zeros((len(shapes), model.n_code), np.float32)
    n_seen = 0
    for i, frame in enumerate(frames):
        if i >= len(shapes):
            raise InputError(f"more frames than the {len(shapes)} shapes")
        values = sample_texture(model, frame, shapes[i])
        app = np.tensordot(final.components, values - final.mean, axes=([1, 2], [0, 1]))
        out[i, : model.n_shape] = shape_codes[i]
        out[i, model.n_shape :] = app / np.sqrt(final.eigenvalues)
        n_seen = i + 1
    if n_seen != len(shapes):
        raise InputError(f"{n_seen} frames but {len(shapes)} shapes")
    return out
