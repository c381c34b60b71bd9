"""Scores of predicted facial-code sequences against the ground truth (paper 4.3).

Every function takes two lists of (frames, dims) arrays, one entry a clip:
predictions and ground truth, with the same frame count per clip. Pass codes
standardised with the *training* statistics (or give ``mean``/``std`` and the
functions standardise both lists first), since a correlation across the K
code dimensions depends on how each dimension is scaled.

CORR (paper 4.3; its equation survives only as an image, read here as)::

    CORR = 1/N sum_n 1/D_n sum_d corr(v_hat_dn, v_dn)

with N clips, D_n frames in clip n and v_dn the K-dim code of frame d (K = 16 for the
paper's 8 + 8), and
corr the *normalised correlation* of the two vectors of one frame:
:func:`corr_frame`. ``centred=True`` (default) takes Pearson's correlation
(each vector minus its own mean over the K dims); ``centred=False`` the
cosine similarity (uncentred normalised correlation).

The paper says CORR lies between 0 and 1; Pearson's correlation and the
cosine lie in [-1, 1], so a prediction anti-correlated with the truth scores
below 0 here (nothing is clipped at 0).

The other common reading, Pearson correlation *over time* per code dimension,
averaged over dimensions and then clips, is :func:`corr_time`.

Zero variance: a correlation with a constant vector (or a constant dimension
over time) is undefined; it is taken as 0 here, so constant predictions score
0 rather than NaN.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from talkinghead.errors import InputError


def _pairs(
    pred_list: Sequence[np.ndarray],
    true_list: Sequence[np.ndarray],
    mean: np.ndarray | None = None,
    std: np.ndarray | None = None,
) -> list[tuple[np.ndarray, np.ndarray]]:
    if len(pred_list) == 0 or len(pred_list) != len(true_list):
        raise InputError(
            f"scores need equally many (>0) predicted and true clips, "
            f"got {len(pred_list)} and {len(true_list)}"
        )
    pairs = []
    for i, (p, t) in enumerate(zip(pred_list, true_list, strict=True)):
        p = np.asarray(p, dtype=np.float64)
        t = np.asarray(t, dtype=np.float64)
        if p.ndim != 2 or p.shape != t.shape or len(p) == 0:
            raise InputError(
                f"clip {i}: prediction {p.shape} and truth {t.shape} must be the same "
                "(frames, dims) shape with frames > 0"
            )
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(t))):
            raise InputError(f"clip {i}: NaN or infinite values")
        if mean is not None or std is not None:
            m = np.zeros(p.shape[1]) if mean is None else np.asarray(mean, dtype=np.float64)
            s = np.ones(p.shape[1]) if std is None else np.asarray(std, dtype=np.float64)
            p, t = (p - m) / s, (t - m) / s
        pairs.append((p, t))
    return pairs


def _correlation(a: np.ndarray, b: np.ndarray, axis: int, centred: bool) -> np.ndarray:
    """Normalised correlation of a and b along ``axis``; 0 where either is constant (or zero).

    "Constant" allows for rounding: a centred squared norm at most 1e-20 of the
    raw squared norm counts as zero.
    """
    raw_a, raw_b = (a * a).sum(axis=axis), (b * b).sum(axis=axis)
    if centred:
        a = a - a.mean(axis=axis, keepdims=True)
        b = b - b.mean(axis=axis, keepdims=True)
    norm_a, norm_b = (a * a).sum(axis=axis), (b * b).sum(axis=axis)
    ok = (norm_a > 1e-20 * raw_a) & (norm_b > 1e-20 * raw_b) & (norm_a > 0) & (norm_b > 0)
    out = np.zeros_like(norm_a)
    np.divide((a * b).sum(axis=axis), np.sqrt(norm_a * norm_b), out=out, where=ok)
    return np.clip(out, -1.0, 1.0)


def clip_corr_frame(pred: np.ndarray, true: np.ndarray, centred: bool = True) -> float:
    """Mean over frames of the correlation between predicted and true code vectors of a frame."""
    return float(_correlation(pred, true, axis=1, centred=centred).mean())


def clip_corr_time(pred: np.ndarray, true: np.ndarray) -> float:
    """Mean over code dimensions of Pearson's correlation over the clip's frames."""
    return float(_correlation(pred, true, axis=0, centred=True).mean())


def clip_rmse(pred: np.ndarray, true: np.ndarray) -> float:
    """Root mean squared error over all frames and dimensions of one clip."""
    return float(np.sqrt(np.mean((pred - true) ** 2)))


def corr_frame(
    pred_list: Sequence[np.ndarray],
    true_list: Sequence[np.ndarray],
    centred: bool = True,
    mean: np.ndarray | None = None,
    std: np.ndarray | None = None,
) -> float:
    """The paper's CORR: per-frame vector correlation, mean over frames, then over clips."""
    pairs = _pairs(pred_list, true_list, mean, std)
    return float(np.mean([clip_corr_frame(p, t, centred) for p, t in pairs]))


def corr_time(
    pred_list: Sequence[np.ndarray],
    true_list: Sequence[np.ndarray],
    mean: np.ndarray | None = None,
    std: np.ndarray | None = None,
) -> float:
    """Pearson correlation over time per code dimension, mean over dimensions, then clips."""
    pairs = _pairs(pred_list, true_list, mean, std)
    return float(np.mean([clip_corr_time(p, t) for p, t in pairs]))


def rmse(
    pred_list: Sequence[np.ndarray],
    true_list: Sequence[np.ndarray],
    mean: np.ndarray | None = None,
    std: np.ndarray | None = None,
) -> float:
    """Root mean squared error over all frames of all clips and all dims (frame-weighted)."""
    pairs = _pairs(pred_list, true_list, mean, std)
    sse = sum(float(np.sum((p - t) ** 2)) for p, t in pairs)
    n = sum(p.size for p, _ in pairs)
    return float(np.sqrt(sse / n))


def clip_corr_time_dims(pred: np.ndarray, true: np.ndarray) -> np.ndarray:
    """Pearson's correlation over the clip's frames of each code dimension: ``(dims,)``."""
    return _correlation(pred, true, axis=0, centred=True)


def per_clip_scores(
    pred_list: Sequence[np.ndarray],
    true_list: Sequence[np.ndarray],
    mean: np.ndarray | None = None,
    std: np.ndarray | None = None,
    groups: Mapping[str, slice] | None = None,
) -> dict[str, np.ndarray]:
    """Per-clip scores, (clips,) arrays keyed n_frames, corr_frame, corr_cosine, corr_time, rmse.

    The mean of ``corr_frame`` is :func:`corr_frame`; of ``corr_time``, :func:`corr_time`.
    ``corr_time_dims`` is ``(clips, dims)``: each dimension's correlation over time. ``groups``
    (name -> slice of code dims, e.g. ``{"shape": slice(0, 8)}``) adds ``corr_frame_<name>``
    and ``corr_time_<name>``: both readings on those dims alone. ``pandas.DataFrame`` of the
    (clips,) entries makes a table.
    """
    pairs = _pairs(pred_list, true_list, mean, std)
    out = {
        "n_frames": np.array([len(p) for p, _ in pairs]),
        "corr_frame": np.array([clip_corr_frame(p, t, True) for p, t in pairs]),
        "corr_cosine": np.array([clip_corr_frame(p, t, False) for p, t in pairs]),
        "corr_time": np.array([clip_corr_time(p, t) for p, t in pairs]),
        "rmse": np.array([clip_rmse(p, t) for p, t in pairs]),
        "corr_time_dims": np.stack([clip_corr_time_dims(p, t) for p, t in pairs]),
    }
    for name, dims in (groups or {}).items():
        out[f"corr_frame_{name}"] = np.array(
            [clip_corr_frame(p[:, dims], t[:, dims]) for p, t in pairs]
        )
        out[f"corr_time_{name}"] = np.array(
            [clip_corr_time(p[:, dims], t[:, dims]) for p, t in pairs]
        )
    return out


def bootstrap_ci(
    per_clip_values: Sequence[float],
    n_boot: int = 1000,
    seed: int = 0,
    ci: float = 0.95,
    statistic: Callable[..., np.ndarray] = np.mean,
) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean over clips (clips resampled with replacement);
    ``statistic`` (called with ``axis=1`` on the resamples) for another, e.g. ``np.median``."""
    values = np.asarray(per_clip_values, dtype=np.float64)
    if values.ndim != 1 or len(values) == 0 or not np.all(np.isfinite(values)):
        raise InputError(f"bootstrap_ci: need a non-empty 1-d finite array, got {values.shape}")
    if not 0.0 < ci < 1.0 or n_boot < 1:
        raise InputError(f"bootstrap_ci: ci={ci} must lie in (0, 1), n_boot={n_boot} >= 1")
    rng = np.random.default_rng(seed)
    samples = statistic(values[rng.integers(0, len(values), size=(n_boot, len(values)))], axis=1)
    tail = (1.0 - ci) / 2.0
    low, high = np.quantile(samples, [tail, 1.0 - tail])
    return float(low), float(high)


def crossed_bootstrap(values: np.ndarray, n_boot: int = 1000, seed: int = 0) -> np.ndarray:
    """Bootstrap means of a ``(seeds, clips)`` table, seeds and clips resampled together.

    Each resample draws ``seeds`` rows and, independently, ``clips`` columns with replacement
    and takes the mean of the table they pick: ``(n_boot,)``. Pass the paired differences of two
    networks (same seeds, same clips) for the interval of a difference.
    """
    table = np.asarray(values, dtype=np.float64)
    if table.ndim != 2 or table.size == 0 or not np.all(np.isfinite(table)):
        raise InputError(
            f"crossed_bootstrap: need a non-empty finite (seeds, clips) table, got {table.shape}"
        )
    if n_boot < 1:
        raise InputError(f"crossed_bootstrap: n_boot={n_boot} must be >= 1")
    n_seeds, n_clips = table.shape
    rng = np.random.default_rng(seed)
    rows = rng.integers(0, n_seeds, size=(n_boot, n_seeds))
    cols = rng.integers(0, n_clips, size=(n_boot, n_clips))
    # mean of table[rows_b][:, cols_b] = mean over the picked rows of each row's picked columns
    picked = np.take_along_axis(table[rows], np.repeat(cols[:, None, :], n_seeds, axis=1), axis=2)
    return picked.mean(axis=(1, 2))


def crossed_bootstrap_ci(
    values: np.ndarray, n_boot: int = 1000, seed: int = 0, ci: float = 0.95
) -> tuple[float, float]:
    """Percentile interval of the mean of a ``(seeds, clips)`` table: :func:`crossed_bootstrap`."""
    if not 0.0 < ci < 1.0:
        raise InputError(f"crossed_bootstrap_ci: ci={ci} must lie in (0, 1)")
    tail = (1.0 - ci) / 2.0
    low, high = np.quantile(crossed_bootstrap(values, n_boot, seed), [tail, 1.0 - tail])
    return float(low), float(high)
