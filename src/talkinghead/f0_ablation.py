"""Issue 27's fixed F0 ablation: does the F0 input decide whether the voice beats the labels?

The experiment is fixed in advance: BBF on the default split (108 training clips), 3 seeds,
everything else as Table 1's acoustic networks (their widths, learning rate and patience:
``hyper="acoustic"`` in :data:`talkinghead.networks.INPUTS`), with three F0 column sets
(:data:`F0_INPUTS`):

- (a) the paper's F0 in Hz, 0 when unvoiced: Table 1's own ``acoustic`` networks;
- (b) natural-log F0 interpolated through unvoiced frames, plus a voicing flag;
- (c) (b) with log F0 and energy as their deviation from the clip's mean (offline only).

(b) and (c) are made from the paper's rows (:func:`f0_input_features`), so the MFCCs, energy
and deltas are the same numbers; they are 41 columns wide (the paper's 40 with F0 replaced,
plus the flag). The networks are scored as Table 1's (:func:`talkinghead.table1.score_run`) and
compared in pairs over the same seeds and test clips (:func:`ablation_differences`). Table 1
keeps the paper's features whatever this shows.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from talkinghead import evaluation as ev
from talkinghead.acoustic import FEATURE_DIM, FEATURE_NAMES
from talkinghead.acoustic_settings import DEFAULT_SETTINGS
from talkinghead.errors import InputError
from talkinghead.networks import F0_ABLATION_INPUTS
from talkinghead.pitch import log_interp

#: The F0 column sets, by the network input that reads them, in the ablation's order.
F0_INPUTS: dict[str, str] = dict(
    zip(
        F0_ABLATION_INPUTS,
        (
            "(a) F0 in Hz, 0 unvoiced (paper)",
            "(b) log F0 interpolated + voicing flag",
            "(c) (b), log F0 and energy minus the clip's mean",
        ),
        strict=True,
    )
)
#: Columns of the (b) and (c) rows: the paper's with F0 as log F0, then the voicing flag.
F0_INPUT_NAMES: tuple[str, ...] = (*FEATURE_NAMES[:-1], "log_f0", "voiced")
#: The pairs compared, read as ``a - b``.
PAIRS = (("f0log", "acoustic"), ("f0norm", "acoustic"), ("f0norm", "f0log"))
#: A difference's :func:`talkinghead.evaluation.verdict` in words.
VERDICTS = {"holds": "a better", "reversed": "a worse", "not resolved": "not resolved"}
_F0, _ENERGY = FEATURE_NAMES.index("f0"), FEATURE_NAMES.index("e")


def f0_input_features(
    rows: np.ndarray, kind: str, fill_hz: float = DEFAULT_SETTINGS.f0_min
) -> np.ndarray:
    """F0 column set ``kind`` (a key of :data:`F0_INPUTS`) of a clip's paper feature rows
    ``(F, 40)`` (F0 in Hz, exactly 0 when unvoiced): the rows themselves for ``"acoustic"``,
    else ``(F, 41)`` float64 in :data:`F0_INPUT_NAMES`' order.

    ``"f0log"``: F0 becomes :func:`talkinghead.pitch.log_interp` of the Hz column (what
    ``f0_mode="log_interp"`` computes) and the last column is 1 where voiced, else 0.
    ``"f0norm"``: as ``"f0log"``, then log F0 minus its mean over the clip's voiced frames (0
    everywhere when nothing is voiced) and energy minus its mean over the clip's frames; the
    deltas do not change."""
    rows = np.asarray(rows, dtype=np.float64)
    if rows.ndim != 2 or rows.shape[1] != FEATURE_DIM:
        raise InputError(f"F0 input: expected feature rows (F, {FEATURE_DIM}), got {rows.shape}")
    if kind not in F0_INPUTS:
        raise InputError(f"F0 input {kind!r}: expected one of {', '.join(F0_INPUTS)}")
    if kind == "acoustic":
        return rows
    hz = rows[:, _F0]
    voiced = hz > 0
    out = np.concatenate([rows, voiced[:, None].astype(np.float64)], axis=1)
    out[:, _F0] = log_interp(hz, fill_hz)
    if kind == "f0norm":
        out[:, _F0] = out[:, _F0] - out[voiced, _F0].mean() if voiced.any() else 0.0
        out[:, _ENERGY] -= out[:, _ENERGY].mean()
    return out


def ablation_table(per_clip: pd.DataFrame, corpus: str, n_boot: int = 1000) -> pd.DataFrame:
    """One row per F0 input present in ``per_clip`` (Table 1's per-clip scores), as
    :func:`talkinghead.evaluation.table1` gives it, with ``corpus`` and ``f0_input`` first."""
    rows = per_clip[per_clip["input"].isin(F0_INPUTS)]
    if rows.empty:
        raise InputError("F0 ablation: no network of the ablation's inputs was scored")
    table = ev.table1(rows, n_boot)
    table = table.sort_values("input", key=lambda c: c.map(list(F0_INPUTS).index))
    table.insert(0, "f0_input", table["input"].map(F0_INPUTS))
    table.insert(0, "corpus", corpus)
    return table.reset_index(drop=True)


def ablation_differences(
    per_clip: pd.DataFrame, corpus: str, arch: str = "BBF", n_boot: int = 1000
) -> pd.DataFrame:
    """Each of :data:`PAIRS` in layout ``arch``, ``a - b`` paired over the seeds and test
    clips both have (:func:`talkinghead.evaluation.paired_differences`), both readings."""
    pairs = [(f"{a}_minus_{b}", (a, arch), (b, arch)) for a, b in PAIRS]
    diffs = ev.paired_differences(per_clip, pairs, n_boot)
    diffs.insert(0, "corpus", corpus)
    return diffs


def ablation_markdown(
    table: pd.DataFrame, diffs: pd.DataFrame, widths: Mapping[str, int], headline: str
) -> str:
    """The ablation's table and its paired differences as markdown (``widths``: each input's
    columns)."""
    corpus = table["corpus"].iloc[0]
    readings = sorted(ev.READINGS, key=lambda r: r != headline)
    lines = [
        f"The F0 ablation (issue 27, fixed in advance) on the test clips of corpus '{corpus}': "
        f"{', '.join(sorted(set(table['arch'])))}, {int(table['n_seeds'].max())} training "
        f"seed(s), mean ± SD over seeds [95 % interval over clips and seeds]. Table 1 keeps "
        "the paper's F0 (a).",
        "",
        f"| F0 input | columns | {' | '.join(readings)} | RMSE | seeds | clips |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in table.to_dict("records"):
        cells = " | ".join(ev.score_cell(r, score) for score in readings)
        lines.append(
            f"| {r['f0_input']} | {widths.get(r['input'], '?')} | {cells} "
            f"| {ev.score_cell(r, 'rmse')} | {r['n_seeds']} | {r['n_clips']} |"
        )
    lines += ["", "Paired differences (95 % interval over clips and seeds):", ""]
    lines += ["| a - b | reading | difference [95 %] | verdict |", "|---|---|---|---|"]
    for d in diffs.sort_values("reading", key=lambda c: c != headline, kind="stable").itertuples():
        lines.append(
            f"| {d.a.split()[0]} - {d.b.split()[0]} | {d.reading} | {d.difference:+.3f} "
            f"[{d.ci_low:+.3f}, {d.ci_high:+.3f}] | {VERDICTS[d.verdict]} |"
        )
    return "\n".join(lines) + "\n"
