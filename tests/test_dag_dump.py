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


def test_a_change_to_the_causal_network_reaches_only_the_causal_jobs(tmp_path):
    """``params.train`` of the training rules leaves out ``train.causal`` (TRAIN_RECIPE): a new
    input delay changes the causal networks' jobs and nothing else that trains (so an existing
    run retrains the causal networks alone)."""
    (tmp_path / "delay.yaml").write_text("train:\n  causal:\n    input_delay: 3\n")
    dumps = []
    for extra in ([], [str(tmp_path / "delay.yaml")]):
        cmd = [sys.executable, str(REPO / "tools" / "dag_dump.py"), str(REPO / "config/tiny.yaml")]
        run = subprocess.run(cmd + extra, capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, run.stderr[-2000:]
        dumps.append([json.loads(line) for line in run.stdout.splitlines()])
    before, after = dumps
    assert len(before) == len(after)
    changed = [(a["rule"], a["wildcards"]) for a, b in zip(before, after, strict=True) if a != b]
    training = {"select_lr", "train_network"}
    assert [c for c in changed if c[0] in training] == [
        ("train_network", b["wildcards"])
        for b in after
        if b["rule"] == "train_network" and b["params"]["input_delay"] == 3
    ]
    assert any(c[0] == "train_network" for c in changed)  # the causal networks did change
    assert all("causal" not in r["params"]["train"] for r in after if r["rule"] in training)
