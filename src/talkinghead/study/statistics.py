"""The paper's results of the user study from a table of answers (paper 4.4, Figs. 6-8).

:func:`analyse` turns a :func:`~talkinghead.study.answers.load_answers` table into the
paper's numbers: the emotion confusion of the silent item (i), the share of respondents
preferring the proposed method (ii; the paper's 77 %), and the five-point ratings of
compatibility (iii) and naturalness (iv), each with its test.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from talkinghead.objective import emotion_confusion
from talkinghead.savee import EMOTION_CODES
from talkinghead.study.design import RATING_QUESTIONS, SCALE_POINTS

# The paper's result for item (ii), for comparison only.
PAPER_PREFERENCE = {"share": 0.77, "n_subjects": 62}


def _wilcoxon_paired(a: np.ndarray, b: np.ndarray) -> dict:
    from scipy import stats

    d = a - b
    out = {
        "test": "Wilcoxon signed-rank on per-respondent mean ratings (two-sided)",
        "n": int(len(d)),
        "n_zero_differences": int(np.sum(d == 0)),
        "mean_difference": float(np.mean(d)) if len(d) else None,
        "median_difference": float(np.median(d)) if len(d) else None,
        "statistic": None,
        "p_value": None,
    }
    if np.count_nonzero(d) == 0:
        out["note"] = "no respondent rated the methods differently: no test"
        return out
    res = stats.wilcoxon(a, b)
    out["statistic"] = float(res.statistic)
    out["p_value"] = float(res.pvalue)
    return out


def analyse(answers: pd.DataFrame, key: Mapping, ci_level: float = 0.95) -> dict:
    """The paper's results from a :func:`load_answers` table (JSON-able dict).

    - ``emotion`` (item i, Fig. 6): per method (control first) the confusion
      matrix ``confusion[method][true][answered]`` over :data:`EMOTION_CODES`,
      accuracy, n, and an exact one-sided binomial test of accuracy against chance (1/7).
    - ``preference`` (item ii): ``per_respondent`` -- respondents who chose the
      proposed method in most of their pairs (ties left out) with an exact
      two-sided binomial test against 1/2 and a Clopper-Pearson interval (the
      paper's "77 % of subjects"); ``per_judgement`` -- share over all pair
      judgements (not independent; descriptive only).
    - ``compatibility`` / ``naturalness`` (items iii, iv; Figs. 7, 8): counts of
      each rating 1..5 per method, means, and a Wilcoxon signed-rank test on
      per-respondent mean ratings (proposed vs comparative).
    """
    from scipy import stats

    proposed, comparative = key["methods"]
    silent_methods = ([key["control"]] if key.get("control") else []) + [proposed, comparative]
    n_resp = int(answers["respondent_id"].nunique()) if len(answers) else 0
    out: dict = {
        "status": answers.attrs.get("status", f"{n_resp} respondents"),
        "design_id": key["design_id"],
        "n_respondents": n_resp,
        "methods": {"proposed": proposed, "comparative": comparative},
        "emotion": None,
        "preference": None,
        "compatibility": None,
        "naturalness": None,
        "paper": dict(PAPER_PREFERENCE),
    }
    if n_resp == 0:
        return out

    emo = answers[answers["question"] == "emotion"]
    chance = 1.0 / len(EMOTION_CODES)
    section: dict = {"labels": list(EMOTION_CODES), "methods": silent_methods, "chance": chance}
    section.update(confusion={}, accuracy={}, n={}, binomial_vs_chance={})
    for m in silent_methods:
        rows = emo[emo["method"] == m]
        cm = emotion_confusion(rows["emotion"].tolist(), rows["choice"].tolist())
        n, k = int(cm.sum()), int(np.trace(cm))
        section["confusion"][m] = cm.tolist()
        section["n"][m] = n
        section["accuracy"][m] = k / n if n else None
        if n:
            bt = stats.binomtest(k, n, chance, alternative="greater")
            section["binomial_vs_chance"][m] = {"k": k, "n": n, "p_value": float(bt.pvalue)}
    out["emotion"] = section

    better = answers[answers["question"] == "better"]
    per_resp = better.groupby("respondent_id")["method"].agg(
        lambda s: (int((s == proposed).sum()), len(s))
    )
    k_total = int((better["method"] == proposed).sum())
    wins = sum(1 for k, n in per_resp if 2 * k > n)
    losses = sum(1 for k, n in per_resp if 2 * k < n)
    ties = len(per_resp) - wins - losses
    pref: dict = {
        "per_judgement": {
            "k": k_total,
            "n": int(len(better)),
            "share": k_total / len(better) if len(better) else None,
        },
        "per_respondent": {"k": wins, "n": wins + losses, "ties": ties},
    }
    if wins + losses:
        bt = stats.binomtest(wins, wins + losses, 0.5)
        ci = bt.proportion_ci(confidence_level=ci_level, method="exact")
        pref["per_respondent"].update(
            share=wins / (wins + losses),
            p_value=float(bt.pvalue),
            ci_low=float(ci.low),
            ci_high=float(ci.high),
            ci_level=ci_level,
            test="exact two-sided binomial test against 1/2; Clopper-Pearson interval",
        )
    out["preference"] = pref

    for q in RATING_QUESTIONS:
        rows = answers[answers["question"] == q]
        dist, props, means = {}, {}, {}
        for m in (proposed, comparative):
            r = rows.loc[rows["method"] == m, "rating"].astype(int)
            counts = [int((r == v).sum()) for v in range(1, SCALE_POINTS + 1)]
            dist[m] = counts
            props[m] = [c / len(r) for c in counts] if len(r) else None
            means[m] = float(r.mean()) if len(r) else None
        per = rows.pivot_table(
            index="respondent_id", columns="method", values="rating", aggfunc="mean"
        )
        a, b = per[proposed].to_numpy(float), per[comparative].to_numpy(float)
        out[q] = {
            "scale": list(range(1, SCALE_POINTS + 1)),
            "counts": dist,
            "proportions": props,
            "mean": means,
            "paired_test": _wilcoxon_paired(a, b),
        }
    return out
