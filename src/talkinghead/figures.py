"""The experiment's figures (paper 4.3, Figs. 4-5): Table 1 as bars, the readings per emotion and
per code dimension, code trajectories, and strips of decoded frames. Each function returns a
matplotlib Figure (drawn without a display) from the tables of :mod:`talkinghead.evaluation`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from talkinghead.evaluation import METHOD_NAMES, READINGS
from talkinghead.frames import frame_times


def _row_label(inp: str, arch: str) -> str:
    return f"{inp} {arch}"


def plot_corr_bars(table: pd.DataFrame, score: str = "corr_time", ceiling: float | None = None):
    """Grouped bars of one reading per layout and input: mean over seeds with the 95 % interval,
    every seed's value as a dot, and the paper's values."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.0), layout="constrained")
    ax = fig.add_subplot()
    archs = list(dict.fromkeys(table["arch"]))
    inputs = list(dict.fromkeys(table["input"]))
    width = 0.8 / max(len(inputs), 1)
    seed_cols = [
        c for c in table.columns if c.startswith(f"{score}_s") and c[len(score) + 2 :].isdigit()
    ]
    for k, inp in enumerate(inputs):
        sub = table[table["input"] == inp].set_index("arch").reindex(archs)
        x = np.arange(len(archs)) + (k - (len(inputs) - 1) / 2) * width
        err = np.vstack([sub[score] - sub[f"{score}_ci_low"], sub[f"{score}_ci_high"] - sub[score]])
        ax.bar(x, sub[score], width, yerr=err, capsize=3, label=METHOD_NAMES.get(inp, inp))
        for col in seed_cols:
            ax.plot(x, sub[col], "k.", markersize=3)
        if score == "corr_frame":
            ax.plot(x, sub["paper_corr"], "k_", markersize=14, markeredgewidth=2)
    if score == "corr_frame":
        ax.plot([], [], "k_", markersize=10, markeredgewidth=2, label="paper (SAVEE DC)")
    if ceiling is not None and np.isfinite(ceiling):
        ax.axhline(ceiling, color="grey", ls=":", label="ceiling: fitted vs true-landmark codes")
    ax.set_xticks(np.arange(len(archs)), archs)
    ax.set_ylabel(f"{score} (test clips)")
    ax.legend(fontsize="x-small")
    return fig


def plot_per_emotion(breakdown: pd.DataFrame):
    """Both readings per test clip's emotion (:func:`breakdown_by_emotion`), one bar a row."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 6.0), layout="constrained")
    axes = fig.subplots(len(READINGS), 1, sharex=True)
    labels = breakdown["input"] + " " + breakdown["arch"]
    for ax, score in zip(axes, READINGS, strict=True):
        pivot = breakdown.assign(row=labels).pivot_table(
            index="emotion", columns="row", values=score, sort=False
        )
        n = max(len(pivot.columns), 1)
        for k, net in enumerate(pivot.columns):
            x = np.arange(len(pivot)) + (k - (n - 1) / 2) * 0.8 / n
            ax.bar(x, pivot[net], 0.8 / n, label=net)
        ax.set_xticks(np.arange(len(pivot)), pivot.index, rotation=20)
        ax.set_ylabel(score)
    axes[0].legend(fontsize="x-small", ncol=3)
    return fig


def plot_per_dimension(breakdown: pd.DataFrame, n_shape: int):
    """``corr_time`` of every code dim (:func:`breakdown_by_dimension`), one line a row;
    shape dims left of the dotted line, appearance dims right."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 4.0), layout="constrained")
    ax = fig.add_subplot()
    dims = [c for c in breakdown.columns if c.startswith("corr_time_d")]
    x = np.arange(1, len(dims) + 1)
    for r in breakdown.itertuples():
        ax.plot(x, [getattr(r, d) for d in dims], marker=".", label=_row_label(r.input, r.arch))
    ax.axvline(n_shape + 0.5, color="grey", ls=":")
    ax.set_xticks(x, [f"s{i}" if i <= n_shape else f"a{i - n_shape}" for i in x])
    ax.set_xlabel("code dimension (s: shape, a: appearance)")
    ax.set_ylabel("corr_time (per dimension)")
    ax.legend(fontsize="x-small", ncol=2)
    return fig


def plot_trajectories(
    series: Mapping[str, np.ndarray],
    fps: float,
    n_shape: int,
    dims: Sequence[int] | None = None,
    title: str = "",
):
    """Code trajectories over time, one panel per code dimension (``dims``; default the first
    two shape and the first appearance dimension); ``series``: label -> (F, D) codes whose
    first ``n_shape`` dims are shape components."""
    from matplotlib.figure import Figure

    dims = (0, 1, n_shape) if dims is None else dims

    fig = Figure(figsize=(7.0, 1.8 * len(dims) + 0.6), layout="constrained")
    axes = fig.subplots(len(dims), 1, sharex=True, squeeze=False)[:, 0]
    for ax, d in zip(axes, dims, strict=True):
        for label, codes in series.items():
            t = frame_times(len(codes), fps)
            ax.plot(t, codes[:, d], label=label, lw=1.5 if label == "fitted (truth)" else 1)
        kind, number = ("shape", d + 1) if d < n_shape else ("appearance", d - n_shape + 1)
        ax.set_ylabel(f"{kind} {number}")
    axes[-1].set_xlabel("time (s)")
    axes[0].legend(fontsize="x-small", ncol=len(series))
    if title:
        axes[0].set_title(title)
    return fig


def plot_frame_strip(
    rows: Mapping[str, np.ndarray], step: int, n_columns: int = 8, title: str = ""
):
    """A strip of every ``step``-th frame: one row per label (e.g. original, proposed, phonetic).

    ``rows``: label -> ``(F, H, W, 3)`` uint8 frames of the same clip (paper Figs. 4 and 5).
    """
    from matplotlib.figure import Figure

    n_frames = min(len(v) for v in rows.values())
    picks = list(range(0, n_frames, step))[:n_columns]
    height, width = next(iter(rows.values())).shape[1:3]
    scale = 1.3 / height * 100
    fig = Figure(
        figsize=(len(picks) * width * scale / 100 + 1.2, len(rows) * 1.3 + 0.5),
        layout="constrained",
    )
    axes = fig.subplots(len(rows), len(picks), squeeze=False)
    for r, (label, frames) in enumerate(rows.items()):
        for c, i in enumerate(picks):
            ax = axes[r, c]
            ax.imshow(frames[i])
            ax.set_xticks([])
            ax.set_yticks([])
            if c == 0:
                ax.set_ylabel(label, fontsize="small")
            if r == 0:
                ax.set_title(f"frame {i}", fontsize="x-small")
    if title:
        fig.suptitle(title, fontsize="small")
    return fig
