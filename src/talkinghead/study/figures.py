"""Figs. 6-8 of the paper from :func:`~talkinghead.study.statistics.analyse`'s results.

:func:`plot_fig6` draws the emotion confusion of the silent item (i), one panel per method;
:func:`plot_fig7` and :func:`plot_fig8` the five-point ratings of compatibility (iii) and
naturalness (iv) (:func:`plot_rating_distribution`). Without answers each draws a placeholder
that says why. Figures are matplotlib ``Figure`` objects (no pyplot, no backend switch), saved
all or nothing as PNG (no software stamp: the same bytes on a rerun) or PDF.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from talkinghead.errors import InputError
from talkinghead.io import atomic_output
from talkinghead.savee import EMOTIONS
from talkinghead.study.design import PART_OF_QUESTION, RATING_QUESTIONS, SCALE_ANCHORS, SCALE_POINTS


def _figure(width: float, height: float):
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), dpi=110, layout="constrained")


def _save(fig, path: str | os.PathLike) -> Path:
    path = Path(path)
    with atomic_output(path) as tmp:  # same extension: savefig picks the format from it
        fig.savefig(tmp, metadata={"Software": None} if path.suffix == ".png" else None)
    return path


def _placeholder(path, title: str, status: str) -> Path:
    fig = _figure(6, 3)
    ax = fig.add_subplot()
    ax.axis("off")
    ax.set_title(title)
    ax.text(0.5, 0.5, f"No questionnaire results: {status}", ha="center", va="center")
    return _save(fig, path)


def plot_fig6(results: Mapping, path: str | os.PathLike, labels: Mapping | None = None) -> Path:
    """Fig. 6: emotion confusion matrices of item (i), one panel per method (PNG/PDF)."""
    title = "Emotion estimation from silent talking heads (item i)"
    sec = results.get("emotion")
    if not sec:
        return _placeholder(path, title, results.get("status", "no answers"))
    labels = labels or {}
    methods = sec["methods"]
    fig = _figure(3.6 * len(methods), 3.9)
    axes = fig.subplots(1, len(methods), squeeze=False)[0]
    names = [EMOTIONS[c] for c in sec["labels"]]
    for ax, m in zip(axes, methods, strict=True):
        cm = np.asarray(sec["confusion"][m], dtype=float)
        rows = cm.sum(axis=1, keepdims=True)
        share = np.divide(cm, rows, out=np.zeros_like(cm), where=rows > 0)
        ax.imshow(share, vmin=0, vmax=1, cmap="Blues")
        for i in range(cm.shape[0]):
            for j in range(cm.shape[1]):
                if cm[i, j]:
                    colour = "white" if share[i, j] > 0.6 else "black"
                    ax.text(j, i, int(cm[i, j]), ha="center", va="center", fontsize=7, c=colour)
        ax.set_xticks(range(len(names)), names, rotation=60, ha="right", fontsize=7)
        ax.set_yticks(range(len(names)), names, fontsize=7)
        ax.set_xlabel("answered")
        ax.set_ylabel("true emotion")
        acc = sec["accuracy"][m]
        acc_text = "n/a" if acc is None else f"{100 * acc:.0f} %"
        ax.set_title(f"{labels.get(m, m)}: accuracy {acc_text} (n={sec['n'][m]})", fontsize=9)
    fig.suptitle(f"{title}, {results['n_respondents']} respondents", fontsize=10)
    return _save(fig, path)


def plot_rating_distribution(
    results: Mapping, question: str, path: str | os.PathLike, labels: Mapping | None = None
) -> Path:
    """Stacked bars of the five-point ratings per method (Fig. 7: compatibility, 8: naturalness)."""
    if question not in RATING_QUESTIONS:
        raise InputError(f"plot_rating_distribution: question {question!r} is not a rating")
    part = PART_OF_QUESTION[question]
    title = f"Degree of {question} (item {part}, five-point scale)"
    sec = results.get(question)
    if not sec:
        return _placeholder(path, title, results.get("status", "no answers"))
    labels = labels or {}
    methods = [results["methods"]["proposed"], results["methods"]["comparative"]]
    fig = _figure(7, 2.8)
    ax = fig.add_subplot()
    colours = ["#b2182b", "#ef8a62", "#d9d9d9", "#67a9cf", "#2166ac"]
    for row, m in enumerate(methods):
        props = sec["proportions"][m] or [0.0] * SCALE_POINTS
        left = 0.0
        for v, (p, c) in enumerate(zip(props, sec["counts"][m], strict=True), start=1):
            ax.barh(row, p, left=left, color=colours[v - 1], label=str(v) if row == 0 else None)
            if c:
                ax.text(left + p / 2, row, str(c), ha="center", va="center", fontsize=8)
            left += p
    ax.set_yticks(
        range(len(methods)),
        [f"{labels.get(m, m)}\nmean {sec['mean'][m]:.2f}" for m in methods],
    )
    ax.invert_yaxis()
    ax.set_xlim(0, 1)
    ax.set_xlabel("share of ratings")
    test = sec["paired_test"]
    p_text = "n/a" if test["p_value"] is None else f"{test['p_value']:.3g}"
    anchors = SCALE_ANCHORS[question]
    ax.legend(
        title=f"1 = {anchors[0]}, 5 = {anchors[1]}",
        ncols=5,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.35),
        fontsize=8,
        title_fontsize=8,
    )
    ax.set_title(
        f"{title}; {results['n_respondents']} respondents, Wilcoxon p = {p_text}", fontsize=9
    )
    return _save(fig, path)


def plot_fig7(results: Mapping, path: str | os.PathLike, labels: Mapping | None = None) -> Path:
    """Fig. 7: compatibility of video and voice (item iii)."""
    return plot_rating_distribution(results, "compatibility", path, labels)


def plot_fig8(results: Mapping, path: str | os.PathLike, labels: Mapping | None = None) -> Path:
    """Fig. 8: naturalness (item iv)."""
    return plot_rating_distribution(results, "naturalness", path, labels)
