"""Objective stand-ins for the user study of paper 4.4 -- NOT human results.

The paper judged its talking heads by asking 62 people (see
:mod:`talkinghead.study`). Without respondents, these measures computed
from facial codes and decoded landmarks stand in for some of the questions; they
are machine measurements and must be reported as such, never as what people saw.

- emotion from the face (stand-in for item i): a shrinkage LDA classifier trained
  on the training clips' true codes (per clip: mean and standard deviation of each
  code dimension over time), scored on each method's codes of the test clips;
- lip-sync offset: lag of the peak of the cross-correlation of the mouth opening
  with the original's mouth opening and with the speech energy, within
  ``+/- max_lag`` frames (positive: the method's mouth moves *later*);
- correlation of mouth opening with speech loudness;
- mouth landmark distance: mean Euclidean distance of the 20 mouth points to the
  original's, in units of the original's inter-ocular distance;
- motion variance ratio (over-smoothing): within-clip variance over time of the
  predicted codes or landmarks divided by that of the original (< 1: too smooth).

Arrays: codes ``(frames, dims)``, landmarks ``(frames, 68, 2)`` pixels, energy
``(frames,)`` (any loudness measure per video frame, e.g. log energy in dB).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from talkinghead.errors import InputError
from talkinghead.landmarks import interocular_distance, mouth_opening
from talkinghead.savee import EMOTION_CODES

MOUTH = np.arange(48, 68)
STAND_IN_NOTE = (
    "Objective stand-ins computed from facial codes and landmarks; not human judgements."
)


# --------------------------------------------------------------------------- emotion classifier


def clip_features(codes: np.ndarray) -> np.ndarray:
    """Per-clip features of ``(frames, dims)`` codes: means, then std devs; ``(2*dims,)``."""
    codes = np.asarray(codes, dtype=float)
    if codes.ndim != 2 or len(codes) < 2:
        raise InputError(f"clip_features: codes must be (frames>=2, dims), got {codes.shape}")
    if not np.all(np.isfinite(codes)):
        raise InputError("clip_features: codes contain NaN or infinite values")
    return np.concatenate([codes.mean(axis=0), codes.std(axis=0)])


@dataclass(frozen=True)
class EmotionClassifier:
    """Linear discriminant analysis with a shrunk pooled covariance on standardised features."""

    classes: tuple[str, ...]
    feature_mean: np.ndarray  # (K,)
    feature_scale: np.ndarray  # (K,)
    class_means: np.ndarray  # (C, K), standardised
    precision: np.ndarray  # (K, K)
    log_prior: np.ndarray  # (C,)

    def decision_function(self, features: np.ndarray) -> np.ndarray:
        """Discriminant scores ``(n, C)`` of ``(n, K)`` features (higher: more likely)."""
        x = (np.atleast_2d(np.asarray(features, float)) - self.feature_mean) / self.feature_scale
        if x.shape[1] != len(self.feature_mean):
            raise InputError(
                f"EmotionClassifier: features have {x.shape[1]} columns, "
                f"trained on {len(self.feature_mean)}"
            )
        pm = self.class_means @ self.precision  # (C, K)
        return x @ pm.T - 0.5 * np.sum(pm * self.class_means, axis=1) + self.log_prior

    def predict(self, features: np.ndarray) -> list[str]:
        """Emotion code of each row of ``(n, K)`` features."""
        scores = self.decision_function(features)
        return [self.classes[i] for i in np.argmax(scores, axis=1)]


def fit_emotion_classifier(
    features: np.ndarray,
    labels: Sequence[str],
    shrinkage: float = 0.2,
    uniform_prior: bool = False,
) -> EmotionClassifier:
    """Fit the LDA on ``(n, K)`` features with one emotion code per row.

    The pooled within-class covariance ``S`` of the standardised features is shrunk
    towards ``mean(diag S) * I`` by ``shrinkage`` (0..1) so that few clips per class
    still give a well-conditioned model. Priors are the class frequencies unless
    ``uniform_prior``.
    """
    x = np.asarray(features, dtype=float)
    labels = list(labels)
    if x.ndim != 2 or len(x) != len(labels):
        raise InputError(f"fit_emotion_classifier: {x.shape} features for {len(labels)} labels")
    if not 0.0 <= shrinkage <= 1.0:
        raise InputError(f"fit_emotion_classifier: shrinkage {shrinkage} is not in 0..1")
    classes = tuple(c for c in EMOTION_CODES if c in labels) + tuple(
        sorted({c for c in labels if c not in EMOTION_CODES})
    )
    if len(classes) < 2:
        raise InputError("fit_emotion_classifier: need clips of at least two emotions")
    mean = x.mean(axis=0)
    scale = x.std(axis=0)
    scale = np.where(scale > 1e-12 * max(1.0, float(np.max(scale))), scale, 1.0)
    z = (x - mean) / scale
    y = np.array([classes.index(c) for c in labels])
    means = np.stack([z[y == k].mean(axis=0) for k in range(len(classes))])
    resid = z - means[y]
    dof = max(len(z) - len(classes), 1)
    cov = resid.T @ resid / dof
    target = max(float(np.mean(np.diag(cov))), 1e-6)
    cov = (1.0 - shrinkage) * cov + shrinkage * target * np.eye(cov.shape[0])
    precision = np.linalg.pinv(cov, hermitian=True)
    counts = np.bincount(y, minlength=len(classes)).astype(float)
    prior = np.full(len(classes), 1.0 / len(classes)) if uniform_prior else counts / counts.sum()
    return EmotionClassifier(classes, mean, scale, means, precision, np.log(prior))


def train_emotion_classifier(
    train_codes: Mapping[str, np.ndarray], emotions: Mapping[str, str], **kwargs
) -> EmotionClassifier:
    """Fit :func:`fit_emotion_classifier` on ``clip -> (frames, dims)`` true codes."""
    clips = sorted(train_codes)
    missing = [c for c in clips if c not in emotions]
    if missing:
        raise InputError(f"train_emotion_classifier: no emotion for clips {', '.join(missing)}")
    feats = np.stack([clip_features(train_codes[c]) for c in clips])
    return fit_emotion_classifier(feats, [emotions[c] for c in clips], **kwargs)


def predict_emotions(
    classifier: EmotionClassifier, codes: Mapping[str, np.ndarray]
) -> dict[str, str]:
    """Predicted emotion code of every clip of ``clip -> (frames, dims)`` codes."""
    clips = sorted(codes)
    if not clips:
        return {}
    pred = classifier.predict(np.stack([clip_features(codes[c]) for c in clips]))
    return dict(zip(clips, pred, strict=True))


def emotion_confusion(
    true: Sequence[str], predicted: Sequence[str], labels: Sequence[str] = EMOTION_CODES
) -> np.ndarray:
    """Counts ``(C, C)``: rows true emotion, columns predicted, in ``labels`` order."""
    index = {c: i for i, c in enumerate(labels)}
    cm = np.zeros((len(labels), len(labels)), dtype=int)
    for t, p in zip(true, predicted, strict=True):
        if t not in index or p not in index:
            raise InputError(f"emotion_confusion: label {t!r} or {p!r} not in {list(labels)}")
        cm[index[t], index[p]] += 1
    return cm


# --------------------------------------------------------------------------- lip sync


def lagged_correlation(
    reference: np.ndarray, signal: np.ndarray, max_lag: int
) -> tuple[np.ndarray, np.ndarray]:
    """Pearson correlation of ``signal`` with ``reference`` at each lag ``-max_lag..max_lag``.

    At lag ``L`` it correlates ``reference[t]`` with ``signal[t + L]`` over the
    overlapping frames, so a positive peak lag means ``signal`` is *later*.
    Returns ``(lags, corr)``; ``corr`` is NaN where the overlap is constant or
    shorter than 3 frames.
    """
    ref = np.asarray(reference, dtype=float).ravel()
    sig = np.asarray(signal, dtype=float).ravel()
    if len(ref) != len(sig):
        raise InputError(f"lagged_correlation: lengths differ ({len(ref)} vs {len(sig)} frames)")
    if max_lag < 0:
        raise InputError(f"lagged_correlation: max_lag {max_lag} is negative")
    n = len(ref)
    lags = np.arange(-max_lag, max_lag + 1)
    corr = np.full(len(lags), np.nan)
    for i, lag in enumerate(lags):
        a = ref[max(0, -lag) : n - max(0, lag)]
        b = sig[max(0, lag) : n - max(0, -lag)]
        if len(a) < 3:
            continue
        scale_a, scale_b = 1.0 + np.abs(a).max(), 1.0 + np.abs(b).max()
        a, b = a - a.mean(), b - b.mean()
        norm_a, norm_b = np.linalg.norm(a), np.linalg.norm(b)
        if norm_a > 1e-9 * scale_a and norm_b > 1e-9 * scale_b:  # not constant
            corr[i] = float(np.dot(a, b) / (norm_a * norm_b))
    return lags, corr


def peak_lag(lags: np.ndarray, corr: np.ndarray) -> tuple[float, float]:
    """``(lag, correlation)`` at the maximum; ties go to the smallest ``|lag|``; NaN if none."""
    corr = np.asarray(corr, dtype=float)
    if not np.any(np.isfinite(corr)):
        return float("nan"), float("nan")
    order = np.argsort(np.abs(lags), kind="stable")
    best = order[np.nanargmax(corr[order])]
    return float(lags[best]), float(corr[best])


def mouth_loudness_correlation(mouth: np.ndarray, loudness: np.ndarray) -> float:
    """Pearson correlation (at lag 0) of ``(frames,)`` mouth opening and loudness."""
    _, corr = lagged_correlation(loudness, mouth, 0)
    return float(corr[0])


# --------------------------------------------------------------------------- shape measures


def _check_pair(pred: np.ndarray, true: np.ndarray, what: str) -> tuple[np.ndarray, np.ndarray]:
    pred, true = np.asarray(pred, dtype=float), np.asarray(true, dtype=float)
    if pred.shape != true.shape:
        raise InputError(f"{what}: shapes differ (predicted {pred.shape}, true {true.shape})")
    if len(pred) < 2:
        raise InputError(f"{what}: need at least 2 frames, got {len(pred)}")
    return pred, true


def mouth_landmark_distance(pred: np.ndarray, true: np.ndarray) -> float:
    """Mean distance of the 20 mouth points (49-68) to the true ones, in inter-ocular units.

    ``pred`` and ``true`` are ``(frames, 68, 2)``; each frame is normalised by the
    true shape's inter-ocular (outer eye corner) distance.
    """
    pred, true = _check_pair(pred, true, "mouth_landmark_distance")
    if pred.shape[1:] != (68, 2):
        raise InputError(f"mouth_landmark_distance: expected (frames, 68, 2), got {pred.shape}")
    dist = np.linalg.norm(pred[:, MOUTH] - true[:, MOUTH], axis=-1).mean(axis=1)
    return float(np.mean(dist / interocular_distance(true)))


def _time_variance(x: np.ndarray) -> float:
    x = np.asarray(x, dtype=float).reshape(len(x), -1)
    return float(np.sum(np.var(x, axis=0)))


def motion_variance_ratio(pred: np.ndarray, true: np.ndarray) -> float:
    """Total variance over time of ``pred`` divided by that of ``true`` (``(frames, ...)``).

    Below 1 the prediction moves less than the original (over-smoothing).
    """
    pred, true = _check_pair(pred, true, "motion_variance_ratio")
    denom = _time_variance(true)
    return _time_variance(pred) / denom if denom > 0 else float("nan")


# --------------------------------------------------------------------------- table


COLUMNS = [
    "n_clips",
    "emotion_accuracy",
    "lag_vs_original_frames",
    "lag_vs_original_ms",
    "peak_corr_vs_original",
    "lag_vs_energy_frames",
    "lag_vs_energy_ms",
    "mouth_energy_corr",
    "mouth_distance_iod",
    "code_variance_ratio",
    "landmark_variance_ratio",
]


def objective_table(
    codes: Mapping[str, Mapping[str, np.ndarray]],
    landmarks: Mapping[str, Mapping[str, np.ndarray]],
    energy: Mapping[str, np.ndarray],
    emotions: Mapping[str, str],
    classifier: EmotionClassifier | None = None,
    fps: float = 60.0,
    max_lag: int = 10,
    reference: str = "original",
) -> pd.DataFrame:
    """The stand-in measures, one row per method (``reference`` first), pooled over clips.

    ``codes[method][clip]`` is ``(frames, dims)``, ``landmarks[method][clip]``
    ``(frames, 68, 2)``, ``energy[clip]`` ``(frames,)``; every method must cover the
    same clips with the same frame counts. Lags come from the peak of the
    clip-averaged lagged correlation; ``mouth_energy_corr`` and
    ``mouth_distance_iod`` are means over clips; variance ratios pool the
    within-clip variances over clips. Columns comparing a method with the
    reference are NaN in the reference's row; ``emotion_accuracy`` is NaN without
    a ``classifier``. ``table.attrs["note"]`` says these are not human results.
    """
    if reference not in codes or reference not in landmarks:
        raise InputError(f"objective_table: reference method {reference!r} has no codes/landmarks")
    methods = [reference] + [m for m in codes if m != reference]
    clips = sorted(codes[reference])
    if not clips:
        raise InputError("objective_table: no clips")
    for m in methods:
        for name, table in (("codes", codes), ("landmarks", landmarks)):
            have = set(table.get(m, {}))
            if have != set(clips):
                diff = sorted(set(clips) ^ have)
                raise InputError(
                    f"objective_table: {name} of {m!r} do not cover the reference's clips "
                    f"(differ in {', '.join(diff[:5])})"
                )
    for c in clips:
        if c not in energy or c not in emotions:
            raise InputError(f"objective_table: no energy or emotion for clip {c!r}")
    ref_mouth = {c: mouth_opening(np.asarray(landmarks[reference][c], float)) for c in clips}
    rows = []
    for m in methods:
        row: dict[str, float] = dict.fromkeys(COLUMNS, float("nan"))
        row["n_clips"] = len(clips)
        if classifier is not None:
            pred = predict_emotions(classifier, {c: codes[m][c] for c in clips})
            row["emotion_accuracy"] = float(np.mean([pred[c] == emotions[c] for c in clips]))
        mouth = {c: mouth_opening(np.asarray(landmarks[m][c], float)) for c in clips}
        for c in clips:
            if len(mouth[c]) != len(energy[c]) or len(codes[m][c]) != len(mouth[c]):
                raise InputError(
                    f"objective_table: clip {c!r} of {m!r}: {len(codes[m][c])} code frames, "
                    f"{len(mouth[c])} landmark frames, {len(energy[c])} energy frames"
                )
        curves = [lagged_correlation(energy[c], mouth[c], max_lag)[1] for c in clips]
        lag, _ = peak_lag(np.arange(-max_lag, max_lag + 1), _nanmean_rows(curves))
        row["lag_vs_energy_frames"], row["lag_vs_energy_ms"] = lag, 1000.0 * lag / fps
        row["mouth_energy_corr"] = float(
            np.nanmean([mouth_loudness_correlation(mouth[c], energy[c]) for c in clips])
        )
        if m != reference:
            curves = [lagged_correlation(ref_mouth[c], mouth[c], max_lag)[1] for c in clips]
            lag, peak = peak_lag(np.arange(-max_lag, max_lag + 1), _nanmean_rows(curves))
            row["lag_vs_original_frames"] = lag
            row["lag_vs_original_ms"] = 1000.0 * lag / fps
            row["peak_corr_vs_original"] = peak
            row["mouth_distance_iod"] = float(
                np.mean([mouth_landmark_distance(landmarks[m][c], landmarks[reference][c])
                         for c in clips])
            )  # fmt: skip
            row["code_variance_ratio"] = _pooled_ratio(codes[m], codes[reference], clips)
            row["landmark_variance_ratio"] = _pooled_ratio(
                landmarks[m], landmarks[reference], clips
            )
        rows.append(row)
    table = pd.DataFrame(rows, index=pd.Index(methods, name="method"), columns=COLUMNS)
    table["n_clips"] = table["n_clips"].astype(int)
    table.attrs["note"] = STAND_IN_NOTE
    return table


def _nanmean_rows(curves: list[np.ndarray]) -> np.ndarray:
    stack = np.stack(curves)
    out = np.full(stack.shape[1], np.nan)
    ok = np.any(np.isfinite(stack), axis=0)
    out[ok] = np.nanmean(stack[:, ok], axis=0)
    return out


def _pooled_ratio(pred: Mapping, true: Mapping, clips: list[str]) -> float:
    num = den = 0.0
    for c in clips:
        p, t = _check_pair(pred[c], true[c], f"variance ratio, clip {c!r}")
        num += len(p) * _time_variance(p)
        den += len(t) * _time_variance(t)
    return num / den if den > 0 else float("nan")
