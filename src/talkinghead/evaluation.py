"""Table 1 and the figures of paper 4.3: CORR of every network, with spreads and findings.

Scores compare predicted facial codes with the codes fitted to the real frames (the paper's
ground truth), both standardised with the training clips' code statistics. Columns: ``corr``
(the paper's CORR, per-frame correlation over the 16 code dims; see :mod:`talkinghead.metrics`),
``corr_time`` (the other reading: per-dimension correlation over time) and ``rmse``
(standardised code units).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from talkinghead import metrics
from talkinghead.savee import EMOTIONS, parse_clip_id

#: Paper Table 1 (SAVEE speaker DC, 6 test clips).
PAPER_TABLE1 = {
    "acoustic": {"FBF": 0.37770, "BFF": 0.38393, "BBF": 0.38857},
    "phonetic": {"FBF": 0.14549, "BFF": 0.15364, "BBF": 0.17053},
}
METHOD_NAMES = {"acoustic": "proposed (acoustic)", "phonetic": "phoneme-based"}


def parse_network(name: str) -> tuple[str, str, int]:
    """``acoustic_BBF_s0`` -> ``("acoustic", "BBF", 0)``."""
    inp, arch, seed = name.split("_")
    return inp, arch, int(seed.lstrip("s"))


def score_clips(
    predictions: Mapping[str, np.ndarray],
    truth: Mapping[str, np.ndarray],
    clips: Sequence[str],
    mean: np.ndarray,
    std: np.ndarray,
) -> pd.DataFrame:
    """One row per clip: ``clip, emotion, n_frames, corr, corr_cosine, corr_time, rmse``."""
    scores = metrics.per_clip_scores(
        [predictions[c] for c in clips], [truth[c] for c in clips], mean=mean, std=std
    )
    table = pd.DataFrame(scores).rename(columns={"corr_frame": "corr"})
    table.insert(0, "emotion", [EMOTIONS[parse_clip_id(c).emotion] for c in clips])
    table.insert(0, "clip", list(clips))
    return table


def table1(per_clip: pd.DataFrame, n_boot: int = 1000, seed: int = 0) -> pd.DataFrame:
    """Rows (input, arch): mean over test clips (and seeds) with a bootstrap CI over clips.

    ``per_clip`` has columns ``network, input, arch, seed, clip, corr, corr_time, rmse``.
    """
    rows = []
    for (inp, arch), group in per_clip.groupby(["input", "arch"], sort=False):
        by_clip = group.groupby("clip")[["corr", "corr_time", "rmse"]].mean()
        seeds = group.groupby("seed")["corr"].mean()
        low, high = metrics.bootstrap_ci(by_clip["corr"].to_numpy(), n_boot=n_boot, seed=seed)
        rows.append(
            {
                "input": inp,
                "arch": arch,
                "corr": by_clip["corr"].mean(),
                "corr_ci_low": low,
                "corr_ci_high": high,
                "corr_seed_std": seeds.std(ddof=1) if len(seeds) > 1 else np.nan,
                "n_seeds": len(seeds),
                "corr_time": by_clip["corr_time"].mean(),
                "rmse": by_clip["rmse"].mean(),
                "n_clips": len(by_clip),
                "paper_corr": PAPER_TABLE1.get(inp, {}).get(arch, np.nan),
            }
        )
    return pd.DataFrame(rows)


def findings(table: pd.DataFrame) -> dict[str, object]:
    """Whether the paper's two findings hold: proposed beats phoneme-based; BBF is best."""
    out: dict[str, object] = {}
    six = table[table["arch"].isin(PAPER_TABLE1["acoustic"])]
    pivot = six.pivot(index="arch", columns="input", values="corr")
    if {"acoustic", "phonetic"} <= set(pivot.columns):
        wins = (pivot["acoustic"] > pivot["phonetic"]).dropna()
        out["proposed_beats_phonetic"] = f"{int(wins.sum())} of {len(wins)} layouts"
        out["proposed_beats_phonetic_all"] = bool(wins.all())
    for inp in pivot.columns:
        best = pivot[inp].idxmax()
        out[f"best_layout_{inp}"] = best
        out[f"bbf_best_{inp}"] = bool(best == "BBF")
    return out


def streaming_lookahead_ms(model, meta: dict, sr: int) -> float | None:
    """Algorithmic latency of a causal network in the low-latency streaming mode (ms): the
    features' look-ahead less its input delay; None for a network that needs the whole
    utterance (a B layer)."""
    if not model.causal:
        return None
    from talkinghead.streaming import algorithmic_latency_s
    from talkinghead.synthesize import feature_settings

    fps = float(meta.get("fps") or 60.0)
    seconds = algorithmic_latency_s(
        int(sr), fps, feature_settings(meta), low_latency=True, input_delay=model.input_delay
    )
    return round(1000.0 * seconds, 1)


def table1_markdown(table: pd.DataFrame, corpus: str) -> str:
    """Table 1 laid out as the paper's (rows FBF/BFF/BBF; ours beside the paper's)."""
    lines = [
        f"CORR on the test clips of corpus '{corpus}' (ours) beside the paper's (SAVEE DC).",
        "",
        "| network | proposed (ours) | proposed (paper) | phoneme-based (ours) "
        "| phoneme-based (paper) |",
        "|---|---|---|---|---|",
    ]
    six = table[table["input"].isin(["acoustic", "phonetic"])]
    for arch in [a for a in ("FBF", "BFF", "BBF") if a in set(six["arch"])]:
        cells = []
        for inp in ("acoustic", "phonetic"):
            row = six[(six["arch"] == arch) & (six["input"] == inp)]
            if len(row):
                r = row.iloc[0].to_dict()
                cells += [
                    f"{r['corr']:.5f} [{r['corr_ci_low']:.3f}, {r['corr_ci_high']:.3f}]"
                    + (f" ({int(r['parameters']):,} params)" if "parameters" in r else ""),
                    f"{r['paper_corr']:.5f}",
                ]
            else:
                cells += ["-", f"{PAPER_TABLE1[inp][arch]:.5f}"]
        lines.append(f"| {arch} | " + " | ".join(cells) + " |")
    causal = table[table["lookahead_ms"].notna()] if "lookahead_ms" in table else table[:0]
    for r in causal.itertuples():
        lines.append(
            f"| {r.arch} ({r.input}, causal, streaming look-ahead {r.lookahead_ms:.1f} ms) | "
            f"{r.corr:.5f} [{r.corr_ci_low:.3f}, {r.corr_ci_high:.3f}] | - | - | - |"
        )
    return "\n".join(lines) + "\n"


def plot_corr_bars(table: pd.DataFrame, ceiling: float | None = None):
    """Grouped bars of CORR per layout and input, with bootstrap intervals and paper values."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.0), layout="constrained")
    ax = fig.add_subplot()
    archs = list(dict.fromkeys(table["arch"]))
    inputs = list(dict.fromkeys(table["input"]))
    width = 0.8 / max(len(inputs), 1)
    for k, inp in enumerate(inputs):
        sub = table[table["input"] == inp].set_index("arch").reindex(archs)
        x = np.arange(len(archs)) + (k - (len(inputs) - 1) / 2) * width
        err = np.vstack([sub["corr"] - sub["corr_ci_low"], sub["corr_ci_high"] - sub["corr"]])
        ax.bar(x, sub["corr"], width, yerr=err, capsize=3, label=METHOD_NAMES.get(inp, inp))
        ax.plot(x, sub["paper_corr"], "k_", markersize=14, markeredgewidth=2)
    ax.plot([], [], "k_", markersize=10, markeredgewidth=2, label="paper (SAVEE DC)")
    if ceiling is not None and np.isfinite(ceiling):
        ax.axhline(ceiling, color="grey", ls=":", label="ceiling: fitted vs true-landmark codes")
    ax.set_xticks(np.arange(len(archs)), archs)
    ax.set_ylabel("CORR (test clips)")
    ax.legend(fontsize="small")
    return fig


def plot_per_emotion(per_clip: pd.DataFrame):
    """CORR per test clip's emotion, one bar group per network."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 4.0), layout="constrained")
    ax = fig.add_subplot()
    pivot = per_clip.groupby(["emotion", "network"])["corr"].mean().unstack("network")
    n = max(len(pivot.columns), 1)
    for k, net in enumerate(pivot.columns):
        x = np.arange(len(pivot)) + (k - (n - 1) / 2) * 0.8 / n
        ax.bar(x, pivot[net], 0.8 / n, label=net)
    ax.set_xticks(np.arange(len(pivot)), pivot.index, rotation=20)
    ax.set_ylabel("CORR")
    ax.legend(fontsize="x-small", ncol=2)
    return fig


def plot_trajectories(
    series: Mapping[str, np.ndarray], fps: float, dims: Sequence[int] = (0, 1, 8), title: str = ""
):
    """Code trajectories over time, one panel per code dimension; ``series``: label -> (F, 16)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 1.8 * len(dims) + 0.6), layout="constrained")
    axes = fig.subplots(len(dims), 1, sharex=True, squeeze=False)[:, 0]
    for ax, d in zip(axes, dims, strict=True):
        for label, codes in series.items():
            t = (np.arange(len(codes)) + 0.5) / fps
            ax.plot(t, codes[:, d], label=label, lw=1.5 if label == "fitted (truth)" else 1)
        kind = "shape" if d < 8 else "appearance"
        ax.set_ylabel(f"{kind} {d % 8 + 1}")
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
