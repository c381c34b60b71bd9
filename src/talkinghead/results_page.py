"""The results page, ``docs/results.md``, written from the committed reference run.

The page's numbers are read from ``reference/synthetic.json`` (its ``table1``: each network's
``corr_frame``, ``corr_time`` and RMSE per training seed, the mean over the test clips) and
aggregated by :mod:`talkinghead.evaluation` as Table 1 aggregates them: mean and SD over seeds
(:func:`~talkinghead.evaluation.table1`) and the mean paired differences of the paper's
findings (:func:`~talkinghead.evaluation.comparisons`,
:func:`~talkinghead.evaluation.paired_table`). The reference keeps no per-clip scores, so the
bootstrap intervals (over clips and seeds) and the verdicts that rest on them cannot be
recomputed from it: they stay hand-written in the template, beside the prose and the results
the reference does not hold (the oracle budget, the sweep, the driver account...).

The template (``docs/results.md.in``) is markdown with placeholders:

- ``{{corpus}}``, ``{{numerics}}``: the reference's corpus name and numeric-path record;
- ``{{table1}}``: Table 1 as the paper lays it out (headline reading, ours beside the paper's);
- ``{{rows}}``: every row under both readings and RMSE;
- ``{{differences}}``: the mean paired difference of every comparison, both readings;
- ``{{cell:INPUT LAYOUT:SCORE}}``: one row's ``mean ± SD`` (``{{mean:...}}``: the mean only);
- ``{{diff:INPUT LAYOUT - INPUT LAYOUT:SCORE}}``: one mean paired difference, signed.

Because the hand-written parts describe the run that made the reference, the template names the
digest of the reference's Table 1 it was written for (:data:`WRITTEN_FOR`); a reference with
another Table 1 is refused until the hand-written text has been checked against it.

``python -m talkinghead.results_page`` writes the page (``make docs``); ``--check`` only says
whether the committed page is current.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import re
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from talkinghead import evaluation as ev
from talkinghead.errors import InputError
from talkinghead.io import write_text_atomic
from talkinghead.networks import parse_network
from talkinghead.reference import read_reference

#: The digest (:func:`table1_digest`) of the reference Table 1 that the template's
#: hand-written text was checked against. Change it only after reading that text against a
#: new reference.
WRITTEN_FOR = "3f4de151d56f1556"

#: The one pseudo-clip that stands for a network's mean over the test clips.
ALL_CLIPS = "mean over test clips"

_PLACEHOLDER = re.compile(r"\{\{([a-z0-9_]+)(?::([^{}]*))?\}\}")


def table1_digest(reference: Mapping) -> str:
    """A short digest of the reference's ``table1`` entries (sorted by network)."""
    rows = sorted(reference.get("table1", []), key=lambda r: str(r.get("network")))
    text = json.dumps(rows, sort_keys=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def seed_scores(reference: Mapping) -> pd.DataFrame:
    """The reference's Table 1 entries as per-clip-shaped rows (``input, arch, seed, clip`` and
    :data:`talkinghead.evaluation.SCORES`), one pseudo-clip :data:`ALL_CLIPS` per network and
    seed, so that :mod:`talkinghead.evaluation`'s aggregation applies unchanged."""
    rows = []
    for entry in reference.get("table1", []):
        try:
            inp, arch, seed = parse_network(str(entry["network"]))
            scores = {s: float(entry[s]) for s in ev.SCORES}
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(f"reference table1 entry {entry!r}: {exc}") from exc
        rows.append({"input": inp, "arch": arch, "seed": seed, "clip": ALL_CLIPS, **scores})
    if not rows:
        raise InputError("the reference holds no table1 entries")
    return pd.DataFrame(rows)


def seed_table1(scores: pd.DataFrame) -> pd.DataFrame:
    """Table 1's rows (:func:`talkinghead.evaluation.table1`) over the seeds of ``scores``.
    Its interval columns are over seeds only here (one pseudo-clip) and are not shown."""
    return ev.table1(scores, n_boot=1)


def mean_differences(scores: pd.DataFrame) -> pd.DataFrame:
    """``finding, reading, a, b, difference``: the mean paired difference of every comparison
    Table 1 reports (:func:`talkinghead.evaluation.comparisons`), paired over seeds."""
    rows = []
    for finding, a, b in ev.comparisons(scores):
        for score in ev.READINGS:
            diff = ev.paired_table(scores, a, b, score).to_numpy()
            rows.append(
                {
                    "finding": finding,
                    "reading": score,
                    "a": " ".join(a),
                    "b": " ".join(b),
                    "difference": float(diff.mean()),
                }
            )
    return pd.DataFrame(rows, columns=["finding", "reading", "a", "b", "difference"])


def _row(table: pd.DataFrame, key: str) -> Mapping:
    inp, _, arch = key.strip().partition(" ")
    rows = table[(table["input"] == inp) & (table["arch"] == arch)]
    if rows.empty:
        raise InputError(f"results template: no Table 1 row {key!r} in the reference")
    return rows.iloc[0].to_dict()


def _cell(row: Mapping, score: str) -> str:
    sd = row[f"{score}_seed_sd"]
    return f"{row[score]:.3f}" + (f" ± {sd:.3f}" if np.isfinite(sd) else "")


def _score(arg: str) -> tuple[str, str]:
    key, sep, score = arg.rpartition(":")
    if not sep or score not in ev.SCORES:
        raise InputError(f"results template: {arg!r}: expected ROW:SCORE, SCORE one of {ev.SCORES}")
    return key, score


def table1_markdown(table: pd.DataFrame, headline: str = "corr_time") -> str:
    """The paper's layout of Table 1: per layout, the headline reading of the acoustic and the
    phoneme-based networks (mean ± SD over seeds) beside the paper's values (SAVEE DC)."""
    lines = [
        f"| network | proposed (ours, `{headline}`) | proposed (paper, DC) "
        f"| phoneme-based (ours, `{headline}`) | phoneme-based (paper, DC) |",
        "|---|---|---|---|---|",
    ]
    for arch in ev.PAPER_LAYOUTS:
        cells = []
        for inp in ("acoustic", "phonetic"):
            rows = table[(table["input"] == inp) & (table["arch"] == arch)]
            ours = _cell(rows.iloc[0].to_dict(), headline) if len(rows) else "-"
            cells += [ours, f"{ev.PAPER_TABLE1[inp][arch]:.5f}"]
        lines.append(f"| {arch} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def rows_markdown(table: pd.DataFrame) -> str:
    """Every row of Table 1 under both readings and RMSE (mean ± SD over seeds)."""
    lines = [
        "| method | layout | seeds | `corr_frame` | `corr_time` | RMSE |",
        "|---|---|---|---|---|---|",
    ]
    for r in table.to_dict("records"):
        lines.append(
            f"| {r['method']} | {r['arch']} | {r['n_seeds']} | {_cell(r, 'corr_frame')} "
            f"| {_cell(r, 'corr_time')} | {_cell(r, 'rmse')} |"
        )
    return "\n".join(lines)


def differences_markdown(diffs: pd.DataFrame) -> str:
    """The mean paired differences (:func:`mean_differences`) as a table."""
    lines = ["| finding | reading | a - b | mean difference |", "|---|---|---|---|"]
    for d in diffs.itertuples():
        lines.append(f"| {d.finding} | `{d.reading}` | {d.a} - {d.b} | {d.difference:+.3f} |")
    return "\n".join(lines)


def numerics_text(reference: Mapping) -> str:
    """The reference's numeric-path record in words (torch, numpy, machine, pin)."""
    n = reference.get("numerics") or {}
    if not n:
        return "not recorded"
    return (
        f"torch {n.get('torch', '?')}, numpy {n.get('numpy', '?')}, {n.get('machine', '?')}, "
        f"numeric pin `{n.get('pin', '?')}`"
    )


def render(template: str, reference: Mapping, written_for: str | None = WRITTEN_FOR) -> str:
    """The page: ``template`` with its placeholders filled from ``reference``. Raises
    :class:`InputError` when the reference's Table 1 is not the one the template was written
    for (``written_for``; None skips the check) or a placeholder is unknown."""
    digest = table1_digest(reference)
    if written_for is not None and digest != written_for:
        raise InputError(
            f"reference Table 1 digest {digest} is not the {written_for} that the hand-written "
            "text of docs/results.md.in describes: check that text and the README's 'Results in "
            "short' against the new reference, then set talkinghead.results_page.WRITTEN_FOR"
        )
    scores = seed_scores(reference)
    table = seed_table1(scores)
    diffs = mean_differences(scores)
    fixed = {
        "corpus": lambda: str(reference.get("corpus", "?")),
        "numerics": lambda: numerics_text(reference),
        "table1": lambda: table1_markdown(table),
        "rows": lambda: rows_markdown(table),
        "differences": lambda: differences_markdown(diffs),
    }

    def fill(match: re.Match) -> str:
        name, arg = match.group(1), match.group(2)
        if name in fixed and arg is None:
            return fixed[name]()
        if name in ("cell", "mean") and arg is not None:
            key, score = _score(arg)
            row = _row(table, key)
            return _cell(row, score) if name == "cell" else f"{row[score]:.3f}"
        if name == "diff" and arg is not None:
            pair, score = _score(arg)
            a, sep, b = pair.partition(" - ")
            chosen = diffs[(diffs["a"] == a) & (diffs["b"] == b) & (diffs["reading"] == score)]
            if not sep or chosen.empty:
                raise InputError(f"results template: no difference {pair!r} under {score}")
            return f"{chosen['difference'].iloc[0]:+.3f}"
        raise InputError(f"results template: unknown placeholder {match.group(0)!r}")

    return _PLACEHOLDER.sub(fill, template)


def build(
    reference: str | os.PathLike, template: str | os.PathLike, written_for: str | None = WRITTEN_FOR
) -> str:
    """The page from the files ``reference`` (a reference run) and ``template``."""
    data = read_reference(reference)
    if data is None:
        raise InputError(f"{reference}: no such reference file")
    path = Path(template)
    if not path.is_file():
        raise InputError(f"{template}: no such template")
    return render(path.read_text(encoding="utf-8"), data, written_for)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m talkinghead.results_page [--check]`` from the repository root."""
    parser = argparse.ArgumentParser(prog="python -m talkinghead.results_page", description=__doc__)
    parser.add_argument("--reference", default="reference/synthetic.json")
    parser.add_argument("--template", default="docs/results.md.in")
    parser.add_argument("--output", default="docs/results.md")
    parser.add_argument("--check", action="store_true", help="only say whether OUTPUT is current")
    args = parser.parse_args(argv)
    try:
        page = build(args.reference, args.template)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    out = Path(args.output)
    if args.check:
        current = out.is_file() and out.read_text(encoding="utf-8") == page
        print(f"{out}: {'current' if current else 'stale: run make docs'}")
        return 0 if current else 1
    write_text_atomic(out, page)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
