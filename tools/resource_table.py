#!/usr/bin/env python3
"""Per-rule job count, wall time (summed and longest), CPU time and peak memory from
Snakemake's `benchmark:` files.

CPU-seconds below wall-seconds on a job that computes all the time (training, fitting) mean the
job waited for a CPU: other jobs, or a host that gives this VM less than its cores.

Usage: tools/resource_table.py results/synthetic/benchmarks  -> a Markdown table on stdout,
the figures behind the rules' declared `mem_mb` and `runtime` (declared = measured + headroom).
"""

import sys
from pathlib import Path

import pandas as pd


def main(folder: str) -> None:
    rows = []
    for path in sorted(Path(folder).rglob("*.tsv")):
        rule = path.parent.name if path.parent != Path(folder) else path.stem
        table = pd.read_csv(path, sep="\t")
        rows.append(
            {
                "rule": rule,
                "s": table["s"].max(),
                "cpu_s": table["cpu_time"].max(),
                "max_rss": table["max_rss"].max(),
            }
        )
    data = (
        pd.DataFrame(rows)
        .groupby("rule")
        .agg(
            jobs=("s", "size"),
            sum_s=("s", "sum"),
            max_s=("s", "max"),
            cpu_s=("cpu_s", "sum"),
            max_rss_mb=("max_rss", "max"),
        )
        .sort_values("sum_s", ascending=False)
    )
    print(
        "| rule | jobs | wall-seconds summed | longest job (s) | CPU-seconds summed "
        "| peak memory (MB) |"
    )
    print("|---|---|---|---|---|---|")
    for rule, r in data.iterrows():
        print(
            f"| {rule} | {int(r.jobs)} | {r.sum_s:.0f} | {r.max_s:.0f} | {r.cpu_s:.0f} "
            f"| {r.max_rss_mb:.0f} |"
        )
    print(f"| all | {int(data.jobs.sum())} | {data.sum_s.sum():.0f} | | {data.cpu_s.sum():.0f} | |")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "results/synthetic/benchmarks")
