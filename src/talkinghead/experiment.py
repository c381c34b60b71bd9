"""The paper's experiment over stored features and codes (4.1-4.3): data, training, predictions.

The workflow stores one ``.npy`` of input features (frames x dims) and one ``.npz`` of facial
codes (key ``codes``, frames x D: the AAM's shape, then its appearance components) per clip.
This module pairs them by clip and split, standardises with training statistics, trains one
network, and predicts the held-out clips.
A clip excluded from an input (an empty feature file: no phone labels) is left out by name.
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
from talkinghead.training import NormStats, TrainConfig, fit_stats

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


def patience_of(settings: dict, inp: str) -> int:
    """Early-stopping patience (epochs) of feature set ``inp``'s networks: ``train.patience``,
    one number for every input or one per feature set (``{acoustic: 10, phonetic: 6}``)."""
    patience = settings["patience"]
    if isinstance(patience, dict):
        if inp not in patience:
            raise InputError(f"train.patience: no entry for input {inp!r} (has {sorted(patience)})")
        patience = patience[inp]
    return int(patience)


def train_config(settings: dict, inp: str, lr: float, seed: int, threads: int) -> TrainConfig:
    """A :class:`TrainConfig` from the workflow's ``train`` section for feature set ``inp``'s
    networks (its patience, :func:`patience_of`)."""
    return TrainConfig(
        lr=float(lr),
        max_epochs=int(settings["max_epochs"]),
        patience=patience_of(settings, inp),
        batch_size=int(settings["batch_size"]),
        seed=int(seed),
        threads=int(threads),
        device=settings["device"],
    )


def standardised(data: SplitData, x_stats: NormStats, y_stats: NormStats):
    return [x_stats.apply(x) for x in data.inputs], [y_stats.apply(y) for y in data.codes]


def code_stats(train: SplitData) -> NormStats:
    """Facial-code statistics of the training clips (paper: predictions mapped back with them)."""
    return fit_stats(train.codes)


def chosen_learning_rate(settings: dict, inp: str, lr_table: str | None) -> float:
    """The rate chosen on the validation split (``lr_<inp>.tsv``), else the paper's."""
    if lr_table:
        import pandas as pd

        table = pd.read_csv(lr_table, sep="\t")
        return float(table.loc[table["chosen"].astype(bool), "lr"].iloc[0])
    return float(settings["learning_rate"][inp])


def predict_clips(model, parts: Sequence[SplitData], x_stats: NormStats, y_stats: NormStats):
    """Predicted codes in original units for every clip of ``parts``: clip -> (frames, D)."""
    from talkinghead.training import predict_codes

    clips = [c for part in parts for c in part.clips]
    outputs = predict_codes(model, [x for part in parts for x in part.inputs], x_stats, y_stats)
    return dict(zip(clips, outputs, strict=True))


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


def realistic_phonetic_inputs(
    labels: list[tuple[float, float, str]],
    frame_times: np.ndarray,
    phones: list[str],
    emotion: str,
    edge_phone: str | None,
) -> tuple[np.ndarray, list[str]]:
    """The phoneme network's input as a user without hand labels gets it: ``labels`` from the
    forced aligner (renamed into ``phones``; a phone with no counterpart becomes
    ``edge_phone``, else the first phone) and ``emotion`` (a code, e.g. ``"a"``) from a
    classifier. Returns ``(frames, 3I + 3 + J)`` features and the unmatched aligned phones."""
    from talkinghead.alignment import to_phone_set
    from talkinghead.phonetic import phonetic_features

    fallback = edge_phone if edge_phone in phones else phones[0]
    mapped, unmapped = to_phone_set(labels, phones, fallback)
    edge = edge_phone if edge_phone in phones else None
    x = phonetic_features(
        mapped, frame_times, phones, EMOTION_CODES.index(emotion), edge_phone=edge
    )
    return x, unmapped


def lr_candidates(settings: dict, inp: str) -> list[float]:
    """Learning rates probed for input ``inp``: ``lr_candidates`` and the paper's rate,
    highest first."""
    return sorted({*settings["lr_candidates"], settings["learning_rate"][inp]}, reverse=True)


def lr_selection_table(results: dict, best_lr: float, paper_lr: float):
    """One row per probed rate (``results``: rate -> training result): ``lr, paper,
    best_val_loss, best_epoch, diverged, final_train_loss, chosen`` (``lr_<inp>.tsv``)."""
    import pandas as pd

    rows = [
        {
            "lr": lr,
            "paper": lr == paper_lr,
            "best_val_loss": r.best_val_loss,
            "best_epoch": r.best_epoch,
            "diverged": r.diverged,
            "final_train_loss": r.history[-1]["train_loss"],
            "chosen": lr == best_lr,
        }
        for lr, r in results.items()
    ]
    return pd.DataFrame(rows)


def validation_scores(
    predictions: dict[str, str | os.PathLike],
    code_paths: Sequence[str | os.PathLike],
    split: dict[str, str],
) -> dict[str, float | None]:
    """Mean per-frame CORR of each network on the validation clips (``predictions``: name ->
    its predictions ``.npz``; codes standardised with the training clips'); None where not
    finite (JSON-safe)."""
    from talkinghead.evaluation import score_clips

    codes = {clip_of(p): load_codes(p) for p in code_paths}
    stats = fit_stats([y for c, y in codes.items() if split[c] == "train"])
    val = sorted(c for c in codes if split[c] == "val")
    scores = {}
    for name, path in predictions.items():
        with np.load(path) as data:
            predicted = {c: data[c] for c in val}
        value = score_clips(predicted, codes, val, stats.mean, stats.std)["corr_frame"].mean()
        scores[name] = float(value) if np.isfinite(value) else None
    return scores


def best_network(scores: dict[str, float | None]) -> str:
    """The network of highest score (a None score ranks below any CORR); the first on ties."""
    return max(scores, key=lambda k: -2.0 if scores[k] is None else scores[k])


def robust_sessions(
    train: Sequence[str], val: Sequence[str], test: Sequence[str], seed: int, size: int
) -> list[list[str]]:
    """Clips heard one after the other as sessions by the robust features: the training clips
    in a seeded order, ``size`` a session, then the validation clips and the test clips one
    session each (empty sessions left out)."""
    order = list(train)
    np.random.default_rng(seed).shuffle(order)
    sessions = [order[i : i + size] for i in range(0, len(order), size)]
    return [s for s in [*sessions, list(val), list(test)] if s]


@dataclass
class TrainedNetwork:
    """A network trained by :func:`train_network`: the model, its checkpoint's record, the
    training result (history, best epoch) and its predictions of the validation and test
    clips (clip -> ``(frames, D)`` codes in original units)."""

    model: object
    meta: dict
    result: object
    predicted: dict[str, np.ndarray]


def train_network(
    feature_paths: Sequence[str],
    code_paths: Sequence[str],
    split: dict[str, str],
    stats_path: str | os.PathLike,
    settings: dict,
    *,
    inp: str,
    arch: str,
    seed: int,
    width: int,
    features: str,
    hyper: str,
    fps: float,
    corpus: str,
    n_shape: int,
    n_appearance: int,
    sample_rate: int | None = None,
    input_delay: int = 0,
    drop_emotion: bool = False,
    lr_table: str | None = None,
    acoustic: dict | None = None,
    threads: int = 1,
    log=log.info,
) -> TrainedNetwork:
    """Train one network (paper 4.2): layout ``arch`` of ``width`` units on input ``inp``
    (feature set ``features``; ``drop_emotion``: without the emotion one-hot), seed
    ``seed``, at the learning rate chosen for feature set ``hyper`` (``lr_table``, else the
    paper's; ``settings``: the ``train`` config section); then predict the held-out clips.
    The network's output width is the codes'; the AAM's ``n_shape`` shape and
    ``n_appearance`` appearance components (the codes' first ``n_shape`` dims, then the rest)
    must add up to it. ``n_shape``,
    ``acoustic``, ``fps``, ``corpus`` and ``sample_rate`` (the corpus's audio rate, which the
    features were computed at) go into the checkpoint's record."""
    from talkinghead.models import build_model, count_parameters
    from talkinghead.training import check_code_split, code_width, train

    data = load_split_data(feature_paths, code_paths, split)
    n_out = code_width(data["train"].codes + data["val"].codes + data["test"].codes)
    if n_shape + n_appearance != n_out:
        raise InputError(
            f"train_network {inp} {arch}: the codes are {n_out} wide but the AAM has {n_shape} "
            f"shape + {n_appearance} appearance components; encode the clips again"
        )
    n_shape = check_code_split(n_shape, n_out, f"train_network {inp} {arch}")
    x_stats, y_stats = load_stats(stats_path), code_stats(data["train"])
    if drop_emotion:
        data, x_stats = without_emotion(data, x_stats)
    train_x, train_y = standardised(data["train"], x_stats, y_stats)
    val_x, val_y = standardised(data["val"], x_stats, y_stats)
    lr = chosen_learning_rate(settings, hyper, lr_table or None)
    config = train_config(settings, hyper, lr, int(seed), threads)
    model = build_model(
        arch,
        train_x[0].shape[1],
        width,
        n_out,
        settings["dropout"],
        seed=int(seed),
        input_delay=input_delay,
    )
    log(
        f"{inp} {arch}: width {width:d}, {count_parameters(model):d} parameters, "
        f"input delay {model.input_delay:d} frames, lr {lr:g}"
    )
    result = train(model, train_x, train_y, val_x, val_y, config, log=log)
    meta = {
        "input": inp,
        "feature_set": features,
        "drop_emotion": bool(drop_emotion),
        "seed": int(seed),
        "lr": lr,
        "best_epoch": result.best_epoch,
        "parameters": count_parameters(model),
        "input_stats": x_stats,
        "code_stats": y_stats,
        "features": acoustic,
        "fps": float(fps),
        "corpus": corpus,
        "n_shape": n_shape,
        **({"sample_rate": int(sample_rate)} if sample_rate else {}),
    }
    predicted = predict_clips(model, [data["val"], data["test"]], x_stats, y_stats)
    return TrainedNetwork(model, meta, result, predicted)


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
