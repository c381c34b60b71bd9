"""Two whole runs side by side: one markdown table of the paper's figures and their difference.

For the run on automatic landmarks against the run on the true annotations (issue 25 item 1)::

    .venv/bin/python tools/compare_runs.py RUN_A RUN_B [--labels A B] > comparison.md

``RUN_A`` and ``RUN_B`` are results folders (``results/synthetic`` of two clones, say). Read
from each, as the workflow writes them:

- ``aam/variance.tsv``: the variance the 8 shape and 8 appearance components keep;
- ``aam/accuracy.tsv``: the fitted codes against the true-landmark codes (correlation over
  time) and the fitted landmarks against the truth (median and p95, % of the inter-ocular
  distance); frames failed;
- ``evaluate/table1.csv``: Table 1, each row's ``corr_time`` and ``corr_frame`` (mean over
  seeds), the ceiling row (AAM fit against the true-landmark codes) among them.

Each figure is given as ``A``, ``B`` and ``B - A``; a figure only one run has is shown with a
dash for the other. Each run's codes live in its own AAM's space, so Table 1 compares how well
each run's networks predict its own codes, not the same numbers.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

VARIANCE = "aam/variance.tsv"
ACCURACY = "aam/accuracy.tsv"
TABLE1 = "evaluate/table1.csv"

#: rows of aam/accuracy.tsv shown, with their labels and a scale (fractions shown in %)
ACCURACY_ROWS = {
    "correlation over time, fitted vs true-landmark codes (mean)": (
        "fitted vs true-landmark codes, corr_time",
        1.0,
    ),
    "landmark error median (fraction of inter-ocular distance)": (
        "fitted landmarks vs truth, median (% IOD)",
        100.0,
    ),
    "landmark error p95 (fraction of inter-ocular distance)": (
        "fitted landmarks vs truth, p95 (% IOD)",
        100.0,
    ),
    "frames failed": ("frames the fitter lost", 1.0),
}


class RunError(Exception):
    """A results folder lacks a file or holds one that cannot be read."""


def _rows(path: Path, delimiter: str) -> list[dict[str, str]]:
    if not path.is_file():
        raise RunError(f"{path}: not found (is this a finished run's results folder?)")
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f, delimiter=delimiter))
    if not rows:
        raise RunError(f"{path}: no rows")
    return rows


def _number(text: str | None, where: Path) -> float:
    try:
        return float(text) if text not in (None, "") else math.nan
    except ValueError:
        raise RunError(f"{where}: {text!r} is not a number") from None


def read_run(folder: str | Path) -> dict[str, float]:
    """The compared figures of one results folder, ``{label: value}`` in display order."""
    folder = Path(folder)
    if not folder.is_dir():
        raise RunError(f"{folder}: no such results folder")
    figures: dict[str, float] = {}
    path = folder / VARIANCE
    for row in _rows(path, "\t"):
        try:
            label = f"variance kept, {row['part']} ({row['components']} components)"
            figures[label] = _number(row["variance_kept"], path)
        except KeyError as exc:
            raise RunError(f"{path}: no column {exc}") from None
    path = folder / ACCURACY
    found = {}
    for row in _rows(path, "\t"):
        if "metric" not in row or "value" not in row:
            raise RunError(f"{path}: expected the columns metric and value")
        found[row["metric"]] = row["value"]
    for metric, (label, scale) in ACCURACY_ROWS.items():
        if metric in found:
            figures[label] = scale * _number(found[metric], path)
    path = folder / TABLE1
    for row in _rows(path, ","):
        try:
            name = f"Table 1: {row['method']}, {row['arch']}"
            for reading in ("corr_time", "corr_frame"):
                figures[f"{name}, {reading}"] = _number(row[reading], path)
        except KeyError as exc:
            raise RunError(f"{path}: no column {exc}") from None
    return figures


def _cell(value: float | None, signed: bool = False) -> str:
    if value is None or math.isnan(value):
        return "-"
    return f"{value:+.3f}" if signed else f"{value:.3f}"


def comparison_table(a: dict[str, float], b: dict[str, float], labels=("A", "B")) -> str:
    """The markdown table of two runs' figures (:func:`read_run`): ``A``, ``B``, ``B - A``.

    Rows in ``a``'s order, then those only ``b`` has."""
    names = list(a) + [k for k in b if k not in a]
    lines = [
        f"| figure | {labels[0]} | {labels[1]} | {labels[1]} - {labels[0]} |",
        "|---|---|---|---|",
    ]
    for name in names:
        va, vb = a.get(name), b.get(name)
        diff = vb - va if va is not None and vb is not None else None
        lines.append(f"| {name} | {_cell(va)} | {_cell(vb)} | {_cell(diff, signed=True)} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("run_a", metavar="RUN_A", help="results folder of the first run")
    p.add_argument("run_b", metavar="RUN_B", help="results folder of the second run")
    p.add_argument("--labels", nargs=2, metavar=("A", "B"), help="column names (default A B)")
    args = p.parse_args(argv)
    labels = tuple(args.labels) if args.labels else ("A", "B")
    try:
        a, b = read_run(args.run_a), read_run(args.run_b)
    except RunError as exc:
        print(f"compare_runs: error: {exc}", file=sys.stderr)
        return 2
    sys.stdout.write(comparison_table(a, b, labels))
    return 0


if __name__ == "__main__":
    sys.exit(main())
