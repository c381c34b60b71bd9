"""A workflow run killed with SIGKILL mid-rule resumes with `snakemake --unlock` and the same
command (README, "Resuming after a kill"), on the tiny config up to the corpus summary."""

import os
import signal
import subprocess
import time

import pandas as pd
import pytest

from .conftest import REPO, SNAKEMAKE

TARGET = "results/tiny/corpus_summary.tsv"


@pytest.mark.slow
def test_kill_then_unlock_and_rerun_completes(tmp_path):
    cmd = [SNAKEMAKE, "--cores", "1", "--snakefile", str(REPO / "Snakefile")]
    cmd += ["--directory", str(tmp_path)]
    conf = ["--configfile", str(REPO / "config" / "tiny.yaml")]  # (last: it takes a list)
    proc = subprocess.Popen(
        [*cmd, TARGET, *conf], cwd=tmp_path, start_new_session=True, stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )  # fmt: skip
    log = tmp_path / "results" / "tiny" / "logs" / "generate_clips" / "g01.log"
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None:
        if log.is_file() and log.read_text().count("'clip': ") >= 1:  # the second clip under way
            break
        time.sleep(0.1)
    assert proc.poll() is None, "the run ended before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)  # the whole process group: snakemake and its jobs
    proc.wait()
    rerun = subprocess.run([*cmd, TARGET, *conf], cwd=tmp_path, capture_output=True, text=True)
    if rerun.returncode != 0:  # a killed run leaves its lock: unlock, then the same command
        assert "--unlock" in rerun.stderr + rerun.stdout, rerun.stderr[-3000:]
        unlock = subprocess.run(
            [*cmd, "--unlock", *conf], cwd=tmp_path, capture_output=True, text=True
        )
        assert unlock.returncode == 0, unlock.stderr[-3000:]
        rerun = subprocess.run([*cmd, TARGET, *conf], cwd=tmp_path, capture_output=True, text=True)
    assert rerun.returncode == 0, rerun.stderr[-3000:]
    summary = pd.read_csv(tmp_path / TARGET, sep="\t").set_index("emotion")
    assert summary.loc["total", "clips"] == 9
    leftovers = [p for p in (tmp_path / "results").rglob("*") if ".tmp" in p.name]
    assert not leftovers, leftovers
