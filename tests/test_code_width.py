"""End to end with a code that is not 8 + 8 wide (issue 29): the tiny config with 6 shape and
10 appearance components trains (BBF only), evaluates (Table 1) and synthesizes, the split taken
from the AAM and carried by the checkpoints and the bundle.

The corpus, frames and features are the session's tiny run's (the ``tiny_run`` fixture), copied
with their times; only the AAM and what depends on it run again."""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from .conftest import REPO, run_snakemake

R = "results/tiny"
TALKINGHEAD = str(Path(sys.executable).with_name("talkinghead"))


UPSTREAM_OF_AAM = ("corpus", "frames", "landmarks", "features", "manifest.tsv", "split.tsv")


def _copy_upstream_of_aam(tiny_run: Path, work: Path) -> None:
    """The tiny run's results upstream of the AAM, with their file times and without the run's
    records: so the AAM's job and everything downstream of it run again, and nothing above."""
    for name in UPSTREAM_OF_AAM:
        source, dest = tiny_run / R / name, work / R / name
        if source.is_dir():
            shutil.copytree(source, dest)
        else:
            dest.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, dest)


def test_six_shape_and_ten_appearance_components_end_to_end(tiny_run, tmp_path):
    from talkinghead import aam
    from talkinghead.bundle import load_bundle
    from talkinghead.outputs import read_codes
    from talkinghead.training import code_split, load_checkpoint

    config = yaml.safe_load((REPO / "config" / "tiny.yaml").read_text())
    config["aam"].update(n_shape=6, n_appearance=10)
    # fewer jobs: one of the paper's layouts, no aligner baseline, no learning-rate probe, no
    # phones-only baseline
    config["evaluate"]["realistic"] = False
    config["train"].update(archs=["BBF"], select_lr=False, phones_only=[])
    cfg = tmp_path / "c610.yaml"
    cfg.write_text(yaml.safe_dump(config))
    work = tmp_path / "work"
    _copy_upstream_of_aam(tiny_run, work)
    targets = [f"{R}/evaluate/table1.csv", f"{R}/model/model.json"]
    proc = run_snakemake(work, "--cores", "2", *targets, configfile=cfg)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-6000:]
    results = work / R
    log = proc.stdout + proc.stderr
    assert "rule build_aam" in log and "rule generate_clips" not in log  # upstream reused

    face = aam.load_model(results / "aam/model.npz")
    assert (face.n_shape, face.n_appearance) == (6, 10)
    with np.load(results / "codes/a1.npz") as fit:
        assert fit["codes"].shape[1] == 16
    checkpoints = sorted((results / "train").glob("*.pt"))
    assert len(checkpoints) >= 3  # BBF on both inputs and the causal network
    for path in checkpoints:
        model, meta = load_checkpoint(path)
        assert model.n_out == 16 and code_split(meta, path.name) == (6, 10), path.name

    per_clip = pd.read_csv(results / "evaluate/per_clip.tsv", sep="\t")
    shape_dims = per_clip[[f"corr_time_d{d}" for d in range(1, 7)]].mean(axis=1)
    np.testing.assert_allclose(per_clip["corr_time_shape"], shape_dims)  # split at 6, not 8
    appearance_dims = per_clip[[f"corr_time_d{d}" for d in range(7, 17)]].mean(axis=1)
    np.testing.assert_allclose(per_clip["corr_time_appearance"], appearance_dims)
    table = pd.read_csv(results / "evaluate/table1.csv")
    paper = table[table["input"].isin(["acoustic", "phonetic"])]
    assert set(paper["input"]) == {"acoustic", "phonetic"} and "BBF" in set(paper["arch"])
    assert paper["corr_time"].notna().all()

    bundle = load_bundle(results / "model")
    assert (bundle.manifest["n_shape"], bundle.manifest["n_appearance"]) == (6, 10)
    assert (bundle.n_shape, bundle.n_appearance) == (6, 10)

    speech = results / "corpus/AudioData/SYN/a01.wav"
    out = tmp_path / "out"
    cmd = [TALKINGHEAD, "synthesize", str(speech), "--model", str(results / "model"), "-q"]
    cmd += ["-o", str(out / "a01.mp4"), "--codes", str(out / "codes.csv")]
    cmd += ["--landmarks", str(out / "landmarks.npz")]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    header = (out / "codes.csv").read_text().splitlines()[0].split(",")
    names = [f"p{i}" for i in range(1, 7)] + [f"a{i}" for i in range(1, 11)]
    assert header == ["frame", "time", *names]
    codes, times = read_codes(out / "codes.csv")
    assert codes.shape == (len(times), 16) and np.isfinite(codes).all() and len(times) > 10
    with np.load(out / "landmarks.npz") as lm:
        assert lm["landmarks"].shape == (len(times), 68, 2)
    assert (out / "a01.mp4").stat().st_size > 1000
