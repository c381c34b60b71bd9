"""tools/dag_dump.py: the DAG of a config as one JSON line a job."""

import json
import subprocess
import sys

from .conftest import REPO


def test_dump_lists_every_job_with_its_inputs_and_params():
    cmd = [sys.executable, str(REPO / "tools" / "dag_dump.py"), str(REPO / "config" / "tiny.yaml")]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    rows = [json.loads(line) for line in run.stdout.splitlines()]
    assert rows == sorted(rows, key=lambda r: (r["rule"], r["output"]))  # an order to diff
    rules = {row["rule"] for row in rows}
    assert {"all", "build_aam", "train_network", "evaluate"} <= rules
    train = [r for r in rows if r["rule"] == "train_network"]
    assert all("results/tiny/aam/model.npz" in r["input"] for r in train)
    assert {r["wildcards"]["inp"] for r in train} >= {"acoustic", "phonetic"}
    assert all("train" in r["params"] and "split" in r["params"] for r in train)
