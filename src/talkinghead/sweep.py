"""The coupling sweep (issue 13): how the gap between the acoustic and the phoneme-based input
moves as the face follows the voice more closely.

For each coupling (``synthetic.affect.coupling``; rho in the table's column, the figure and
the workflow's paths ``sweep/rho<coupling>/``) of the grid ``coupling_sweep.coupling`` (fixed
in advance: 0, 0.25, 0.5, 0.75, 1) the corpus's faces are rebuilt at that coupling from the
stored ground truth (the same voices, phones and draws:
:func:`talkinghead.simulated.truth_at_couplings`; nothing is synthesised or rendered) and
coded from the true landmarks (the AAM's whitened shape codes, no fitting). BBF is trained
on both inputs for each seed (:func:`train_and_predict`); the acoustic and phonetic features
are the corpus's own, the same at every rho since the voice does not change. The table
(:func:`sweep_table`) gives per rho and reading of CORR the proposed and phoneme-based
means and their paired difference with a 95 % interval over seeds and test clips, beside
the oracle headroom (``voice_all`` minus ``phones_label``, :mod:`talkinghead.oracle`) at
that coupling. :func:`sweep_runs` is the order of the workflow's sweep networks, which both
the rule's inputs and the script's labels of them are built from (:func:`load_sweep`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from talkinghead import dataset, training
from talkinghead.errors import InputError
from talkinghead.metrics import crossed_bootstrap_ci, per_clip_scores

SCORES = ("corr_frame", "corr_time")
#: The sweep's two inputs: the proposed (acoustic) and the phoneme-based one.
INPUTS = ("acoustic", "phonetic")


def coupling_name(coupling: float) -> str:
    """A coupling as the workflow's ``{rho}`` wildcard writes it: ``0.25`` -> ``"0.25"``,
    ``1`` -> ``"1.0"``."""
    value = float(coupling)
    return f"{value:g}" if value % 1 else f"{value:.1f}"


def sweep_runs(
    couplings: Sequence[float], seeds: Sequence[int], inputs: Sequence[str] = INPUTS
) -> list[tuple[float, str, int]]:
    """Every sweep network ``(coupling, input, seed)``, couplings outermost: the order of the
    workflow's sweep predictions (``coupling_sweep``'s inputs)."""
    return [(float(c), inp, int(s)) for c in couplings for inp in inputs for s in seeds]


def load_sweep(
    couplings: Sequence[float],
    code_folders: Sequence[str | os.PathLike],
    ceiling_tables: Sequence[str | os.PathLike],
    runs: Sequence[tuple[float, str, int]],
    prediction_paths: Sequence[str | os.PathLike],
) -> tuple[dict, dict, dict]:
    """The sweep's inputs by coupling, labelled by the values they were made for (never parsed
    from their paths): ``(codes, ceilings, predictions)``: ``codes[coupling][clip]`` ``(F, D)``
    true codes (a folder of ``<clip>.npz`` per coupling), ``ceilings[coupling]`` the oracle
    table, ``predictions[run][clip]`` ``(F, D)`` for each run of :func:`sweep_runs`."""

    codes, ceilings = {}, {}
    pairs = zip(couplings, code_folders, ceiling_tables, strict=True)
    for coupling, folder, table in pairs:
        files = sorted(Path(folder).glob("*.npz"))
        codes[float(coupling)] = {dataset.clip_of(p): dataset.load_codes(p) for p in files}
        ceilings[float(coupling)] = pd.read_csv(table, sep="\t")
    predictions = {}
    for run, path in zip(runs, prediction_paths, strict=True):
        with np.load(path) as data:
            predictions[run] = {c: data[c] for c in data.files}
    return codes, ceilings, predictions


def train_and_predict(
    data: Mapping, x_stats, settings: Mapping, arch: str, width: int, seed: int, lr: float,
    threads: int = 1, log=None, inp: str = "acoustic",
) -> tuple[dict[str, np.ndarray], int]:  # fmt: skip
    """Train one network on ``data`` (:func:`talkinghead.dataset.load_split_data`) and
    predict its test clips: ``({clip: (F, D) codes}, best epoch)``. ``settings`` is the
    workflow's ``train`` section (``inp``: the feature set whose patience it takes); outputs
    as many dims as the codes have."""
    from talkinghead import experiment as ex
    from talkinghead.models import build_model
    from talkinghead.training import train

    y_stats = dataset.code_stats(data["train"])
    train_x, train_y = dataset.standardised(data["train"], x_stats, y_stats)
    val_x, val_y = dataset.standardised(data["val"], x_stats, y_stats)
    n_out = train_y[0].shape[1]
    model = build_model(arch, train_x[0].shape[1], width, n_out, settings["dropout"], seed=seed)
    config = training.train_config(settings, inp, lr, seed, threads)
    result = train(model, train_x, train_y, val_x, val_y, config, log=log)
    return ex.predict_clips(model, [data["test"]], x_stats, y_stats), int(result.best_epoch)


def score_predictions(
    predictions: Mapping[tuple[float, str, int], Mapping[str, np.ndarray]],
    codes: Mapping[float, Mapping[str, np.ndarray]],
    train_clips: Sequence[str],
) -> pd.DataFrame:
    """Rows ``rho, input, seed, clip, corr_frame, corr_time``: each network's test clips
    (``predictions[(rho, input, seed)]``) against that rho's true codes, standardised with
    its training clips' statistics."""
    rows = []
    for (rho, inp, seed), pred in predictions.items():
        truth = codes[rho]
        train = np.concatenate([truth[c] for c in train_clips])
        mean, std = train.mean(axis=0), train.std(axis=0)
        clips = sorted(pred)
        scores = per_clip_scores([pred[c] for c in clips], [truth[c] for c in clips],
                                 mean, np.where(std > 0, std, 1.0))  # fmt: skip
        for k, clip in enumerate(clips):
            rows.append({"rho": float(rho), "input": inp, "seed": int(seed), "clip": clip}
                        | {s: float(scores[s][k]) for s in SCORES})  # fmt: skip
    return pd.DataFrame(rows)


def sweep_table(
    per_clip: pd.DataFrame,
    ceilings: Mapping[float, pd.DataFrame],
    proposed: str = "acoustic",
    baseline: str = "phonetic",
    n_boot: int = 1000,
    seed: int = 0,
) -> pd.DataFrame:
    """Rows per rho: for each reading ``<score>_<input>`` (means over seeds and test clips),
    ``<score>_diff`` (proposed minus baseline, paired by seed and clip) with
    ``<score>_diff_ci_low/high`` (95 %, seeds and clips resampled together), and the oracle's
    ``<score>_phones_label``, ``<score>_voice_all`` and ``<score>_headroom`` (their
    difference) on the test clips from ``ceilings[rho]`` (:func:`talkinghead.oracle.ceilings`)."""
    rows = []
    for rho in sorted(per_clip["rho"].unique()):
        part = per_clip[per_clip["rho"] == rho]
        row: dict = {"rho": float(rho), "n_seeds": part["seed"].nunique(),
                     "n_clips": part["clip"].nunique()}  # fmt: skip
        oracle = ceilings[float(rho)]
        oracle = oracle[oracle["clips"] == "test"].set_index("oracle")
        for score in SCORES:
            tables = {
                inp: part[part["input"] == inp].pivot(index="seed", columns="clip", values=score)
                for inp in (proposed, baseline)
            }
            if any(t.empty for t in tables.values()):
                raise InputError(f"sweep_table: rho={rho} lacks {proposed} or {baseline} scores")
            a, b = tables[proposed].align(tables[baseline], join="inner")
            diff = (a - b).to_numpy()
            low, high = crossed_bootstrap_ci(diff, n_boot, seed)
            row |= {
                f"{score}_{proposed}": float(tables[proposed].to_numpy().mean()),
                f"{score}_{baseline}": float(tables[baseline].to_numpy().mean()),
                f"{score}_diff": float(diff.mean()),
                f"{score}_diff_ci_low": low,
                f"{score}_diff_ci_high": high,
                f"{score}_phones_label": float(oracle.loc["phones_label", score]),
                f"{score}_voice_all": float(oracle.loc["voice_all", score]),
            }
            row[f"{score}_headroom"] = row[f"{score}_voice_all"] - row[f"{score}_phones_label"]
        rows.append(row)
    return pd.DataFrame(rows)


def plot_sweep(table: pd.DataFrame, title: str = ""):
    """CORR(proposed) - CORR(phoneme-based) against rho with its 95 % interval, beside the
    oracle headroom, one panel per reading."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(SCORES), figsize=(10, 3.8), sharex=True)
    for ax, score in zip(axes, SCORES, strict=True):
        rho = table["rho"].to_numpy()
        diff = table[f"{score}_diff"].to_numpy()
        err = np.stack(
            [diff - table[f"{score}_diff_ci_low"], table[f"{score}_diff_ci_high"] - diff]
        )
        ax.errorbar(rho, diff, yerr=err, marker="o", capsize=3,
                    label="proposed - phoneme-based (95 % CI, seeds x clips)")  # fmt: skip
        ax.plot(rho, table[f"{score}_headroom"], "s--", color="tab:green",
                label="oracle headroom: voice_all - phones_label")  # fmt: skip
        ax.axhline(0, color="grey", lw=0.8)
        ax.set_xlabel("coupling rho (face affect shared with the voice)")
        ax.set_ylabel(f"difference in {score}")
        ax.set_title(score)
        ax.legend(fontsize=7)
    fig.suptitle(title or "BBF trained on codes from the true landmarks (not the AAM fit)",
                 fontsize=9)  # fmt: skip
    fig.tight_layout()
    return fig
