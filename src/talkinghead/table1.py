"""A run's Table 1 (paper 4.3): every trained network scored on the test clips next to the
baselines and the AAM ceiling, and the tables and figures written from those scores.

:func:`score_run` reads the stored predictions, checkpoints and codes and returns one row per
(network, test clip) (:func:`talkinghead.evaluation.score_clips`) plus each row's network size
and streaming look-ahead; :func:`write_table1` writes Table 1, the paired differences, the
findings, the breakdowns and the figures (:mod:`talkinghead.evaluation`);
:func:`write_robust_table1` the same networks' scores with the paper's features beside the
recording-path-robust ones (the ``robust_table1`` target).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from talkinghead import dataset, figures
from talkinghead import evaluation as ev
from talkinghead.errors import InputError
from talkinghead.io import write_text_atomic
from talkinghead.networks import PAPER_LAYOUTS, parse_network

#: Layouts left out of the per-emotion and per-dimension figures (every input keeps BBF, the
#: causal network and the baselines).
HIDDEN_IN_BREAKDOWNS = ("FBF", "BFF")


@dataclass
class RunScores:
    """Per-clip scores of a run and what Table 1 shows beside them, by (input, layout)."""

    per_clip: pd.DataFrame
    codes: dict[str, np.ndarray]
    test: list[str]
    predicted: dict[str, dict[str, np.ndarray]]
    n_shape: int  # the code's split: shape components 0..n_shape, then appearance
    sizes: dict[tuple[str, str], int] = field(default_factory=dict)
    lookahead: dict[tuple[str, str], float | None] = field(default_factory=dict)


def _npz(path: str | os.PathLike) -> dict[str, np.ndarray]:
    with np.load(path) as data:
        return {c: data[c] for c in data.files}


def score_run(
    networks: Sequence[str],
    predictions: Sequence[str | os.PathLike],
    checkpoints: Sequence[str | os.PathLike],
    code_paths: Sequence[str | os.PathLike],
    split: Mapping[str, str],
    sample_rate: int,
    realistic: str | os.PathLike | None = None,
    ceiling: str | os.PathLike | None = None,
) -> RunScores:
    """Score every network (``networks``: names; their predictions ``.npz`` and checkpoints
    ``.pt``) on the test clips against the fitted codes (``code_paths``), standardised with
    the training clips' code statistics; add the realistic phoneme-based baseline (the
    phonetic networks on ``realistic``'s inputs), the label-only baseline and the AAM ceiling
    (``ceiling``: codes from the true landmarks). The code's shape/appearance split (the
    shape and appearance readings) is the one the checkpoints record; they must agree with
    each other and with the codes' width."""
    from talkinghead.models import count_parameters
    from talkinghead.streaming import streaming_lookahead_ms
    from talkinghead.training import (
        code_split,
        code_width,
        fit_stats,
        load_checkpoint,
        predict_codes,
    )

    if not networks:
        raise InputError("score_run: no networks to score")
    codes = {dataset.clip_of(f): dataset.load_codes(f) for f in code_paths}
    train = sorted(c for c in codes if split[c] == "train")
    stats = fit_stats([codes[c] for c in train])
    test = sorted(c for c in codes if split[c] == "test")
    width = code_width(list(codes.values()))

    def scored(predicted, inp, arch, seed, truth=codes):
        clips = [c for c in test if c in predicted]
        table = ev.score_clips(predicted, truth, clips, stats.mean, stats.std, run.n_shape)
        return table.assign(network=f"{inp}_{arch}_s{seed}", input=inp, arch=arch, seed=seed)

    inputs = _npz(realistic) if realistic else {}
    run = RunScores(pd.DataFrame(), codes, test, {}, n_shape=0)
    tables = []
    for name, pred, net in zip(networks, predictions, checkpoints, strict=True):
        inp, arch, seed = parse_network(name)
        model, meta = load_checkpoint(net)
        n_shape, n_appearance = code_split(meta, f"checkpoint {net}")
        what = f"checkpoint {net}: predicts {n_shape} shape + {n_appearance} appearance components"
        if n_shape + n_appearance != width:
            raise InputError(f"{what}, but the codes are {width} wide")
        if run.n_shape not in (0, n_shape):
            raise InputError(f"{what}, but the other checkpoints' split at {run.n_shape}")
        run.n_shape = n_shape
        run.predicted[name] = _npz(pred)
        tables.append(scored(run.predicted[name], inp, arch, seed))
        run.sizes[(inp, arch)] = count_parameters(model)
        run.lookahead[(inp, arch)] = streaming_lookahead_ms(model, meta, sample_rate)
        if inp == "phonetic" and inputs:
            clips = sorted(inputs)
            out = predict_codes(
                model, [inputs[c] for c in clips], meta["input_stats"], meta["code_stats"]
            )
            tables.append(scored(dict(zip(clips, out, strict=True)), "realistic", arch, seed))
            run.sizes[("realistic", arch)] = run.sizes[(inp, arch)]
    label_only = ev.label_only_codes(codes, train, test)
    tables.append(scored(label_only, "label_only", ev.LABEL_ONLY_ARCH, 0))
    if ceiling:
        true_codes = {c: v for c, v in _npz(ceiling).items() if c in test}
        tables.append(scored(codes, "ceiling", "AAM fit", 0, truth=true_codes))
    run.per_clip = pd.concat(tables, ignore_index=True)
    return run


def write_table1(
    run: RunScores,
    out: Mapping[str, str | os.PathLike],
    *,
    bootstrap: int,
    headline: str,
    corpus: str,
    fps: float,
    first_seed: int,
) -> str:
    """Write the run's tables and figures to ``out`` (keys of the evaluate rule's outputs:
    ``per_clip, table, differences, findings, markdown, by_emotion, by_dimension, emotions,
    dimensions, bars, trajectories``); returns Table 1 as markdown."""
    per_clip = run.per_clip
    per_clip.to_csv(out["per_clip"], sep="\t", index=False)
    table = ev.table1(per_clip, n_boot=bootstrap)
    keys = [(r.input, r.arch) for r in table.itertuples()]
    table.insert(3, "parameters", [run.sizes.get(k, 0) for k in keys])
    table.insert(4, "lookahead_ms", [run.lookahead.get(k) for k in keys])
    table.to_csv(out["table"], index=False)
    diffs = ev.differences(per_clip, n_boot=bootstrap)
    diffs.to_csv(out["differences"], index=False)
    found = ev.findings(diffs, headline) | {"corpus": corpus}
    write_text_atomic(out["findings"], json.dumps(found, indent=2))
    markdown = ev.table1_markdown(table, corpus, diffs, found, headline)
    write_text_atomic(out["markdown"], markdown)

    by_emotion = ev.breakdown_by_emotion(per_clip)
    by_emotion.to_csv(out["by_emotion"], index=False)
    by_dim = ev.breakdown_by_dimension(per_clip)
    by_dim.to_csv(out["by_dimension"], index=False)
    shown = by_emotion[~by_emotion["arch"].isin(HIDDEN_IN_BREAKDOWNS)]
    figures.plot_per_emotion(shown).savefig(out["emotions"], dpi=110)
    shown = by_dim[~by_dim["arch"].isin(HIDDEN_IN_BREAKDOWNS)]
    figures.plot_per_dimension(shown, run.n_shape).savefig(out["dimensions"], dpi=110)
    ceiling = table.loc[table["input"] == "ceiling", headline]
    six = table[table["input"].isin(["acoustic", "phonetic"]) & table["arch"].isin(PAPER_LAYOUTS)]
    figures.plot_corr_bars(six, headline, ceiling.iloc[0] if len(ceiling) else None).savefig(
        out["bars"], dpi=110
    )
    clip = run.test[0]
    series = {"fitted (truth)": run.codes[clip]}
    for name, predicted in run.predicted.items():
        _, arch, seed = parse_network(name)
        if arch == "BBF" and seed == first_seed and clip in predicted:
            series[name] = predicted[clip]
    figures.plot_trajectories(series, fps, run.n_shape, title=f"test clip {clip}").savefig(
        out["trajectories"], dpi=110
    )
    return markdown


def write_robust_table1(
    run: RunScores,
    out: Mapping[str, str | os.PathLike],
    *,
    bootstrap: int,
    headline: str,
    corpus: str,
    exported: str,
) -> str:
    """Write the robust Table 1 to ``out`` (keys of the robust_table1 rule's outputs:
    ``per_clip, table, differences, markdown``): the paper's and the robust features' rows
    per layout and robust minus paper, scored and bootstrapped as :func:`write_table1` does
    (``exported``: the exported model's feature set, for the caption); returns the markdown."""
    per_clip = run.per_clip[run.per_clip["input"].isin(ev.FEATURE_SETS)]
    per_clip.to_csv(out["per_clip"], sep="\t", index=False)
    table = ev.feature_set_table(per_clip, corpus, n_boot=bootstrap)
    table.to_csv(out["table"], index=False)
    diffs = ev.robust_differences(per_clip, corpus, n_boot=bootstrap)
    diffs.to_csv(out["differences"], index=False)
    markdown = ev.robust_table_markdown(table, diffs, corpus, headline, exported)
    write_text_atomic(out["markdown"], markdown)
    return markdown
