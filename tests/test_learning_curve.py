"""Issue 27 item 2, the learning curve: its grid (which clips, seeds and N; validation and test
unchanged), its new clips (deterministic, never the corpus's own), its scores and trend on
constructed data, and its target end to end on the tiny config (reusing the session's tiny
run)."""

from __future__ import annotations

import hashlib
import shutil
from collections import Counter

import numpy as np
import pandas as pd
import pytest
import yaml

from talkinghead import learning_curve as lc
from talkinghead import simulated
from talkinghead.errors import InputError
from talkinghead.savee import parse_clip_id

from .conftest import REPO, run_snakemake


def _config(name="config.yaml"):
    return yaml.safe_load((REPO / "config" / name).read_text())


def _default_design():
    cfg = _config()
    return cfg, lc.design(cfg["synthetic"], cfg["split"], "SYN", cfg["learning_curve"], 12)


def test_the_default_grid_is_the_issues():
    cfg, design = _default_design()
    sizes = Counter(n for n, _, _ in design.runs)
    assert sizes == {54: 6, 108: 6, 216: 6, 432: 4}  # 3 seeds on both inputs, 2 at 432
    assert {s for n, _, s in design.runs if n == 432} == {0, 1}
    assert {inp for _, inp, _ in design.runs} == {"acoustic", "phonetic"}
    corpus = simulated.plan_from_config(cfg["synthetic"], cfg["split"], "SYN")
    train = {p.clip_id for p in corpus if p.split == "train"}
    held_out = {p.clip_id for p in corpus if p.split != "train"}
    assert len(held_out) == 12  # Table 1's 6 validation and 6 test clips, never trained on
    clips = design.train_clips
    assert set(clips[108]) == train  # N = 108 is the corpus's own training split
    for small, large in ((54, 108), (108, 216), (216, 432)):
        assert clips[large][:small] == clips[small]  # nested
    assert all(len(clips[n]) == len(set(clips[n])) == n for n in clips)
    assert not held_out & set(clips[432])
    # 54 takes about half of each emotion of the 108
    half = Counter(parse_clip_id(c).emotion for c in clips[54])
    whole = Counter(parse_clip_id(c).emotion for c in clips[108])
    assert all(abs(half[e] - whole[e] / 2) <= 1 for e in whole)
    # the new clips: 324 of three new corpora, in jobs of at most 12, every one of them used
    new = [c for c in clips[432] if c not in train]
    assert len(new) == 324 and set(new) == set(design.part_of)
    assert all(len(p) <= 12 for p in design.parts.values())
    assert sum(len(p) for p in design.parts.values()) == 324


def test_new_clips_never_collide_with_the_corpus():
    cfg, design = _default_design()
    corpus = simulated.plan_from_config(cfg["synthetic"], cfg["split"], "SYN")
    plans = [p for part in design.parts.values() for p in part]
    assert not {p.seed for p in plans} & {p.seed for p in corpus}
    assert len({p.seed for p in plans}) == len(plans)
    assert not set(design.part_of) & {p.clip_id for p in corpus}
    own = {p.clip_id: p for p in corpus}
    sentences = {s for group in simulated.load_sentences().values() for s in group}
    for p in plans:
        assert p.text in sentences and p.split == "train"
        assert p.emotion_code == own[p.clip_id].emotion_code
        assert p.affect != own[p.clip_id].affect  # new affect draws
    # every emotion keeps its share of the corpus's training split in each batch
    own_train = Counter(parse_clip_id(c).emotion for c in design.train_clips[108])
    for k in (1, 2, 3):
        batch = Counter(e for c, e in design.emotion.items() if c.startswith(f"b{k}_"))
        assert batch == own_train


@pytest.mark.parametrize(
    "change, match",
    [
        ({"corpus_seeds": [0, 1]}, "differ from the corpus's synthetic.seed 0"),
        ({"corpus_seeds": [2, 2]}, "must be distinct"),
        ({"grid": [{"n_train": 54, "seeds": [0]}] * 2}, "repeats a value"),
        ({"grid": [{"n_train": 54, "seeds": [0]}, {"n_train": 999, "seeds": [0]}]},
         "n_train=999 needs more clips than the pool holds"),
    ],
)  # fmt: skip
def test_bad_sections_are_refused_in_one_line(change, match):
    cfg = _config()
    with pytest.raises(InputError, match=match) as err:
        lc.design(cfg["synthetic"], cfg["split"], "SYN", cfg["learning_curve"] | change, 12)
    assert "\n" not in str(err.value)


def _files(root):
    return {
        str(f.relative_to(root)): hashlib.sha256(f.read_bytes()).hexdigest()
        for f in sorted(root.rglob("*"))
        if f.is_file()
    }


def test_new_clip_files_are_deterministic_and_as_the_generator_writes_them(tmp_path):
    """Same plan -> same bytes; the truth-only clip is the generator's clip without video."""
    cfg = _config("tiny.yaml")
    batch = lc.extra_batches(cfg["synthetic"], cfg["split"], "SYN", [7])[0]
    plan = min(batch, key=lambda p: len(p.text))
    for run in ("one", "two"):
        simulated.generate_clip_truth(tmp_path / run, plan)
    one, two = _files(tmp_path / "one"), _files(tmp_path / "two")
    assert one == two and len(one) == 3  # wav, labels, ground truth
    simulated.generate_clip(tmp_path / "full", plan, annotate_frames=0)
    full = _files(tmp_path / "full")
    for key in ("AudioData", "PhoneLabels"):
        assert [v for k, v in one.items() if k.startswith(key)] == [
            v for k, v in full.items() if k.startswith(key)
        ]
    paths = simulated.clip_paths(tmp_path / "one", plan)
    with (
        np.load(paths["ground_truth"]) as a,
        np.load(simulated.clip_paths(tmp_path / "full", plan)["ground_truth"]) as b,
    ):
        assert a.files == b.files
        for key in a.files:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    corpus = simulated.plan_from_config(cfg["synthetic"], cfg["split"], "SYN")
    own = next(p for p in corpus if p.clip_id == plan.clip_id)
    simulated.generate_clip_truth(tmp_path / "own", own)
    assert _files(tmp_path / "own") != one  # the corpus's own clip of that id is another


def _per_clip(shift_at, sizes=(54, 108, 216, 432), seeds=(0, 1, 2), clips=6, seed=0):
    """Per-clip scores whose acoustic minus phonetic difference is ``shift_at(N)``."""
    rng = np.random.default_rng(seed)
    rows = []
    for n in sizes:
        base = rng.uniform(0.4, 0.6, size=(len(seeds), clips))
        for inp in lc.INPUTS:
            noise = rng.normal(0, 0.002, size=base.shape)
            for i, s in enumerate(seeds):
                for j in range(clips):
                    value = base[i, j] + (shift_at(n) if inp == "acoustic" else 0) + noise[i, j]
                    rows.append({"n_train": n, "input": inp, "arch": "BBF", "seed": s,
                                 "clip": f"c{j}", "corr_time": value, "corr_frame": value,
                                 "rmse": 1 - value, "emotion_correct": float(j % 2)})  # fmt: skip
    return pd.DataFrame(rows)


def _ceilings():
    return pd.DataFrame([
        {"oracle": o, "clips": c, "n_clips": 6, "corr_frame": v, "corr_time": v}
        for o, v in (("phones_only", 0.5), ("phones_label", 0.6), ("voice_all", 0.8))
        for c in ("test", "all")
    ])  # fmt: skip


def test_the_trend_finds_where_a_closing_gap_would_cross():
    per_clip = _per_clip(lambda n: -0.1 + 0.02 * np.log2(n / 54))  # 0 at 54 * 2**5 = 1728
    found = lc.trend(per_clip, "corr_time", n_boot=200)
    assert found["crossed"] == "no"
    assert found["slope"] == pytest.approx(0.02, abs=0.002)
    assert found["at_largest"] == pytest.approx(-0.04, abs=0.004)
    assert found["crossing_n"] == pytest.approx(1728, rel=0.15)
    assert found["crossing_n_low"] < found["crossing_n"] < found["crossing_n_high"]
    assert found["p_crossing"] > 0.95
    flat = lc.trend(_per_clip(lambda n: -0.1), "corr_time", n_boot=200)
    assert abs(flat["slope"]) < 0.005 and flat["slope_ci_low"] < 0 < flat["slope_ci_high"]
    crossing = lc.trend(_per_clip(lambda n: -0.1 + 0.08 * np.log2(n / 54)), "corr_time", 200)
    assert crossing["crossed"] == "between N=108 and N=216"


def test_curve_table_has_every_n_both_inputs_and_the_oracle_lines():
    per_clip = _per_clip(lambda n: -0.05)
    table, diffs = lc.curve_table(per_clip, _ceilings(), n_boot=200)
    nets = table[table["input"].isin(lc.INPUTS)]
    assert sorted(nets["n_train"].unique()) == [54, 108, 216, 432] and len(nets) == 8
    assert (nets["emotion_accuracy"] == 0.5).all()
    assert (nets["corr_time_ci_low"] < nets["corr_time"]).all()
    oracles = table[table["input"].str.startswith("oracle:")].set_index("input")
    assert oracles.loc["oracle:voice_all", "corr_time"] == 0.8
    assert len(diffs) == 8 and (diffs["difference"].round(2) == -0.05).all()
    assert set(diffs["verdict"]) == {"reversed"}
    trends = [lc.trend(per_clip, s, n_boot=100) for s in ("corr_time", "corr_frame")]
    markdown = lc.curve_markdown(table, diffs, trends, "unit", "corr_time", 0.5)
    assert "codes from the true landmarks" in markdown
    assert "| 432 | corr_time | -0.050 [" in markdown and "| voice_all | 0.800 |" in markdown
    lc.plot_curve(table, 0.5)  # draws


def test_perfect_predictions_score_one_and_the_stand_in_its_true_code_accuracy():
    rng = np.random.default_rng(3)
    clips = ["a1", "a2", "a3", "h1", "h2", "h3", "n1", "n2", "n3"]
    split = {c: ("test" if c.endswith("3") else "train") for c in clips}
    offset = {"a": 2.0, "h": -2.0, "n": 0.0}
    codes = {c: rng.normal(offset[c[0]], 1.0, size=(40, 4)) for c in clips}
    test = [c for c in clips if split[c] == "test"]
    predictions = {(n, inp, 0): {c: codes[c].copy() for c in test}
                   for n in (3, 6) for inp in lc.INPUTS}  # fmt: skip
    per_clip = lc.score_runs(predictions, codes, split)
    assert np.allclose(per_clip[["corr_frame", "corr_time"]], 1.0)
    accuracy = lc.true_code_accuracy(codes, split)
    assert accuracy == 1.0 and (per_clip["emotion_correct"] == 1.0).all()
    with pytest.raises(InputError, match=r"no prediction of \['h3', 'n3'\]"):
        lc.score_runs({(3, "acoustic", 0): {"a3": codes["a3"]}}, codes, split)


TINY_GRID = {
    "grid": [{"n_train": 3, "seeds": [0]}, {"n_train": 12, "seeds": [0]}],
    "corpus_seeds": [1],
    "order_seed": 0,
    "arch": "BBF",
}


def test_learning_curve_target_on_the_tiny_run(tiny_run, tmp_path):
    work = tmp_path / "work"
    shutil.copytree(tiny_run / "results", work / "results")  # file times kept, no run records
    config = _config("tiny.yaml") | {"learning_curve": TINY_GRID}
    (tmp_path / "tiny_curve.yaml").write_text(yaml.safe_dump(config))
    proc = run_snakemake(work, "--cores", "2", "learning_curve",
                         configfile=tmp_path / "tiny_curve.yaml")  # fmt: skip
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log[-6000:]
    assert "rule learning_curve_clips" in log and "rule build_aam" not in log
    assert "rule train_network" not in log and "rule generate_clips" not in log
    results = work / "results/tiny/learning_curve"
    # the tiny corpus: 6 training clips; N = 12 takes them and the 6 of one new corpus
    new = sorted(p.name for p in results.glob("clips/*/codes/*.npz"))
    assert len(new) == 6 and all(n.startswith("b1_") for n in new)
    assert sorted(p.name for p in results.glob("clips/*")) == ["b1g01", "b1g02"]
    for name in new:
        clip = name.removesuffix(".npz")
        (part,) = results.glob(f"clips/*/codes/{name}")
        folder = part.parent.parent
        x = np.load(folder / "acoustic" / f"{clip}.npy")
        y = np.load(part)["codes"]
        assert x.shape[1] == 40 and len(x) == len(y) and y.shape[1] == 8
        assert not (folder / "corpus" / "AudioVisualClip").exists()  # no video
    per_clip = pd.read_csv(results / "per_clip.tsv", sep="\t")
    assert set(per_clip["n_train"]) == {3, 12} and set(per_clip["input"]) == set(lc.INPUTS)
    assert per_clip["clip"].nunique() == 2 and len(per_clip) == 4 * 2  # the 2 test clips
    table = pd.read_csv(results / "table.tsv", sep="\t")
    nets = table[table["input"].isin(lc.INPUTS)]
    assert len(nets) == 4 and nets["corr_time"].notna().all()
    assert table["input"].str.startswith("oracle:").sum() == len(lc.ORACLE_LINES)
    assert (results / "learning_curve.png").stat().st_size > 0
    markdown = (results / "learning_curve.md").read_text()
    assert "codes from the true landmarks" in markdown and "| 12 | acoustic |" in markdown
    assert len(pd.read_csv(results / "trend.tsv", sep="\t")) == 2
