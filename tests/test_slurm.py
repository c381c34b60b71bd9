"""Snakemake on a real single-node SLURM, through profiles/slurm and the SLURM executor plugin.

The cluster (munged, slurmctld, slurmd) is started by tests/slurm/harness.py into a temporary
directory and stopped at the end of the module. The tests skip only when this machine cannot
install or start SLURM.
"""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
import textwrap
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import yaml

pytestmark = pytest.mark.slurm

REPO = Path(__file__).resolve().parents[1]
PROFILE = REPO / "profiles" / "slurm"
SNAKEFILE = REPO / "Snakefile"
TINY_CONFIG = REPO / "config" / "tiny.yaml"


def _load_harness():
    spec = importlib.util.spec_from_file_location(
        "slurm_harness", Path(__file__).parent / "slurm" / "harness.py"
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


harness = _load_harness()


@pytest.fixture(scope="module")
def slurm(tmp_path_factory):
    """A running private SLURM cluster (harness.SlurmCluster); stopped whatever happens."""
    if importlib.util.find_spec("snakemake_executor_plugin_slurm") is None:
        pytest.fail("snakemake-executor-plugin-slurm is not installed in this Python")
    root = tmp_path_factory.mktemp("slurm")
    try:
        cluster = harness.start(root)
    except harness.SlurmUnavailable as err:
        pytest.skip(f"cannot install or start SLURM on this machine: {err}")
    try:
        yield cluster
    finally:
        harness.stop(root)


def run_snakemake(
    workdir: Path, args: list[str], env: dict[str, str], timeout: float
) -> subprocess.CompletedProcess:
    """Run Snakemake (this Python's) in ``workdir``; stdout holds stdout and stderr merged."""
    return subprocess.run(
        [sys.executable, "-m", "snakemake", *args],
        cwd=workdir,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        timeout=timeout,
        check=False,
    )


def slurm_run(cluster, workdir: Path, args: list[str], timeout: float, **extra_env):
    """Run Snakemake through the SLURM workflow profile, one node's cores per job at most."""
    env = dict(cluster.env, **extra_env)
    for name in ("TALKINGHEAD_SLURM_ACCOUNT", "TALKINGHEAD_SLURM_GPUS"):
        env.pop(name, None)
    profile_args = ["--workflow-profile", str(PROFILE), "--cores", str(cluster.cpus)]
    # this private cluster answers at once: poll it every second, not every 5-10 s as on a
    # shared one (each level of the DAG waited that long)
    polling = [
        "--slurm-init-seconds-before-status-checks",
        "1",
        "--seconds-between-status-checks",
        "1",
    ]
    return run_snakemake(workdir, [*profile_args, *polling, *args], env, timeout)


def squeue_jobs(cluster) -> dict[str, dict[str, str]]:
    """Every job slurmctld still knows (finished ones stay MinJobAge = 3600 s): id -> fields."""
    out = cluster.run("squeue", "-h", "-t", "all", "-o", "%i|%T|%P|%C|%m|%j")
    jobs = {}
    for line in out.splitlines():
        job_id, state, partition, cpus, memory, name = line.split("|")
        jobs[job_id] = {
            "state": state,
            "partition": partition,
            "cpus": cpus,
            "memory": memory,
            "name": name,
        }
    return jobs


def submitted_job_ids(log: str) -> list[str]:
    return re.findall(r"has been submitted with SLURM jobid (\d+)", log)


def slurm_logs(workdir: Path) -> dict[str, str]:
    """The plugin's per-job logs (.snakemake/slurm_logs/.../<SLURM job id>.log): id -> text."""
    paths = (workdir / ".snakemake" / "slurm_logs").rglob("*.log")
    return {path.stem: path.read_text(errors="replace") for path in paths}


def check_every_job_ran_on_slurm(cluster, workdir: Path, log: str) -> dict[str, dict]:
    """Assert that every non-local job Snakemake finished ran inside a completed SLURM job.

    Snakemake's own log names the SLURM job ids it submitted; the plugin's log of each such job
    holds one ``localrule <rule>:`` block per rule instance run inside it (grouped jobs
    included). Returns the squeue records of the submitted jobs.
    """
    submitted = submitted_job_ids(log)
    assert submitted, f"no SLURM submission in the Snakemake log:\n{log[-3000:]}"
    assert len(set(submitted)) == len(submitted)
    known = squeue_jobs(cluster)
    records = {job_id: known[job_id] for job_id in submitted}
    logs = slurm_logs(workdir)
    assert set(logs) == set(submitted), "one plugin log per submitted SLURM job"
    completed = [job_id for job_id, rec in records.items() if rec["state"] == "COMPLETED"]
    finished = Counter(re.findall(r"^Finished jobid: \d+ \(Rule: (\S+)\)$", log, re.M))
    local = Counter(re.findall(r"^localrule (\S+):$", log, re.M))
    ran_in_slurm = Counter(
        rule
        for job_id in completed
        for rule in re.findall(r"^localrule (\S+):$", logs[job_id], re.M)
    )
    assert finished - local == ran_in_slurm, (finished, local, ran_in_slurm)
    assert sum(ran_in_slurm.values()) > 0
    return records


# ---------------------------------------------------------------------------------------------
# a toy workflow, generated here so that this file tests the harness and profile on its own


def grouped_rule_name() -> str:
    """The first rule the profile batches into groups (the toy's per-sample rule is named so)."""
    groups = yaml.safe_load((PROFILE / "config.yaml").read_text()).get("groups") or {}
    assert groups, "profiles/slurm/config.yaml groups no rule"
    return next(iter(groups))


TOY_SAMPLES = ("a", "b", "c")
FAIL_MESSAGE = "toy failure: deliberate exit 3"


def write_toy_workflow(workdir: Path, per_sample_rule: str) -> None:
    workdir.mkdir(parents=True)
    (workdir / "Snakefile").write_text(
        textwrap.dedent(
            f"""
            SAMPLES = {list(TOY_SAMPLES)!r}
            JOB = "job=${{SLURM_JOB_ID:-none}} partition=${{SLURM_JOB_PARTITION:-none}}"

            localrules: all

            rule all:
                input: "out/summary.txt"

            rule {per_sample_rule}:
                output: "out/{{s}}.txt"
                log: "logs/{per_sample_rule}_{{s}}.log"
                shell: "echo {{wildcards.s}} | sha256sum > {{output}}; echo {{JOB}} > {{log}}"

            rule summary:
                input: expand("out/{{s}}.txt", s=SAMPLES)
                output: "out/summary.txt"
                log: "logs/summary.log"
                threads: 2
                resources: mem_mb=300, runtime=3
                shell: "sort {{input}} | sha256sum > {{output}}; echo {{JOB}} > {{log}}"

            rule fail:
                output: "out/never.txt"
                log: "logs/fail.log"
                shell: "echo '{FAIL_MESSAGE}' >&2; echo {{JOB}} > {{log}}; exit 3"
            """
        )
    )


def job_field(log_file: Path, key: str) -> str:
    return dict(item.split("=", 1) for item in log_file.read_text().split())[key]


@pytest.fixture(scope="module")
def toy_runs(slurm, tmp_path_factory):
    """The toy run once through SLURM (with a failing target, --keep-going) and once locally."""
    rule = grouped_rule_name()
    base = tmp_path_factory.mktemp("toy")
    on_slurm, local = base / "slurm", base / "local"
    write_toy_workflow(on_slurm, rule)
    write_toy_workflow(local, rule)
    slurm_proc = slurm_run(
        slurm,
        on_slurm,
        ["--keep-going", "all", "out/never.txt"],
        timeout=240,
        TALKINGHEAD_SLURM_PARTITION=slurm.other_partition,
    )
    local_proc = run_snakemake(local, ["--cores", "2", "all"], dict(slurm.env), timeout=120)
    assert local_proc.returncode == 0, local_proc.stdout[-3000:]
    return {"rule": rule, "slurm": on_slurm, "local": local, "proc": slurm_proc}


def test_toy_jobs_ran_as_slurm_jobs_with_profile_settings(slurm, toy_runs):
    workdir, log, rule = toy_runs["slurm"], toy_runs["proc"].stdout, toy_runs["rule"]
    records = check_every_job_ran_on_slurm(slurm, workdir, log)
    sample_logs = [workdir / "logs" / f"{rule}_{s}.log" for s in TOY_SAMPLES]
    group_ids = {job_field(path, "job") for path in sample_logs}
    summary_id = job_field(workdir / "logs" / "summary.log", "job")
    fail_id = job_field(workdir / "logs" / "fail.log", "job")
    # the per-sample jobs were batched into one SLURM job by the profile's groups
    assert len(group_ids) == 1, group_ids
    (group_id,) = group_ids
    assert sorted(records) == sorted({group_id, summary_id, fail_id})
    assert records[group_id]["state"] == records[summary_id]["state"] == "COMPLETED"
    # the group runs its jobs side by side, but no wider than one node (--cores)
    assert int(records[group_id]["cpus"]) == min(len(TOY_SAMPLES), slurm.cpus)
    # threads -> --cpus-per-task, mem_mb -> --mem
    assert records[summary_id]["cpus"] == "2"
    assert records[summary_id]["memory"] == "300M"
    # TALKINGHEAD_SLURM_PARTITION reached sbatch through the profile's default-resources
    assert {rec["partition"] for rec in records.values()} == {slurm.other_partition}
    assert job_field(workdir / "logs" / "summary.log", "partition") == slurm.other_partition


def test_toy_outputs_equal_local_run(toy_runs):
    on_slurm, local = toy_runs["slurm"] / "out", toy_runs["local"] / "out"
    names = sorted(path.name for path in local.iterdir())
    assert names == sorted(f"{s}.txt" for s in TOY_SAMPLES) + ["summary.txt"]
    assert sorted(path.name for path in on_slurm.iterdir()) == names
    for name in names:
        assert (on_slurm / name).read_bytes() == (local / name).read_bytes(), name


def test_toy_failing_rule_is_reported(slurm, toy_runs):
    proc, workdir = toy_runs["proc"], toy_runs["slurm"]
    assert proc.returncode != 0
    fail_id = job_field(workdir / "logs" / "fail.log", "job")
    assert "Error in rule fail:" in proc.stdout
    assert f"SLURM-job '{fail_id}' failed" in proc.stdout
    assert squeue_jobs(slurm)[fail_id]["state"] == "FAILED"
    assert FAIL_MESSAGE in slurm_logs(workdir)[fail_id]
    assert not (workdir / "out" / "never.txt").exists()


# ---------------------------------------------------------------------------------------------
# the real workflow, tiny configuration


SKIP_IN_COMPARISON = (".snakemake", "logs", "benchmarks")  # folders, at any depth
# The part of the tiny DAG run on SLURM: the whole generated corpus and its manifest, then one
# clip through paired frames and acoustic features (about 30 jobs in 6 submissions). Its outputs
# are compared with the local run of the whole tiny DAG that the end-to-end tests make.
REAL_TARGETS = (
    "results/tiny/manifest.tsv",
    "results/tiny/features/acoustic/a1.npy",
)


def output_files(workdir: Path) -> dict[str, Path]:
    files = {}
    for path in workdir.rglob("*"):
        rel = path.relative_to(workdir)
        skipped = set(rel.parts[:-1]) & set(SKIP_IN_COMPARISON)
        if path.is_file() and not skipped and path.suffix != ".log":
            files[rel.as_posix()] = path
    return files


def same_content(a: Path, b: Path) -> bool:
    if a.read_bytes() == b.read_bytes():
        return True
    if a.suffix in (".npz", ".npy"):  # float results may differ in the last bits across cores
        with np.load(a) as xa, np.load(b) as xb:
            if a.suffix == ".npy":
                return np.allclose(xa, xb, rtol=1e-5, atol=1e-6)
            return sorted(xa.files) == sorted(xb.files) and all(
                np.allclose(xa[k], xb[k], rtol=1e-5, atol=1e-6) for k in xa.files
            )
    return False


@pytest.mark.slow
def test_real_workflow_tiny_config_on_slurm_equals_local_run(slurm, tiny_run, tmp_path):
    if not SNAKEFILE.exists() or not TINY_CONFIG.exists():
        pytest.skip(f"needs {SNAKEFILE} and {TINY_CONFIG}")
    on_slurm = tmp_path / "slurm"
    on_slurm.mkdir()
    common = [*REAL_TARGETS, "--snakefile", str(SNAKEFILE), "--configfile", str(TINY_CONFIG)]
    slurm_proc = slurm_run(slurm, on_slurm, common, timeout=900)
    assert slurm_proc.returncode == 0, slurm_proc.stdout[-5000:]
    records = check_every_job_ran_on_slurm(slurm, on_slurm, slurm_proc.stdout)
    assert {rec["state"] for rec in records.values()} == {"COMPLETED"}

    slurm_files, local_files = output_files(on_slurm), output_files(tiny_run)
    produced = sorted(rel for rel in slurm_files if rel.startswith("results/"))
    assert set(REAL_TARGETS) <= set(produced)
    missing = [rel for rel in produced if rel not in local_files]
    assert not missing, f"the SLURM run made files the local run did not: {missing[:5]}"
    differing = [rel for rel in produced if not same_content(slurm_files[rel], local_files[rel])]
    assert not differing, "outputs differ between the SLURM and the local run:\n" + "\n".join(
        differing
    )
