"""One network of the paper's experiment trained from the stored files, and the choice among
trained networks (paper 4.2).

:func:`train_network` pairs a feature set with the codes (:mod:`talkinghead.dataset`), trains
one layout at the learning rate chosen for it (:mod:`talkinghead.training`) and predicts the
held-out clips; :func:`validation_scores` and :func:`best_network` choose the network the model
bundle exports.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from talkinghead.dataset import (
    SplitData,
    clip_of,
    code_stats,
    load_codes,
    load_split_data,
    load_stats,
    standardised,
    without_emotion,
)
from talkinghead.errors import InputError
from talkinghead.training import (
    NormStats,
    chosen_learning_rate,
    fit_stats,
    train_config,
)

log = logging.getLogger(__name__)


def predict_clips(model, parts: Sequence[SplitData], x_stats: NormStats, y_stats: NormStats):
    """Predicted codes in original units for every clip of ``parts``: clip -> (frames, D)."""
    from talkinghead.training import predict_codes

    clips = [c for part in parts for c in part.clips]
    outputs = predict_codes(model, [x for part in parts for x in part.inputs], x_stats, y_stats)
    return dict(zip(clips, outputs, strict=True))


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
