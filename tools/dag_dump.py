"""Every job of the workflow's DAG as one JSON line: rule, wildcards, inputs, outputs, params.

For refactors that must leave the DAG job for job the same: dump before and after, then diff.

    .venv/bin/python tools/dag_dump.py [--target T ...] [CONFIGFILE ...] > dag.jsonl

The whole DAG is dumped (as with ``--forceall``) for the default target ``all`` or the given
targets, with the config files merged over ``config/config.yaml`` as ``--configfile`` would.
It reads Snakemake's DAG through its Python API (Snakemake 9); nothing is run or written.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def plain(value):
    """``value`` as JSON can hold it (anything else by its repr)."""
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    try:
        json.dumps(value)
        return value
    except TypeError:
        return repr(value)


def dag_jobs(configfiles: list[Path], targets: list[str]) -> list[dict]:
    """One record per job, sorted by rule and outputs."""
    from snakemake.api import (
        ConfigSettings,
        DAGSettings,
        OutputSettings,
        ResourceSettings,
        SnakemakeApi,
    )

    os.chdir(ROOT)
    with SnakemakeApi(OutputSettings(quiet={"all"})) as api:
        workflow_api = api.workflow(
            resource_settings=ResourceSettings(cores=2),
            config_settings=ConfigSettings(configfiles=configfiles),
            snakefile=ROOT / "Snakefile",
            workdir=ROOT,
        )
        workflow_api.dag(dag_settings=DAGSettings(forceall=True, targets=set(targets)))
        workflow = workflow_api._workflow  # the DAG itself is not public API
        workflow._prepare_dag(forceall=True, ignore_incomplete=True, lock_warn_only=True)
        workflow._build_dag()
        rows = [
            {
                "rule": job.rule.name,
                "wildcards": dict(job.wildcards_dict),
                "input": sorted(map(str, job.input)),
                "output": sorted(map(str, job.output)),
                "params": {name: plain(value) for name, value in job.params.items()},
            }
            for job in workflow.dag.jobs
        ]
    return sorted(rows, key=lambda r: (r["rule"], r["output"]))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("configfiles", nargs="*", type=Path, help="merged over config/config.yaml")
    parser.add_argument("--target", action="append", default=[], help="a target (default: all)")
    args = parser.parse_args(argv)
    configs = [p.resolve() for p in args.configfiles]
    for row in dag_jobs(configs, args.target):
        sys.stdout.write(json.dumps(row, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
