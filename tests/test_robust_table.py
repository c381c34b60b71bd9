"""Table 1 under the paper's and the robust features (the robust_table1 target): the rows per
layout and robust minus paper against a direct numpy computation, and the target's DAG."""

import re

import numpy as np
import pandas as pd
import pytest
import yaml

from talkinghead import evaluation as ev
from talkinghead.table1 import RunScores, write_robust_table1

from .conftest import run_snakemake
from .test_evaluation import direct_interval, fake_per_clip

#: Known levels: robust above the paper's features in FBF, below in BBF, equal in BFF.
LEVELS = {
    ("acoustic", "FBF"): 0.30, ("robust", "FBF"): 0.40,
    ("acoustic", "BFF"): 0.33, ("robust", "BFF"): 0.33,
    ("acoustic", "BBF"): 0.36, ("robust", "BBF"): 0.26,
    ("phonetic", "BBF"): 0.10,
}  # fmt: skip


def scores(per_clip: pd.DataFrame, inp: str, arch: str, score: str) -> np.ndarray:
    """A row's ``(seeds, clips)`` scores straight from the per-clip frame."""
    sub = per_clip[(per_clip["input"] == inp) & (per_clip["arch"] == arch)]
    return sub.pivot(index="seed", columns="clip", values=score).to_numpy()


def test_feature_set_rows_match_direct_numpy():
    per_clip = fake_per_clip(np.random.default_rng(0), LEVELS)
    table = ev.feature_set_table(per_clip, "demo", n_boot=200, seed=3)
    assert list(zip(table["arch"], table["features"], strict=True)) == [
        (a, f) for a in ("FBF", "BFF", "BBF") for f in ("paper", "robust")
    ]
    assert (table["corpus"] == "demo").all() and "phonetic" not in set(table["input"])
    for row in table.to_dict("records"):
        for score in ev.SCORES:
            values = scores(per_clip, row["input"], row["arch"], score)
            by_seed = values.mean(axis=1)
            assert row[score] == pytest.approx(by_seed.mean())
            assert row[f"{score}_seed_sd"] == pytest.approx(np.std(by_seed, ddof=1))
            low, high = direct_interval(values, 200, 3)
            assert (row[f"{score}_ci_low"], row[f"{score}_ci_high"]) == pytest.approx((low, high))
        assert row["n_seeds"] == 3 and row["n_clips"] == 6
    # The paper rows are Table 1's own.
    full = ev.table1(per_clip, n_boot=200, seed=3).set_index(["input", "arch"])
    for row in table[table["features"] == "paper"].to_dict("records"):
        assert row["corr_time_ci_low"] == full.loc[("acoustic", row["arch"]), "corr_time_ci_low"]


def test_robust_minus_paper_is_paired_with_verdicts_in_words():
    per_clip = fake_per_clip(np.random.default_rng(1), LEVELS)
    diffs = ev.robust_differences(per_clip, "demo", n_boot=200, seed=5)
    assert len(diffs) == 3 * len(ev.READINGS) and (diffs["corpus"] == "demo").all()
    for d in diffs.to_dict("records"):
        arch = d["a"].split()[1]
        assert (d["a"], d["b"]) == (f"robust {arch}", f"acoustic {arch}")
        paired = scores(per_clip, "robust", arch, d["reading"])
        paired = paired - scores(per_clip, "acoustic", arch, d["reading"])
        assert d["difference"] == pytest.approx(paired.mean())
        low, high = direct_interval(paired, 200, 5)
        assert (d["ci_low"], d["ci_high"]) == pytest.approx((low, high))
    verdicts = diffs[diffs["reading"] == "corr_time"].set_index("a")["verdict"].to_dict()
    assert verdicts["robust FBF"] == "robust better"
    assert verdicts["robust BBF"] == "robust worse"
    assert ev.ROBUST_VERDICTS[ev.verdict(-0.1, 0.1)] == "not resolved"
    # The same bootstrap as Table 1's differences: equal rows where both report the pair.
    same = ev.paired_differences(per_clip, [("x", ("robust", "FBF"), ("acoustic", "FBF"))], 200, 5)
    assert same["ci_low"].tolist() == diffs[diffs["a"] == "robust FBF"]["ci_low"].tolist()


def test_write_robust_table1_labels_every_file(tmp_path):
    per_clip = fake_per_clip(np.random.default_rng(2), LEVELS)
    run = RunScores(per_clip, {}, [], {}, n_shape=8)
    out = {k: tmp_path / f"{k}.txt" for k in ("per_clip", "table", "differences", "markdown")}
    markdown = write_robust_table1(
        run, out, bootstrap=20, headline="corr_time", corpus="demo", exported="robust"
    )
    assert out["markdown"].read_text() == markdown
    assert "'demo'" in markdown and "**robust better**" in markdown
    assert "the exported model uses the robust features" in markdown
    assert markdown.index("| layout | features | corr_time | corr_frame |") > 0
    for key in ("table", "differences"):
        assert set(pd.read_csv(out[key])["corpus"]) == {"demo"}
    assert set(pd.read_csv(out["per_clip"], sep="\t")["input"]) == {"acoustic", "robust"}


def trained(text: str) -> set[str]:
    """The networks whose checkpoints a dry run's plan writes."""
    return set(re.findall(r"results/tiny/train/(\w+_[BFU]+_s\d+)\.pt", text))


def test_target_trains_robust_in_every_layout_and_seed_and_all_does_not(tmp_path, tiny_config):
    tiny_config["train"]["seeds"] = [0, 1]
    cfg = tmp_path / "two_seeds.yaml"
    cfg.write_text(yaml.safe_dump(tiny_config))
    proc = run_snakemake(tmp_path, "-n", "robust_table1", configfile=cfg, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    wanted = {f"{i}_{a}_s{s}" for i in ("acoustic", "robust") for a in ("FBF", "BFF", "BBF")
              for s in (0, 1)}  # fmt: skip
    assert wanted <= trained(proc.stdout), sorted(trained(proc.stdout))
    assert "robust_table1" in proc.stdout
    proc = run_snakemake(tmp_path, "-n", configfile=cfg, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    robust = {n for n in trained(proc.stdout) if n.startswith("robust_")}
    assert robust == {"robust_FBF_s0", "robust_UUF_s0"}
    assert "robust_table1" not in proc.stdout
