"""Table 1 of paper 4.3: CORR of every network, with spreads and findings (its figures:
:mod:`talkinghead.figures`).

Scores compare predicted facial codes with the codes fitted to the real frames (the paper's
ground truth), both standardised with the training clips' code statistics. Two readings of the
paper's CORR (its equation is missing) are first-class columns: ``corr_frame`` (per frame,
the correlation across the code dims, mean over frames and clips) and ``corr_time`` (per code
dimension, the correlation over the frames of a clip, mean over dims and clips); ``rmse`` is in
standardised code units. See :mod:`talkinghead.metrics`.

A network is trained once per seed. Table 1 gives per row (input, layout) the mean over seeds
of the mean over test clips, the standard deviation over seeds of those means, and a 95 %
interval from a bootstrap over test clips and seeds together
(:func:`talkinghead.metrics.crossed_bootstrap_ci`). Differences between two rows are paired: the
same seeds and clips are resampled for both. A claim of the paper "holds" when the interval of
its difference lies above 0, is "reversed" when it lies below 0, and is "not resolved" otherwise.

Rows beyond the paper's two inputs: ``label_only`` (the mean training code of the clip's
emotion, constant over the clip), ``phones`` (the phoneme network without the emotion one-hot),
``realistic`` (the phoneme networks fed aligner phones and a classified emotion) and ``ceiling``
(codes fitted to the frames against codes from the true landmarks; synthetic corpus only).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from talkinghead import metrics
from talkinghead.errors import InputError
from talkinghead.networks import PAPER_LAYOUTS
from talkinghead.savee import emotion_name_of, parse_clip_id

#: Paper Table 1 (SAVEE speaker DC, 6 test clips).
PAPER_TABLE1 = {
    "acoustic": {"FBF": 0.37770, "BFF": 0.38393, "BBF": 0.38857},
    "phonetic": {"FBF": 0.14549, "BFF": 0.15364, "BBF": 0.17053},
}
#: What each row's input is.
METHOD_NAMES = {
    "acoustic": "proposed (acoustic)",
    "phonetic": "phoneme-based (oracle: true phones + label)",
    "realistic": "phoneme-based (realistic: aligned phones + classified emotion)",
    "phones": "phones only (no emotion label)",
    "label_only": "label only (mean training code of the emotion)",
    "ceiling": "ceiling (AAM fit vs true-landmark codes)",
}
#: The two readings of CORR.
READINGS = ("corr_frame", "corr_time")
SCORES = (*READINGS, "rmse")
LABEL_ONLY_ARCH = "mean code"


def code_groups(n_shape: int, n_dims: int) -> dict[str, slice]:
    """The shape and appearance parts of an ``n_dims``-wide code: ``{"shape": 0..n_shape,
    "appearance": n_shape..n_dims}``."""
    if not 0 < n_shape < n_dims:
        raise InputError(f"code_groups: n_shape={n_shape} must lie in 1..{n_dims - 1}")
    return {"shape": slice(0, n_shape), "appearance": slice(n_shape, n_dims)}


def score_clips(
    predictions: Mapping[str, np.ndarray],
    truth: Mapping[str, np.ndarray],
    clips: Sequence[str],
    mean: np.ndarray,
    std: np.ndarray,
    n_shape: int | None = None,
) -> pd.DataFrame:
    """One row per clip: ``clip, emotion, n_frames, corr_frame, corr_cosine, corr_time, rmse``,
    ``corr_time_d1..`` (each code dim over time) and, with ``n_shape``, both readings on the
    shape and on the appearance half (``corr_frame_shape`` ...)."""
    n_dims = np.asarray(truth[clips[0]]).shape[1] if clips else 0
    groups = code_groups(n_shape, n_dims) if n_shape else None
    scores = metrics.per_clip_scores(
        [predictions[c] for c in clips], [truth[c] for c in clips], mean, std, groups
    )
    dims = scores.pop("corr_time_dims")
    table = pd.DataFrame(scores)
    for d in range(dims.shape[1]):
        table[f"corr_time_d{d + 1}"] = dims[:, d]
    table.insert(0, "emotion", [emotion_name_of(c) for c in clips])
    table.insert(0, "clip", list(clips))
    return table


def label_only_codes(
    codes: Mapping[str, np.ndarray], train_clips: Sequence[str], clips: Sequence[str]
) -> dict[str, np.ndarray]:
    """The label-only baseline: for each of ``clips``, the mean code over all frames of the
    training clips of its emotion, repeated for every frame of the clip: ``(frames, dims)``.

    An emotion no training clip has gets the mean over all training frames (never on the
    default corpus, whose training split holds every emotion).
    """
    if not train_clips:
        raise InputError("label_only_codes: no training clips")
    by_emotion: dict[str, list[np.ndarray]] = {}
    for c in train_clips:
        by_emotion.setdefault(parse_clip_id(c).emotion, []).append(np.asarray(codes[c], float))
    means = {e: np.concatenate(v).mean(axis=0) for e, v in by_emotion.items()}
    overall = np.concatenate([np.asarray(codes[c], float) for c in train_clips]).mean(axis=0)
    out = {}
    for c in clips:
        mean = means.get(parse_clip_id(c).emotion, overall)
        out[c] = np.repeat(mean[None], len(codes[c]), axis=0)
    return out


def seed_table(per_clip: pd.DataFrame, inp: str, arch: str, score: str) -> pd.DataFrame:
    """One row's scores as a ``(seeds, clips)`` table; clips some seed lacks are left out."""
    rows = per_clip[(per_clip["input"] == inp) & (per_clip["arch"] == arch)]
    if rows.empty:
        raise InputError(f"no per-clip scores for input {inp!r}, layout {arch!r}")
    return rows.pivot_table(index="seed", columns="clip", values=score).dropna(axis=1)


def table1(per_clip: pd.DataFrame, n_boot: int = 1000, seed: int = 0) -> pd.DataFrame:
    """Rows (input, arch): per score, mean over seeds, SD over seeds, 95 % interval.

    ``per_clip`` has columns ``input, arch, seed, clip`` and the :data:`SCORES`. For each score
    ``x`` the row has ``x`` (mean over seeds of the per-seed mean over clips), ``x_seed_sd``
    (SD over seeds, NaN for one seed), ``x_ci_low``/``x_ci_high`` (bootstrap over clips and
    seeds together) and ``x_s<seed>`` for every seed.
    """
    rows, per_seed = [], []
    for (inp, arch), _ in per_clip.groupby(["input", "arch"], sort=False):
        row = {"input": inp, "arch": arch, "method": METHOD_NAMES.get(inp, inp)}
        seeds_row = {}
        for score in SCORES:
            values = seed_table(per_clip, inp, arch, score)
            by_seed = values.mean(axis=1)
            low, high = metrics.crossed_bootstrap_ci(values.to_numpy(), n_boot, seed)
            row[score] = float(by_seed.mean())
            row[f"{score}_seed_sd"] = float(by_seed.std(ddof=1)) if len(by_seed) > 1 else np.nan
            row[f"{score}_ci_low"], row[f"{score}_ci_high"] = low, high
            seeds_row.update({f"{score}_s{s}": float(v) for s, v in by_seed.items()})
        row["n_seeds"], row["n_clips"] = values.shape
        row["paper_corr"] = PAPER_TABLE1.get(inp, {}).get(arch, np.nan)
        rows.append(row)
        per_seed.append(seeds_row)
    table = pd.concat([pd.DataFrame(rows), pd.DataFrame(per_seed)], axis=1)
    order = {"input": list(METHOD_NAMES), "arch": list(PAPER_LAYOUTS)}

    def rank(column: pd.Series) -> pd.Series:
        known = order[column.name]
        return column.map(lambda v: known.index(v) if v in known else len(known))

    return table.sort_values(["input", "arch"], key=rank, kind="stable", ignore_index=True)


def comparisons(per_clip: pd.DataFrame) -> list[tuple[str, tuple[str, str], tuple[str, str]]]:
    """The differences Table 1 reports, those whose two rows exist: ``(finding, a, b)``, read
    as ``a - b``. ``speech_beats_phonemes``: per layout, acoustic minus phonetic (the paper's
    first finding); ``bbf_best``: per input, BBF minus FBF and minus BFF (its second); then
    acoustic minus realistic phoneme-based per layout, and phonetic minus phones only."""
    have = set(zip(per_clip["input"], per_clip["arch"], strict=True))
    pairs = [("speech_beats_phonemes", ("acoustic", a), ("phonetic", a)) for a in PAPER_LAYOUTS]
    pairs += [
        ("bbf_best", (inp, "BBF"), (inp, other))
        for inp in ("acoustic", "phonetic")
        for other in ("FBF", "BFF")
    ]
    pairs += [("speech_beats_realistic", ("acoustic", a), ("realistic", a)) for a in PAPER_LAYOUTS]
    pairs += [("label_helps_phonemes", ("phonetic", a), ("phones", a)) for a in PAPER_LAYOUTS]
    return [p for p in pairs if p[1] in have and p[2] in have]


def paired_table(per_clip: pd.DataFrame, a: tuple[str, str], b: tuple[str, str], score: str):
    """``a - b`` as a ``(seeds, clips)`` table over the seeds and clips both rows have."""
    ta, tb = seed_table(per_clip, *a, score), seed_table(per_clip, *b, score)
    seeds = ta.index.intersection(tb.index)
    clips = ta.columns.intersection(tb.columns)
    if len(seeds) == 0 or len(clips) == 0:
        raise InputError(f"{a} and {b} share no seed or no test clip")
    return ta.loc[seeds, clips] - tb.loc[seeds, clips]


def verdict(low: float, high: float) -> str:
    """``holds`` (interval above 0), ``reversed`` (below 0) or ``not resolved``."""
    if low > 0:
        return "holds"
    if high < 0:
        return "reversed"
    return "not resolved"


def differences(per_clip: pd.DataFrame, n_boot: int = 1000, seed: int = 0) -> pd.DataFrame:
    """Every :func:`comparisons` pair under both readings: the mean paired difference, its
    95 % interval (clips and seeds resampled together, the same for both rows) and verdict."""
    return paired_differences(per_clip, comparisons(per_clip), n_boot, seed)


def paired_differences(
    per_clip: pd.DataFrame,
    pairs: Sequence[tuple[str, tuple[str, str], tuple[str, str]]],
    n_boot: int = 1000,
    seed: int = 0,
) -> pd.DataFrame:
    """``a - b`` of each ``(finding, a, b)`` of ``pairs`` (``a``, ``b``: (input, layout)) under
    both readings, as :func:`differences` reports them: one row per pair and reading."""
    rows = []
    for finding, a, b in pairs:
        for score in READINGS:
            diff = paired_table(per_clip, a, b, score)
            low, high = metrics.crossed_bootstrap_ci(diff.to_numpy(), n_boot, seed)
            rows.append(
                {
                    "finding": finding,
                    "reading": score,
                    "a": f"{a[0]} {a[1]}",
                    "b": f"{b[0]} {b[1]}",
                    "difference": float(diff.to_numpy().mean()),
                    "ci_low": low,
                    "ci_high": high,
                    "verdict": verdict(low, high),
                    "n_seeds": diff.shape[0],
                    "n_clips": diff.shape[1],
                }
            )
    columns = ["finding", "reading", "a", "b", "difference", "ci_low", "ci_high", "verdict"]
    return pd.DataFrame(rows, columns=[*columns, "n_seeds", "n_clips"])


#: The paper's two findings in words.
FINDINGS = {
    "speech_beats_phonemes": "speech beats phonemes + emotion (proposed minus phoneme-based)",
    "bbf_best": "BBF is the best layout (BBF minus FBF and minus BFF)",
}


def combined_verdict(verdicts: Sequence[str]) -> str:
    """A claim made for every layout (or input): ``holds`` when every difference holds,
    ``reversed`` when any is reversed (a resolved counter-example), else ``not resolved``."""
    if verdicts and all(v == "holds" for v in verdicts):
        return "holds"
    if any(v == "reversed" for v in verdicts):
        return "reversed"
    return "not resolved"


def findings(diffs: pd.DataFrame, headline: str = "corr_time") -> dict[str, object]:
    """Verdicts on the paper's two findings under each reading, from :func:`differences`."""
    out: dict[str, object] = {"headline": headline, "readings": {}}
    for score in READINGS:
        found = {}
        for key, claim in FINDINGS.items():
            rows = diffs[(diffs["finding"] == key) & (diffs["reading"] == score)]
            if rows.empty:
                continue
            parts = [
                f"{r.a} - {r.b}: {r.difference:+.3f} [{r.ci_low:+.3f}, {r.ci_high:+.3f}] "
                f"{r.verdict}"
                for r in rows.itertuples()
            ]
            found[key] = {
                "verdict": combined_verdict(list(rows["verdict"])),
                "claim": claim,
                "differences": parts,
            }
        out["readings"][score] = found
    for key, value in out["readings"].get(headline, {}).items():
        out[key] = value["verdict"]
    return out


def score_cell(row: Mapping, score: str) -> str:
    """A table row's ``score`` as markdown: mean ± SD over seeds [95 % interval]."""
    spread = row.get(f"{score}_seed_sd")
    sd = f" ± {spread:.3f}" if spread is not None and np.isfinite(spread) else ""
    return f"{row[score]:.3f}{sd} [{row[f'{score}_ci_low']:.3f}, {row[f'{score}_ci_high']:.3f}]"


def table1_markdown(
    table: pd.DataFrame,
    corpus: str,
    diffs: pd.DataFrame | None = None,
    found: Mapping | None = None,
    headline: str = "corr_time",
) -> str:
    """Table 1 laid out as the paper's (headline reading, ours beside the paper's), then every
    row under both readings, the paired differences, and the verdicts in words."""
    n_seeds = int(table["n_seeds"].max()) if len(table) else 0
    lines = [
        f"CORR ({headline}) on the test clips of corpus '{corpus}' (ours: mean ± SD over "
        f"{n_seeds} training seed(s) [95 % interval over clips and seeds]) beside the paper's "
        "(SAVEE DC).",
        "",
        "| network | proposed (ours) | proposed (paper) | phoneme-based (ours) "
        "| phoneme-based (paper) |",
        "|---|---|---|---|---|",
    ]
    rows = {(r["input"], r["arch"]): r for r in table.to_dict("records")}
    for arch in [a for a in PAPER_LAYOUTS if a in set(table["arch"])]:
        cells = []
        for inp in ("acoustic", "phonetic"):
            r = rows.get((inp, arch))
            params = f" ({int(r['parameters']):,} params)" if r and "parameters" in r else ""
            cells += [
                score_cell(r, headline) + params if r else "-",
                f"{PAPER_TABLE1[inp][arch]:.5f}",
            ]
        lines.append(f"| {arch} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Every row under both readings (mean ± SD over seeds [95 % interval]):",
        "",
        "| method | layout | corr_frame | corr_time | RMSE | seeds | clips |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows.values():
        arch = r["arch"]
        if np.isfinite(r.get("lookahead_ms") or np.nan):
            arch += f" (causal, streaming look-ahead {r['lookahead_ms']:.1f} ms)"
        lines.append(
            f"| {r['method']} | {arch} | {score_cell(r, 'corr_frame')} "
            f"| {score_cell(r, 'corr_time')} "
            f"| {score_cell(r, 'rmse')} | {r['n_seeds']} | {r['n_clips']} |"
        )
    if diffs is not None and len(diffs):
        lines += [
            "",
            "Paired differences (a - b; 95 % interval over clips and seeds):",
            "",
            "| finding | reading | a - b | difference [95 %] | verdict |",
            "|---|---|---|---|---|",
        ]
        for d in diffs.itertuples():
            lines.append(
                f"| {d.finding} | {d.reading} | {d.a} - {d.b} | {d.difference:+.3f} "
                f"[{d.ci_low:+.3f}, {d.ci_high:+.3f}] | {d.verdict} |"
            )
    if found:
        lines += ["", f"Verdicts on the paper's findings (headline reading: {headline}):", ""]
        for score, by_claim in found["readings"].items():
            for item in by_claim.values():
                lines.append(
                    f"- {score}: {item['claim']}: **{item['verdict']}** "
                    f"({'; '.join(item['differences'])})"
                )
    return "\n".join(lines) + "\n"


#: The feature sets of the robust Table 1 (network input -> name): the paper's acoustic
#: features and the recording-path-robust ones (input ``robust``: ``talkinghead.networks.INPUTS``).
FEATURE_SETS = {"acoustic": "paper", "robust": "robust"}
#: A robust-minus-paper difference's :func:`verdict` in words.
ROBUST_VERDICTS = {
    "holds": "robust better",
    "reversed": "robust worse",
    "not resolved": "not resolved",
}


def _order(value: str, known: Sequence[str]) -> int:
    """Where ``value`` stands in ``known`` (after all of them when it is not there)."""
    return list(known).index(value) if value in known else len(known)


def _layout_rank(column: pd.Series) -> pd.Series:
    known = PAPER_LAYOUTS if column.name == "arch" else list(FEATURE_SETS.values())
    return column.map(lambda v: _order(v, known))


def feature_set_table(
    per_clip: pd.DataFrame, corpus: str, n_boot: int = 1000, seed: int = 0
) -> pd.DataFrame:
    """Table 1's rows (:func:`table1`) of the :data:`FEATURE_SETS` inputs, one per (layout,
    feature set): ``corpus, arch, features, input``, each score's mean over seeds, SD over
    seeds and 95 % interval (``x, x_seed_sd, x_ci_low, x_ci_high``), ``n_seeds, n_clips``."""
    table = table1(per_clip[per_clip["input"].isin(FEATURE_SETS)], n_boot, seed)
    suffixes = ("", "_seed_sd", "_ci_low", "_ci_high")
    columns = [f"{score}{end}" for score in SCORES for end in suffixes]
    table = table[["arch", "input", *columns, "n_seeds", "n_clips"]].copy()
    table.insert(1, "features", table["input"].map(FEATURE_SETS))
    table.insert(0, "corpus", corpus)
    return table.sort_values(["arch", "features"], key=_layout_rank, ignore_index=True)


def robust_differences(
    per_clip: pd.DataFrame, corpus: str, n_boot: int = 1000, seed: int = 0
) -> pd.DataFrame:
    """Robust minus paper features per layout both have, under both readings, paired over
    clips and seeds as Table 1's differences (:func:`paired_differences`); ``verdict`` in
    words (:data:`ROBUST_VERDICTS`), ``corpus`` first."""
    have = set(zip(per_clip["input"], per_clip["arch"], strict=True))
    archs = sorted({a for _, a in have}, key=lambda a: _order(a, PAPER_LAYOUTS))
    pairs = [
        ("robust_minus_paper", ("robust", a), ("acoustic", a))
        for a in archs
        if ("robust", a) in have and ("acoustic", a) in have
    ]
    diffs = paired_differences(per_clip, pairs, n_boot, seed)
    diffs["verdict"] = diffs["verdict"].map(ROBUST_VERDICTS)
    diffs.insert(0, "corpus", corpus)
    return diffs


def robust_table_markdown(
    table: pd.DataFrame,
    diffs: pd.DataFrame,
    corpus: str,
    headline: str = "corr_time",
    exported: str = "robust",
) -> str:
    """The robust Table 1 (:func:`feature_set_table`, :func:`robust_differences`) as markdown:
    every (layout, feature set) under both readings and RMSE, then robust minus paper."""
    readings = sorted(READINGS, key=lambda r: r != headline)
    n_seeds = int(table["n_seeds"].max()) if len(table) else 0
    lines = [
        f"CORR on the test clips of corpus '{corpus}' with the paper's acoustic features and "
        f"with the recording-path-robust features (mean ± SD over {n_seeds} training seed(s) "
        f"[95 % interval over clips and seeds]; headline reading {headline}). Table 1 uses "
        f"the paper's features; the exported model uses the {exported} features "
        "(config `synthesize.input`).",
        "",
        f"| layout | features | {' | '.join(readings)} | RMSE | seeds | clips |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in table.to_dict("records"):
        cells = " | ".join(score_cell(r, score) for score in readings)
        lines.append(
            f"| {r['arch']} | {r['features']} | {cells} | {score_cell(r, 'rmse')} "
            f"| {r['n_seeds']} | {r['n_clips']} |"
        )
    lines += [
        "",
        "Robust minus paper features (paired over clips and seeds; 95 % interval):",
        "",
        "| layout | reading | robust - paper [95 %] | verdict |",
        "|---|---|---|---|",
    ]
    for d in diffs.sort_values("reading", key=lambda c: c != headline, kind="stable").itertuples():
        lines.append(
            f"| {d.a.split()[-1]} | {d.reading} | {d.difference:+.3f} "
            f"[{d.ci_low:+.3f}, {d.ci_high:+.3f}] | **{d.verdict}** |"
        )
    return "\n".join(lines) + "\n"


def breakdown_by_emotion(per_clip: pd.DataFrame) -> pd.DataFrame:
    """Both readings per (input, arch, emotion): mean over the clips of that emotion and seeds."""
    grouped = per_clip.groupby(["input", "arch", "emotion"], sort=False)
    table = grouped[list(READINGS)].mean()
    table["n_clips"] = grouped["clip"].nunique()
    return table.reset_index()


def breakdown_by_dimension(per_clip: pd.DataFrame) -> pd.DataFrame:
    """Per (input, arch): ``corr_time`` of every code dim and both readings on the shape and
    appearance halves, means over clips and seeds."""
    columns = [c for c in per_clip.columns if c.startswith("corr_time_d")]
    columns += [f"{score}_{half}" for half in ("shape", "appearance") for score in READINGS]
    columns = [c for c in columns if c in per_clip.columns]
    return per_clip.groupby(["input", "arch"], sort=False)[columns].mean().reset_index()
