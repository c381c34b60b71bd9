"""Issue 27 item 2, the learning curve, fixed in advance: does more data let the voice beat the
labels?

The grid (``learning_curve`` in the config): BBF on both inputs (the acoustic, proposed one and
the phoneme-based one) trained on N training clips for each N of the grid (the issue's 54, 108,
216, 432) and each of its seeds (3, 2 at 432), with the default run's learning rates (the ones
chosen on the validation clips) and patience, validated and tested on Table 1's own 6
validation and 6 test clips. As in the coupling sweep (:mod:`talkinghead.sweep`) the codes are
the AAM's shape codes of the true landmarks (no fitting, no rendering needed).

The training clips (:func:`training_clips`) are nested: the first N of one fixed order, which
starts with the corpus's own training clips (a stratified order, so that 54 takes about half of
each emotion) and goes on with new clips of the same generator (:func:`extra_batches`): whole
corpora planned with new corpus seeds (``corpus_seeds``: new stress, prosody and affect draws;
the sentences of the same SAVEE-shaped lists), of which the clips of the training split are
kept, in the same stratified order. New clips are named ``b<k>_<clip>`` (batch ``k`` from 1)
and written without video (:func:`talkinghead.simulated.generate_clip_truth`); their inputs are
computed as the corpus's own are (:func:`clip_inputs`).

The networks' test clips are scored as Table 1 scores its networks
(:func:`talkinghead.evaluation.score_clips`, codes standardised with the corpus's training
clips' statistics; :func:`score_runs`) and summarised per N with the seed-and-clip intervals of
:func:`talkinghead.evaluation.table1` and the paired differences of
:func:`talkinghead.evaluation.paired_differences` (:func:`curve_table`); the emotion stand-in
(:mod:`talkinghead.objective`: the shrinkage LDA trained on the corpus's training clips' true
codes) is scored on the predictions. :func:`trend` says whether the two inputs' lines cross, or
where a straight line in log N through the differences would make them cross, with a
bootstrap interval. The oracle lines are the oracle budget's test rows
(:mod:`talkinghead.oracle`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from talkinghead import evaluation as ev
from talkinghead.errors import InputError
from talkinghead.metrics import crossed_bootstrap
from talkinghead.savee import EMOTION_CODES, parse_clip_id
from talkinghead.simulated.affect import Couplings
from talkinghead.simulated.plan import ClipPlan, plan_corpus, plan_from_config

#: The two inputs compared, proposed first.
INPUTS = ("acoustic", "phonetic")
#: The oracle budget's rows drawn as lines beside the curves (:data:`talkinghead.oracle.ORACLES`).
ORACLE_LINES = ("label_only", "phones_only", "phones_label", "voice_all")
#: The comparison of each N: proposed minus phoneme-based, as Table 1 names it.
FINDING = "speech_beats_phonemes"


@dataclass(frozen=True)
class Design:
    """The learning curve's grid as the workflow runs it.

    ``runs``: every network ``(n_train, input, seed)``, N outermost (the order of the
    workflow's predictions); ``train_clips[n]``: the N training clips, in the pool's order;
    ``parts``: job name ``b<k>g<j>`` -> the new clips' plans it generates; ``part_of``: new
    clip name -> its job; ``emotion``: emotion code of every new clip."""

    runs: list[tuple[int, str, int]]
    train_clips: dict[int, list[str]]
    parts: dict[str, list[ClipPlan]]
    part_of: dict[str, str] = field(default_factory=dict)
    emotion: dict[str, str] = field(default_factory=dict)


def extra_name(batch: int, clip_id: str) -> str:
    """A new clip's name: ``b<batch>_<clip id>`` (never a corpus clip's, which has no ``_``)."""
    return f"b{int(batch)}_{clip_id}"


def stratified_order(clips: Sequence[str], emotion_of: Mapping[str, str], seed: int) -> list[str]:
    """``clips`` in an order whose every prefix holds each emotion about in proportion: within
    each emotion a seeded shuffle, the ``j``-th of ``m`` clips placed at ``(j + 0.5) / m``, all
    merged by that place (ties in :data:`talkinghead.savee.EMOTION_CODES`' order)."""
    rng = np.random.default_rng(seed)
    keyed = []
    codes = sorted({emotion_of[c] for c in clips}, key=lambda e: (EMOTION_CODES + (e,)).index(e))
    for rank, emotion in enumerate(codes):
        members = sorted(c for c in clips if emotion_of[c] == emotion)
        members = [members[i] for i in rng.permutation(len(members))]
        keyed += [((j + 0.5) / len(members), rank, c) for j, c in enumerate(members)]
    return [c for _, _, c in sorted(keyed)]


def check_section(section: Mapping, corpus_seed: int) -> None:
    """The ``learning_curve`` section's cross-field rules (one line naming the key)."""
    seeds = [int(s) for s in section["corpus_seeds"]]
    if len(set(seeds)) != len(seeds) or int(corpus_seed) in seeds:
        raise InputError(
            f"learning_curve.corpus_seeds {seeds}: must be distinct and differ from the corpus's "
            f"synthetic.seed {corpus_seed} (the new clips must be new)"
        )
    sizes = [int(g["n_train"]) for g in section["grid"]]
    if len(set(sizes)) != len(sizes):
        raise InputError(f"learning_curve.grid: n_train {sizes} repeats a value")


def extra_batches(
    synthetic: Mapping, split: Mapping, speaker: str, corpus_seeds: Sequence[int]
) -> list[list[ClipPlan]]:
    """For each corpus seed, the training split's clips of a corpus planned as the workflow
    plans its own (the ``synthetic`` and ``split`` sections) with that seed instead: new stress,
    prosody and affect draws, the same sentence lists and emotions."""
    out = []
    for seed in corpus_seeds:
        plan = plan_corpus(
            speaker,
            synthetic["n_per_emotion"],
            synthetic["n_neutral"],
            int(seed),
            split_seed=split["seed"],
            n_val=split["n_val"],
            n_test=split["n_test"],
            sentences=synthetic.get("sentences", "full"),
            couplings=Couplings.from_config(synthetic.get("affect")),
        )
        out.append([p for p in plan if p.split == "train"])
    return out


def training_clips(
    n_train: int,
    corpus_train: Sequence[str],
    batches: Sequence[Sequence[ClipPlan]],
    seed: int = 0,
) -> list[str]:
    """The first ``n_train`` clips of the pool: the corpus's training clips, then each batch's
    new clips (:func:`extra_name`), each in its :func:`stratified_order`."""
    emotion = {c: parse_clip_id(c).emotion for c in corpus_train}
    pool = stratified_order(corpus_train, emotion, seed)
    for k, batch in enumerate(batches, start=1):
        names = {extra_name(k, p.clip_id): p.emotion_code for p in batch}
        pool += stratified_order(list(names), names, seed)
        if len(pool) >= n_train:
            break
    if not 1 <= n_train <= len(pool):
        raise InputError(
            f"learning_curve.grid: n_train={n_train} needs more clips than the pool holds "
            f"({len(pool)}: the corpus's training clips and one batch per corpus_seeds entry)"
        )
    return pool[:n_train]


def design(
    synthetic: Mapping, split: Mapping, speaker: str, section: Mapping, clips_per_job: int
) -> Design:
    """The :class:`Design` of the config's ``learning_curve`` section on the corpus the
    ``synthetic`` and ``split`` sections plan (only the batches the largest N needs; their
    clips in jobs of ``clips_per_job``)."""
    check_section(section, synthetic["seed"])
    corpus = plan_from_config(dict(synthetic), dict(split), speaker)
    corpus_train = [p.clip_id for p in corpus if p.split == "train"]
    batches = extra_batches(synthetic, split, speaker, section["corpus_seeds"])
    sizes = sorted(int(g["n_train"]) for g in section["grid"])
    chosen = {n: training_clips(n, corpus_train, batches, section["order_seed"]) for n in sizes}
    used = set(chosen[sizes[-1]])
    parts: dict[str, list[ClipPlan]] = {}
    for k, batch in enumerate(batches, start=1):
        wanted = [p for p in batch if extra_name(k, p.clip_id) in used]
        for j in range(0, len(wanted), clips_per_job):
            parts[f"b{k}g{j // clips_per_job + 1:02d}"] = wanted[j : j + clips_per_job]
    part_of, emotion = {}, {}
    for part, plans in parts.items():
        k = int(part[1 : part.index("g")])
        for p in plans:
            part_of[extra_name(k, p.clip_id)] = part
            emotion[extra_name(k, p.clip_id)] = p.emotion_code
    runs = [
        (int(g["n_train"]), inp, int(s))
        for g in sorted(section["grid"], key=lambda g: int(g["n_train"]))
        for inp in INPUTS
        for s in g["seeds"]
    ]
    return Design(runs, chosen, parts, part_of, emotion)


def clip_inputs(
    audio: np.ndarray,
    sr: int,
    truth: Mapping,
    labels,
    phones: Sequence[str],
    emotion_code: str,
    encode,
    acoustic: Mapping,
    window_s: float,
    edge_phone: str | None,
) -> dict[str, np.ndarray]:
    """A new clip's inputs and codes, as the corpus pipeline makes its own: ``acoustic``
    ``(F, 40)`` (paper 3.1, at the video frames that the audio covers, as
    :func:`talkinghead.frames.pair_clip` pairs them), ``phonetic`` ``(F, 3I+3+7)`` and ``codes``
    ``(F, n_shape)`` float32 (``encode``: ``(F, 68, 2)`` landmarks -> shape codes)."""
    from talkinghead.acoustic import acoustic_features
    from talkinghead.frames import frame_count, frame_times
    from talkinghead.phonetic import phonetic_features

    fps = float(truth["fps"])
    n = min(len(truth["landmarks"]), frame_count(len(audio), sr, fps, rounding="floor"))
    times = frame_times(n, fps)
    signal = np.asarray(audio)[: int(round(n / fps * sr))]
    emotion = EMOTION_CODES.index(emotion_code)
    return {
        "acoustic": acoustic_features(signal, sr, times, window_s=window_s, **acoustic),
        "phonetic": phonetic_features(labels, times, phones, emotion, edge_phone=edge_phone),
        "codes": np.asarray(encode(np.asarray(truth["landmarks"][:n], float)), np.float32),
    }


def load_predictions(
    runs: Sequence[tuple[int, str, int]], paths: Sequence[str | os.PathLike]
) -> dict[tuple[int, str, int], dict[str, np.ndarray]]:
    """Each run's test predictions, labelled by the run they were made for (never parsed from
    the paths)."""
    out = {}
    for run, path in zip(runs, paths, strict=True):
        with np.load(path) as data:
            out[tuple(run)] = {c: data[c] for c in data.files}
    return out


def emotion_stand_in(codes: Mapping[str, np.ndarray], train: Sequence[str]):
    """The objective emotion stand-in (:func:`talkinghead.objective.train_emotion_classifier`)
    trained on the corpus's training clips' true codes."""
    from talkinghead.objective import train_emotion_classifier

    emotions = {c: parse_clip_id(c).emotion for c in train}
    return train_emotion_classifier({c: codes[c] for c in train}, emotions)


def score_runs(
    predictions: Mapping[tuple[int, str, int], Mapping[str, np.ndarray]],
    codes: Mapping[str, np.ndarray],
    split: Mapping[str, str],
    arch: str = "BBF",
) -> pd.DataFrame:
    """One row per (run, test clip): ``n_train, input, arch, seed`` and Table 1's per-clip scores
    (:func:`talkinghead.evaluation.score_clips`, codes standardised with the corpus's training
    clips' statistics, the same for every N), and ``emotion_correct`` (1 where the emotion
    stand-in names the clip's emotion from the predicted codes, else 0)."""
    from talkinghead.objective import predict_emotions
    from talkinghead.training import fit_stats

    train = sorted(c for c in codes if split[c] == "train")
    test = sorted(c for c in codes if split[c] == "test")
    stats = fit_stats([codes[c] for c in train])
    classifier = emotion_stand_in(codes, train)
    tables = []
    for (n, inp, seed), pred in predictions.items():
        missing = [c for c in test if c not in pred]
        if missing:
            raise InputError(f"learning curve N={n} {inp} seed {seed}: no prediction of {missing}")
        table = ev.score_clips(pred, codes, test, stats.mean, stats.std)
        named = predict_emotions(classifier, {c: pred[c] for c in test})
        correct = [float(named[c] == parse_clip_id(c).emotion) for c in test]
        tables.append(table.assign(n_train=int(n), input=inp, arch=arch, seed=int(seed),
                                   emotion_correct=correct))  # fmt: skip
    per_clip = pd.concat(tables, ignore_index=True)
    first = ["n_train", "input", "arch", "seed"]
    return per_clip[first + [c for c in per_clip.columns if c not in first]]


def true_code_accuracy(codes: Mapping[str, np.ndarray], split: Mapping[str, str]) -> float:
    """The emotion stand-in's accuracy on the test clips' true codes (its reference line)."""
    from talkinghead.objective import predict_emotions

    train = sorted(c for c in codes if split[c] == "train")
    test = sorted(c for c in codes if split[c] == "test")
    named = predict_emotions(emotion_stand_in(codes, train), {c: codes[c] for c in test})
    return float(np.mean([named[c] == parse_clip_id(c).emotion for c in test]))


def curve_table(
    per_clip: pd.DataFrame, ceilings: pd.DataFrame, n_boot: int = 1000, seed: int = 0
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(table, differences)``. ``table``: one row per (N, input) with
    :func:`talkinghead.evaluation.table1`'s columns (mean over seeds, SD over seeds, 95 %
    interval over seeds and clips resampled together) and ``emotion_accuracy`` with its
    interval, then the oracle budget's test rows (``ceilings``) as rows of input ``oracle:<name>``.
    ``differences``: per N, acoustic minus phonetic paired over seeds and clips, both readings
    (:func:`talkinghead.evaluation.paired_differences`)."""
    rows, diffs = [], []
    pair = [(FINDING, (INPUTS[0], "BBF"), (INPUTS[1], "BBF"))]
    for n, part in per_clip.groupby("n_train", sort=True):
        arch = part["arch"].iloc[0]
        table = ev.table1(part, n_boot, seed)
        for r in table.to_dict("records"):
            correct = ev.seed_table(part, r["input"], r["arch"], "emotion_correct")
            low, high = np.quantile(crossed_bootstrap(correct.to_numpy(), n_boot, seed),
                                    [0.025, 0.975])  # fmt: skip
            rows.append({"n_train": int(n)} | r | {
                "emotion_accuracy": float(correct.to_numpy().mean()),
                "emotion_accuracy_ci_low": float(low),
                "emotion_accuracy_ci_high": float(high),
            })  # fmt: skip
        pairs = [(f, (a[0], arch), (b[0], arch)) for f, a, b in pair]
        diffs.append(ev.paired_differences(part, pairs, n_boot, seed).assign(n_train=int(n)))
    test = ceilings[ceilings["clips"] == "test"].set_index("oracle")
    for oracle in ORACLE_LINES:
        if oracle in test.index:
            line = {s: float(test.loc[oracle, s]) for s in ev.READINGS}
            rows.append({"n_train": np.nan, "input": f"oracle:{oracle}", "arch": ""} | line)
    differences = pd.concat(diffs, ignore_index=True)
    differences = differences[["n_train", *[c for c in differences.columns if c != "n_train"]]]
    return pd.DataFrame(rows), differences


def trend(
    per_clip: pd.DataFrame, score: str, n_boot: int = 1000, seed: int = 0
) -> dict[str, float | str]:
    """Whether the proposed input's line crosses the phoneme-based one as N grows, on
    ``score``. The paired differences' means per N (:func:`curve_table`) are fitted with a
    straight line in log2 N; each bootstrap replicate (seeds and clips resampled per N,
    :func:`talkinghead.metrics.crossed_bootstrap`) is fitted the same way. Returns
    ``crossed`` ("between N=a and N=b", or "no"), ``slope`` (difference per doubling of N) with
    ``slope_ci_low/high``, ``at_largest`` (the fitted difference at the largest N),
    ``crossing_n`` (where the fitted line reaches 0: NaN where the slope does not lead there)
    with ``crossing_n_low/high`` (5 and 95 % of the replicates' crossings, those that never
    cross counted as infinite) and ``p_crossing`` (share of replicates whose line reaches 0 at a
    larger N)."""
    sizes, means, boots = [], [], []
    for n, part in per_clip.groupby("n_train", sort=True):
        diff = ev.paired_table(part, (INPUTS[0], "BBF"), (INPUTS[1], "BBF"), score).to_numpy()
        sizes.append(float(n))
        means.append(float(diff.mean()))
        boots.append(crossed_bootstrap(diff, n_boot, seed + len(sizes)))
    if len(sizes) < 2:
        raise InputError("learning curve trend: needs at least two N")
    x, means = np.log2(sizes), np.array(means)
    crossed = "no"
    for k in range(1, len(means)):
        if np.sign(means[k]) != np.sign(means[k - 1]):
            crossed = f"between N={int(sizes[k - 1])} and N={int(sizes[k])}"
            break
    slope, intercept = np.polyfit(x, means, 1)
    fits = np.polyfit(x, np.stack(boots), 1)  # (2, n_boot)

    def crossing(b, a):
        at = -a / b if b != 0 else np.inf
        ahead = at > x[-1] and np.sign(b) != np.sign(a + b * x[-1])
        return float(np.exp2(min(at, 1000.0))) if ahead else np.inf

    reps = np.array([crossing(b, a) for b, a in fits.T])
    point = crossing(slope, intercept)
    return {
        "reading": score,
        "crossed": crossed,
        "slope": float(slope),
        "slope_ci_low": float(np.quantile(fits[0], 0.025)),
        "slope_ci_high": float(np.quantile(fits[0], 0.975)),
        "at_largest": float(intercept + slope * x[-1]),
        "crossing_n": point if np.isfinite(point) else np.nan,
        "crossing_n_low": float(np.quantile(reps, 0.05, method="inverted_cdf")),
        "crossing_n_high": float(np.quantile(reps, 0.95, method="inverted_cdf")),
        "p_crossing": float(np.mean(np.isfinite(reps))),
    }


def plot_curve(table: pd.DataFrame, true_accuracy: float | None = None, title: str = ""):
    """Both readings of CORR and the emotion stand-in's accuracy of each input against N (log
    axis) with their 95 % seed-and-clip intervals, beside the oracle lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = (*ev.READINGS, "emotion_accuracy")
    fig, axes = plt.subplots(1, len(panels), figsize=(13, 4.2))
    nets = table[table["input"].isin(INPUTS)]
    oracles = table[table["input"].str.startswith("oracle:")]
    names = {"acoustic": "proposed (acoustic)", "phonetic": "phoneme-based (phones + label)"}
    for ax, score in zip(axes, panels, strict=True):
        for k, inp in enumerate(INPUTS):
            rows = nets[nets["input"] == inp].sort_values("n_train")
            n, y = rows["n_train"].to_numpy(float), rows[score].to_numpy(float)
            err = np.stack([y - rows[f"{score}_ci_low"], rows[f"{score}_ci_high"] - y])
            shift = 1.0 + 0.03 * (k - 0.5)  # the two inputs' bars side by side
            ax.errorbar(n * shift, y, yerr=err, marker="o", capsize=3, label=names[inp])
        if score in ev.READINGS:
            styles = iter([":", "--", "-.", (0, (5, 1))])
            for r in oracles.itertuples():
                ax.axhline(getattr(r, score), color="grey", ls=next(styles), lw=1,
                           label=f"oracle {r.input.split(':', 1)[1]}")  # fmt: skip
        elif true_accuracy is not None:
            ax.axhline(true_accuracy, color="grey", ls="--", lw=1, label="on the true codes")
        ax.set_xscale("log", base=2)
        sizes = sorted(nets["n_train"].unique())
        ax.set_xticks(sizes, [str(int(s)) for s in sizes])
        ax.set_xlabel("training clips N (log axis)")
        ax.set_ylabel(score)
        ax.set_title(score if score in ev.READINGS else "emotion stand-in on the predictions")
        ax.legend(fontsize=6)
    fig.suptitle(title or "BBF trained on codes from the true landmarks (not the AAM fit)",
                 fontsize=9)  # fmt: skip
    fig.tight_layout()
    return fig


def curve_markdown(
    table: pd.DataFrame,
    diffs: pd.DataFrame,
    trends: Sequence[Mapping],
    corpus: str,
    headline: str,
    true_accuracy: float,
) -> str:
    """The learning curve's table, its paired differences and the trend, as markdown."""
    readings = sorted(ev.READINGS, key=lambda r: r != headline)
    nets = table[table["input"].isin(INPUTS)]
    lines = [
        f"The learning curve (issue 27, fixed in advance) on the test clips of corpus "
        f"'{corpus}': BBF trained on codes from the true landmarks, mean ± SD over seeds [95 % "
        "interval over seeds and clips]; the emotion stand-in is an objective measure, not a "
        "human judgement.",
        "",
        f"| N | input | {' | '.join(readings)} | emotion stand-in | seeds | clips |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in nets.to_dict("records"):
        cells = " | ".join(ev.score_cell(r, s) for s in readings)
        emotion = (f"{r['emotion_accuracy']:.2f} [{r['emotion_accuracy_ci_low']:.2f}, "
                   f"{r['emotion_accuracy_ci_high']:.2f}]")  # fmt: skip
        lines.append(f"| {int(r['n_train'])} | {r['input']} | {cells} | {emotion} "
                     f"| {int(r['n_seeds'])} | {int(r['n_clips'])} |")  # fmt: skip
    lines += ["", f"Oracle lines (the oracle budget's test rows); the stand-in on the true "
              f"codes: {true_accuracy:.2f}.", "", "| oracle | " + " | ".join(readings) + " |",
              "|---|" + "---|" * len(readings)]  # fmt: skip
    for r in table[table["input"].str.startswith("oracle:")].to_dict("records"):
        cells = " | ".join(f"{r[s]:.3f}" for s in readings)
        lines.append(f"| {r['input'].split(':', 1)[1]} | {cells} |")
    lines += ["", "Acoustic minus phoneme-based, paired over seeds and clips:", "",
              "| N | reading | difference [95 %] | verdict |", "|---|---|---|---|"]  # fmt: skip
    for d in diffs.sort_values(["n_train", "reading"], key=lambda c: c if c.name == "n_train"
                               else c != headline).itertuples():  # fmt: skip
        lines.append(f"| {int(d.n_train)} | {d.reading} | {d.difference:+.3f} "
                     f"[{d.ci_low:+.3f}, {d.ci_high:+.3f}] | {d.verdict} |")  # fmt: skip
    lines += [""]
    for t in trends:
        again = " again" if t["crossed"] != "no" else ""  # crossed: 0 again is a crossing back
        where = (f"the fitted line reaches 0{again} at N ≈ {t['crossing_n']:.0f}"
                 if np.isfinite(t["crossing_n"]) else f"the fitted line does not reach 0{again} "
                 "at a larger N")  # fmt: skip
        lines.append(
            f"- {t['reading']}: lines crossed: {t['crossed']}; the difference changes by "
            f"{t['slope']:+.3f} [{t['slope_ci_low']:+.3f}, {t['slope_ci_high']:+.3f}] per "
            f"doubling of N ({t['at_largest']:+.3f} fitted at the largest N); {where} "
            f"(90 % of the bootstrap lines: {t['crossing_n_low']:.0f} .. "
            f"{t['crossing_n_high']:.0f}; {100 * t['p_crossing']:.0f} % of them reach 0{again}; "
            "the interval assumes the straight line goes on, which the grid cannot show)."
        )
    return "\n".join(lines) + "\n"
