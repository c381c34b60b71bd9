"""How well the AAM encodes the corpus: the frames it failed, its landmark error against known
landmarks, and the accuracy table of the workflow's ``aam_summary`` rule (paper 3.2)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from talkinghead.errors import InputError


def failure_table(status_by_clip: dict[str, Sequence[str]]):
    """Every frame the encoder did not fit, with its reason: columns ``clip, frame, status``."""
    import pandas as pd

    rows = [
        {"clip": clip, "frame": i, "status": s}
        for clip, status in status_by_clip.items()
        for i, s in enumerate(status)
        if s.startswith("failed")
    ]
    return pd.DataFrame(rows, columns=["clip", "frame", "status"])


def landmark_errors(fitted: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Mean point-to-point error per frame over the true inter-ocular distance, ``(F,)``."""
    from talkinghead.landmarks import interocular_distance

    fitted, truth = np.asarray(fitted, float), np.asarray(truth, float)
    if fitted.shape != truth.shape:
        raise InputError(f"landmark_errors: shapes {fitted.shape} and {truth.shape} differ")
    return np.linalg.norm(fitted - truth, axis=-1).mean(axis=-1) / interocular_distance(truth)


def aam_accuracy_table(
    fits: dict[str, dict],
    n_failed: int,
    reconstruction: tuple[str, float],
    landmark_errors: np.ndarray | None = None,
    code_corr: float | None = None,
):
    """The AAM's accuracy table (``metric, value``): frames encoded, failed, re-initialised
    (``fits``: clip -> its encode_clip record), the reconstruction RMSE of one clip
    (``(clip, grey levels)``), and on the synthetic corpus the landmark error's median and
    95th percentile (fractions of the inter-ocular distance) and the correlation over time of
    fitted and true-landmark codes."""
    import pandas as pd

    example, rmse = reconstruction
    rows = [
        {"metric": "frames encoded", "value": sum(len(f["codes"]) for f in fits.values())},
        {"metric": "frames failed", "value": n_failed},
        {
            "metric": "frames re-initialised",
            "value": sum(int(np.sum(f["status"] == "reinitialised")) for f in fits.values()),
        },
        {"metric": f"reconstruction RMSE, clip {example} (grey levels)", "value": rmse},
    ]
    if landmark_errors is not None:
        what = "(fraction of inter-ocular distance)"
        rows += [
            {"metric": f"landmark error median {what}", "value": float(np.median(landmark_errors))},
            {
                "metric": f"landmark error p95 {what}",
                "value": float(np.percentile(landmark_errors, 95)),
            },
        ]
    if code_corr is not None:
        rows.append(
            {
                "metric": "correlation over time, fitted vs true-landmark codes (mean)",
                "value": code_corr,
            }
        )
    return pd.DataFrame(rows)


def reconstruction_rmse(decoded: np.ndarray, original: np.ndarray) -> float:
    """Root mean square difference (grey levels, 0..255) of decoded and original frames
    ``(F, H, W, 3)``, over every pixel and channel."""
    decoded, original = np.asarray(decoded, float), np.asarray(original, float)
    if decoded.shape != original.shape:
        raise InputError(f"reconstruction_rmse: shapes {decoded.shape} and {original.shape}")
    return float(np.sqrt(np.mean((decoded - original) ** 2)))


def fit_accuracy(
    fits: dict[str, dict], truth: dict[str, np.ndarray], true_codes: dict[str, np.ndarray]
) -> tuple[np.ndarray, float]:
    """The fits against known landmarks: every frame's :func:`landmark_errors` (clips in the
    order of ``fits``) and :func:`talkinghead.metrics.corr_time` of the fitted codes against the
    codes from the true landmarks (``true_codes``, clips in sorted order)."""
    from talkinghead.metrics import corr_time

    errors = np.concatenate([landmark_errors(fits[c]["landmarks"], truth[c]) for c in fits])
    clips = sorted(true_codes)
    corr = corr_time([fits[c]["codes"] for c in clips], [true_codes[c] for c in clips])
    return errors, corr
