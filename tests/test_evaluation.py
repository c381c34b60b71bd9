"""Table 1 assembly, findings and the experiment's data plumbing, on small generated data."""

import numpy as np
import pandas as pd
import pytest

from talkinghead import aam, dataset, renditions, training
from talkinghead import evaluation as ev
from talkinghead import experiment as ex
from talkinghead.errors import InputError
from talkinghead.training import NormStats


def fake_per_clip(rng, corr_by_net, seeds=(0, 1, 2), n_clips=6, seed_spread=0.02):
    """Per-clip scores of networks at known levels, one offset per seed."""
    rows = []
    for (inp, arch), level in corr_by_net.items():
        for seed in seeds:
            offset = seed_spread * rng.standard_normal()
            for k in range(n_clips):
                value = level + offset + 0.01 * rng.standard_normal()
                rows.append(
                    {"network": f"{inp}_{arch}_s{seed}", "input": inp, "arch": arch,
                     "seed": seed, "clip": f"a{k + 1}", "corr_frame": value,
                     "corr_time": value / 2, "rmse": 1 - value}
                )  # fmt: skip
    return pd.DataFrame(rows)


LEVELS = {
    (inp, arch): base + step
    for inp, base in (("acoustic", 0.30), ("phonetic", 0.10))
    for arch, step in (("FBF", 0.0), ("BFF", 0.03), ("BBF", 0.06))
}


def direct_interval(values, n_boot, seed):
    """The crossed bootstrap written out: resample seeds (rows) and clips (columns)."""
    rng = np.random.default_rng(seed)
    n_seeds, n_clips = values.shape
    rows = rng.integers(0, n_seeds, size=(n_boot, n_seeds))
    cols = rng.integers(0, n_clips, size=(n_boot, n_clips))
    means = [values[np.ix_(r, c)].mean() for r, c in zip(rows, cols, strict=True)]
    return np.quantile(means, [0.025, 0.975])


def test_table1_over_seeds_matches_direct_numpy():
    per_clip = fake_per_clip(np.random.default_rng(0), LEVELS)
    table = ev.table1(per_clip, n_boot=200, seed=3)
    assert len(table) == 6
    for row in table.to_dict("records"):
        sub = per_clip[(per_clip["input"] == row["input"]) & (per_clip["arch"] == row["arch"])]
        for score in ev.SCORES:
            values = sub.pivot(index="seed", columns="clip", values=score).to_numpy()
            by_seed = values.mean(axis=1)
            assert row[score] == pytest.approx(by_seed.mean())
            assert row[f"{score}_seed_sd"] == pytest.approx(np.std(by_seed, ddof=1))
            for s, v in enumerate(by_seed):
                assert row[f"{score}_s{s}"] == pytest.approx(v)
            low, high = direct_interval(values, 200, 3)
            assert (row[f"{score}_ci_low"], row[f"{score}_ci_high"]) == pytest.approx((low, high))
        assert row["n_seeds"] == 3 and row["n_clips"] == 6
        assert row["paper_corr"] == ev.PAPER_TABLE1[row["input"]][row["arch"]]


def test_differences_are_paired_and_give_verdicts():
    per_clip = fake_per_clip(np.random.default_rng(1), LEVELS)
    diffs = ev.differences(per_clip, n_boot=200, seed=5)
    row = diffs[(diffs["a"] == "acoustic BBF") & (diffs["b"] == "phonetic BBF")]
    row = row[row["reading"] == "corr_time"].iloc[0]
    pivot = {
        inp: per_clip[(per_clip["input"] == inp) & (per_clip["arch"] == "BBF")].pivot(
            index="seed", columns="clip", values="corr_time"
        )
        for inp in ("acoustic", "phonetic")
    }
    paired = (pivot["acoustic"] - pivot["phonetic"]).to_numpy()
    assert row["difference"] == pytest.approx(paired.mean())
    assert (row["ci_low"], row["ci_high"]) == pytest.approx(tuple(direct_interval(paired, 200, 5)))
    assert row["verdict"] == "holds"
    found = ev.findings(diffs, "corr_time")
    assert found["speech_beats_phonemes"] == "holds"
    assert found["readings"]["corr_frame"]["bbf_best"]["verdict"] == "holds"
    # Phonemes above speech: reversed; two equal layouts: not resolved.
    swapped = dict(LEVELS) | {("acoustic", a): 0.0 for a in ("FBF", "BFF", "BBF")}
    swapped[("phonetic", "BBF")] = swapped[("phonetic", "BFF")]
    found = ev.findings(ev.differences(fake_per_clip(np.random.default_rng(2), swapped), 200))
    assert found["speech_beats_phonemes"] == "reversed"
    assert found["bbf_best"] in ("not resolved", "reversed")
    assert ev.combined_verdict(["holds", "not resolved"]) == "not resolved"
    assert ev.combined_verdict(["holds", "reversed"]) == "reversed"
    assert ev.verdict(-0.1, 0.2) == "not resolved"
    text = ev.table1_markdown(ev.table1(per_clip, 50), "demo", diffs, ev.findings(diffs))
    assert "| BBF |" in text and "0.38857" in text and "'demo'" in text and "**holds**" in text


def test_label_only_baseline_scores_its_definition():
    train = {
        "a1": np.tile([1.0, 2.0, 0.0, -1.0], (4, 1)),
        "a2": np.tile([3.0, 0.0, 0.0, 1.0], (2, 1)),
        "n1": np.tile([0.0, 0.0, 5.0, 0.0], (3, 1)),
    }
    test = {"a3": np.array([[1.0, 0.0, 2.0, 0.0], [0.0, 1.0, 0.0, 3.0], [2.0, 2.0, 1.0, 0.0]])}
    codes = train | test
    predicted = ev.label_only_codes(codes, sorted(train), ["a3"])
    anger = (4 * np.array([1.0, 2.0, 0.0, -1.0]) + 2 * np.array([3.0, 0.0, 0.0, 1.0])) / 6
    np.testing.assert_allclose(predicted["a3"], np.tile(anger, (3, 1)))
    scores = ev.score_clips(predicted, codes, ["a3"], np.zeros(4), np.ones(4), n_shape=2)
    direct = np.mean([np.corrcoef(anger, frame)[0, 1] for frame in test["a3"]])
    assert scores["corr_frame"].iloc[0] == pytest.approx(direct)
    assert scores["corr_time"].iloc[0] == 0.0  # constant over the clip: no correlation in time
    assert scores["rmse"].iloc[0] == pytest.approx(np.sqrt(np.mean((test["a3"] - anger) ** 2)))
    # An emotion with no training clip falls back to the mean of all training frames.
    codes["h1"] = test["a3"]
    fallback = ev.label_only_codes(codes, sorted(train), ["h1"])["h1"][0]
    np.testing.assert_allclose(fallback, np.concatenate(list(train.values())).mean(axis=0))


def test_breakdowns_per_emotion_and_dimension():
    rng = np.random.default_rng(3)
    truth = {c: rng.standard_normal((40, 16)) for c in ("a1", "n2", "h1")}
    pred = {c: truth[c] + rng.standard_normal((40, 16)) for c in truth}
    pred["h1"][:, 8:] = rng.standard_normal((40, 8))  # appearance unrelated in one clip
    scores = ev.score_clips(pred, truth, sorted(truth), np.zeros(16), np.ones(16), n_shape=8)
    per_clip = scores.assign(input="acoustic", arch="BBF", seed=0)
    by_emotion = ev.breakdown_by_emotion(per_clip).set_index("emotion")
    assert by_emotion.loc["happiness", "corr_time"] == pytest.approx(scores["corr_time"].iloc[1])
    by_dim = ev.breakdown_by_dimension(per_clip).iloc[0]
    assert by_dim["corr_time_d1"] == pytest.approx(scores["corr_time_d1"].mean())
    assert by_dim["corr_time_shape"] > by_dim["corr_time_appearance"]


def test_phones_only_input_drops_the_emotion_one_hot():
    part = dataset.SplitData(["a1"], [np.arange(20.0).reshape(2, 10)], [np.zeros((2, 16))])
    stats = NormStats(np.arange(10.0), np.ones(10))
    cut, cut_stats = dataset.without_emotion({"train": part}, stats)
    assert cut["train"].inputs[0].shape == (2, 3) and list(cut_stats.mean) == [0.0, 1.0, 2.0]
    with pytest.raises(InputError, match="no emotion one-hot"):
        dataset.without_emotion({"train": part}, NormStats(np.zeros(7), np.ones(7)))


def test_score_clips_perfect_and_noise():
    rng = np.random.default_rng(1)
    truth = {c: rng.standard_normal((50, 16)) for c in ("a1", "n2")}
    mean, std = np.zeros(16), np.ones(16)
    same = ev.score_clips(truth, truth, ["a1", "n2"], mean, std)
    assert np.allclose(same["corr_frame"], 1) and np.allclose(same["rmse"], 0)
    assert list(same["emotion"]) == ["anger", "neutral"]
    noise = {c: rng.standard_normal((50, 16)) for c in truth}
    assert abs(ev.score_clips(noise, truth, ["a1", "n2"], mean, std)["corr_frame"].mean()) < 0.15


def test_landmark_errors_are_relative_to_interocular_distance():
    truth = np.zeros((2, 68, 2))
    truth[:, 45, 0] = 40.0  # outer eye corners 40 px apart
    fitted = truth + np.array([3.0, 4.0])  # every point 5 px off
    np.testing.assert_allclose(aam.landmark_errors(fitted, truth), 5 / 40)
    with pytest.raises(InputError):
        aam.landmark_errors(fitted[:, :10], truth)


def test_failure_table_lists_every_failed_frame():
    table = aam.failure_table(
        {"a1": ["ok", "failed: no face detected", "reinitialised"], "n1": ["failed: fit"]}
    )
    assert list(zip(table["clip"], table["frame"], strict=True)) == [("a1", 1), ("n1", 0)]


def test_split_data_pairs_by_clip_and_skips_excluded(tmp_path):
    split = {"a1": "train", "a2": "val", "a3": "test", "a4": "train"}
    feats, codes = [], []
    for i, clip in enumerate(split):
        n = 0 if clip == "a4" else 10 + i
        np.save(tmp_path / f"{clip}.npy", np.full((n, 3), i, float))
        np.savez(tmp_path / f"{clip}.npz", codes=np.full((10 + i, 16), i, float))
        feats.append(str(tmp_path / f"{clip}.npy"))
        codes.append(str(tmp_path / f"{clip}.npz"))
    data = dataset.load_split_data(feats, codes, split)
    assert data["train"].clips == ["a1"] and data["val"].clips == ["a2"]
    assert data["test"].inputs[0].shape == (12, 3)
    np.save(tmp_path / "a1.npy", np.zeros((3, 3)))
    with pytest.raises(InputError, match="3 feature frames but 10 code frames"):
        dataset.load_split_data(feats, codes, split)


def test_annotated_training_frames_use_training_clips_only(tmp_path):
    from talkinghead.frames import load_images, pair_clip

    from .conftest import write_tiny_clip

    paths = []
    for clip in ("a1", "a2"):
        write_tiny_clip(tmp_path / "savee", "DC", clip, n_frames=6)
        paired = pair_clip(tmp_path / "savee" / "AudioVisualClip" / "DC" / f"{clip}.avi")
        paired.save(tmp_path / f"{clip}.npz")
        paths.append(str(tmp_path / f"{clip}.npz"))
    shapes = np.arange(5 * 68 * 2, dtype=np.float32).reshape(5, 68, 2)
    np.savez(tmp_path / "ann.npz", clips=np.array(["a2", "a1", "a1", "t1", "a2"]),
             frames=np.array([3, 2, 0, 1, 1]), shapes=shapes)  # fmt: skip
    frames, got = dataset.annotated_training_frames(tmp_path / "ann.npz", paths, 10, seed=0)
    frames = list(frames)  # decoded from the clips' videos, clip by clip, in frame order
    assert len(frames) == 4  # the t1 annotation is not a training clip's
    np.testing.assert_array_equal(got, shapes[[2, 1, 4, 0]])
    a1, a2 = load_images(paths[0]), load_images(paths[1])
    for frame, truth in zip(frames, [a1[0], a1[2], a2[1], a2[3]], strict=True):
        np.testing.assert_array_equal(frame, truth)
    few, shapes_few = dataset.annotated_training_frames(tmp_path / "ann.npz", paths, 2, seed=0)
    assert len(list(few)) == len(shapes_few) == 2


def test_lr_candidates_and_selection_table():
    from types import SimpleNamespace

    settings = {"lr_candidates": [0.01, 0.001], "learning_rate": {"acoustic": 0.1}}
    assert training.lr_candidates(settings, "acoustic") == [0.1, 0.01, 0.001]
    settings["lr_candidates"] = [0.1, 0.01]
    assert training.lr_candidates(settings, "acoustic") == [0.1, 0.01]
    result = SimpleNamespace(
        best_val_loss=0.5, best_epoch=3, diverged=False, history=[{"train_loss": 0.4}]
    )
    table = training.lr_selection_table({0.1: result, 0.01: result}, best_lr=0.01, paper_lr=0.1)
    assert table["lr"].tolist() == [0.1, 0.01]
    assert table["paper"].tolist() == [True, False] and table["chosen"].tolist() == [False, True]
    assert table["final_train_loss"].tolist() == [0.4, 0.4]


def write_codes(folder, clips, rng, n_frames=30):
    folder.mkdir(parents=True, exist_ok=True)
    codes = {c: rng.standard_normal((n_frames, 16)).astype(np.float32) for c in clips}
    for c, y in codes.items():
        np.savez(folder / f"{c}.npz", codes=y)
    return codes, [str(folder / f"{c}.npz") for c in clips]


SPLIT8 = {"a1": "train", "a2": "train", "n1": "train", "n2": "train"}
SPLIT8 |= {"a3": "val", "n3": "val", "a4": "test", "n4": "test"}


def test_validation_scores_pick_the_network_best_on_validation(tmp_path):
    rng = np.random.default_rng(0)
    codes, paths = write_codes(tmp_path / "codes", list(SPLIT8), rng)
    good, bad = tmp_path / "good.npz", tmp_path / "bad.npz"
    np.savez(good, **{c: codes[c] + 0.1 * rng.standard_normal(codes[c].shape) for c in codes})
    np.savez(bad, **{c: rng.standard_normal(codes[c].shape) for c in codes})
    scores = ex.validation_scores({"bad": bad, "good": good}, paths, SPLIT8)
    assert list(scores) == ["bad", "good"] and scores["good"] > 0.9 > 0.3 > scores["bad"]
    assert ex.best_network(scores) == "good"
    assert ex.best_network({"a": None, "b": -0.5}) == "b"
    assert ex.best_network({"a": 0.2, "b": 0.2}) == "a"


def test_robust_sessions_seeded_training_order_then_val_and_test():
    train = [f"a{i}" for i in range(1, 8)]
    sessions = renditions.robust_sessions(train, ["v1"], ["t1", "t2"], seed=3, size=3)
    order = list(train)
    np.random.default_rng(3).shuffle(order)  # the order the workflow has always used
    assert sessions == [order[:3], order[3:6], order[6:], ["v1"], ["t1", "t2"]]
    assert renditions.robust_sessions([], ["v1"], [], seed=0, size=2) == [["v1"]]


def test_score_run_and_table1_outputs(tmp_path):
    import json

    from talkinghead.models import build_model
    from talkinghead.table1 import score_run, write_table1
    from talkinghead.training import save_checkpoint

    rng = np.random.default_rng(1)
    codes, paths = write_codes(tmp_path / "codes", list(SPLIT8), rng)
    names, preds, nets = ["acoustic_BBF_s0", "phonetic_BBF_s0"], [], []
    for k, name in enumerate(names):
        noise = 0.2 + k
        pred = tmp_path / f"{name}.npz"
        np.savez(pred, **{c: codes[c] + noise * rng.standard_normal((30, 16)) for c in codes})
        meta = {"input_stats": NormStats(np.zeros(4), np.ones(4)), "n_shape": 6}
        meta["code_stats"] = NormStats(np.zeros(16), np.ones(16))
        save_checkpoint(tmp_path / f"{name}.pt", build_model("BBF", 4, 6, 16), meta)
        preds.append(pred)
        nets.append(tmp_path / f"{name}.pt")
    run = score_run(names, preds, nets, paths, SPLIT8, sample_rate=44100)
    assert run.test == ["a4", "n4"] and run.n_shape == 6  # the checkpoints' split
    shape = run.per_clip[[f"corr_time_d{d}" for d in range(1, 7)]].mean(axis=1)
    np.testing.assert_allclose(run.per_clip["corr_time_shape"], shape)
    rows = run.per_clip.groupby("input").size().to_dict()
    assert rows == {"acoustic": 2, "phonetic": 2, "label_only": 2}
    assert run.sizes[("acoustic", "BBF")] > 0 and run.lookahead[("acoustic", "BBF")] is None
    keys = ["per_clip", "table", "differences", "findings", "markdown", "by_emotion"]
    keys += ["by_dimension", "emotions", "dimensions", "bars", "trajectories"]
    out = {k: tmp_path / "out" / f"{k}.{'png' if k in keys[7:] else 'txt'}" for k in keys}
    (tmp_path / "out").mkdir()
    markdown = write_table1(
        run, out, bootstrap=20, headline="corr_time", corpus="demo", fps=60, first_seed=0
    )
    assert all(p.is_file() and p.stat().st_size > 0 for p in out.values())
    table = pd.read_csv(out["table"])
    acoustic = table[table["input"] == "acoustic"].iloc[0]
    assert acoustic["corr_time"] > table[table["input"] == "phonetic"].iloc[0]["corr_time"]
    assert json.loads(out["findings"].read_text())["corpus"] == "demo"
    assert out["markdown"].read_text() == markdown and "demo" in markdown


def test_score_run_needs_the_recorded_code_split(tmp_path):
    """The split comes from the checkpoints: one without it (trained before issue 29), or
    two that disagree, or one that does not fit the codes, is refused by name."""
    import torch

    from talkinghead.models import build_model
    from talkinghead.table1 import score_run
    from talkinghead.training import save_checkpoint

    rng = np.random.default_rng(3)
    codes, paths = write_codes(tmp_path / "codes", list(SPLIT8), rng)
    names = ["acoustic_BBF_s0", "phonetic_BBF_s0"]
    preds = []
    for name in names:
        preds.append(tmp_path / f"{name}.npz")
        np.savez(preds[-1], **codes)

    def checkpoint(name, n_shape, n_out=16):
        meta = {"input_stats": NormStats(np.zeros(4), np.ones(4)), "n_shape": n_shape}
        meta["code_stats"] = NormStats(np.zeros(n_out), np.ones(n_out))
        save_checkpoint(tmp_path / f"{name}.pt", build_model("FBF", 4, 6, n_out), meta)
        return tmp_path / f"{name}.pt"

    agree = [checkpoint("a", 5), checkpoint("b", 5)]
    assert score_run(names, preds, agree, paths, SPLIT8, sample_rate=44100).n_shape == 5
    with pytest.raises(InputError, match="b2.pt: predicts 7 shape .* other checkpoints' split"):
        score_run(names, preds, [agree[0], checkpoint("b2", 7)], paths, SPLIT8, 44100)
    with pytest.raises(InputError, match="c.pt: predicts 5 shape \\+ 7 appearance .* 16 wide"):
        score_run(names[:1], preds[:1], [checkpoint("c", 5, 12)], paths, SPLIT8, 44100)
    payload = torch.load(agree[0], weights_only=True)
    del payload["meta"]["n_shape"]
    torch.save(payload, tmp_path / "old.pt")
    with pytest.raises(InputError, match="old.pt: .*shape/appearance split.*train it again"):
        score_run(names[:1], preds[:1], [tmp_path / "old.pt"], paths, SPLIT8, 44100)


def test_train_network_trains_records_and_predicts_held_out_clips(tmp_path):
    rng = np.random.default_rng(2)
    codes, code_paths = write_codes(tmp_path / "codes", list(SPLIT8), rng, n_frames=12)
    feats = []
    for c, y in codes.items():  # inputs that carry the codes, plus a 7-column emotion one-hot
        x = np.hstack([y[:, :3], np.eye(7)[[0 if c.startswith("a") else 4] * len(y)]])
        np.save(tmp_path / f"{c}.npy", x)
        feats.append(str(tmp_path / f"{c}.npy"))
    np.savez(tmp_path / "stats.npz", mean=np.zeros(10), std=np.ones(10))
    settings = {"learning_rate": {"acoustic": 0.01}, "max_epochs": 2, "patience": 2}
    settings |= {"batch_size": 2, "device": "cpu", "dropout": 0.0}
    lines = []
    kwargs = dict(inp="phones", arch="UUF", seed=0, width=5, features="phonetic")
    kwargs |= dict(hyper="acoustic", fps=60, corpus="demo", input_delay=1, drop_emotion=True)
    net = ex.train_network(
        feats, code_paths, SPLIT8, tmp_path / "stats.npz", settings, **kwargs, n_shape=6,
        n_appearance=10, log=lines.append,
    )  # fmt: skip
    assert sorted(net.predicted) == ["a3", "a4", "n3", "n4"]
    assert net.predicted["a4"].shape == (12, 16) and net.model.n_out == 16  # the codes' width
    assert net.meta["n_shape"] == 6  # the AAM's split, for the checkpoint
    with pytest.raises(InputError, match="codes are 16 wide but the AAM has 8 shape \\+ 6"):
        ex.train_network(
            feats, code_paths, SPLIT8, tmp_path / "stats.npz", settings, **kwargs, n_shape=8,
            n_appearance=6,
        )  # fmt: skip
    assert net.meta["input_stats"].mean.shape == (3,) and net.meta["drop_emotion"] is True
    assert net.meta["lr"] == 0.01 and net.meta["fps"] == 60.0 and net.meta["corpus"] == "demo"
    assert net.model.input_delay == 1 and net.result.history[-1]["epoch"] == 2
    assert lines[0].startswith("phones UUF: width 5,") and "input delay 1 frames" in lines[0]


def test_aam_accuracy_table_rows():
    status = np.array(["ok", "reinitialised", "failed: diverged", "reinitialised"])
    fits = {"a1": {"codes": np.zeros((4, 16)), "status": status}}
    fits["n1"] = {"codes": np.zeros((2, 16)), "status": np.array(["ok", "ok"])}
    table = aam.aam_accuracy_table(fits, 1, ("a1", 3.5))
    assert table["value"].tolist() == [6, 1, 2, 3.5]
    assert table["metric"].iloc[3] == "reconstruction RMSE, clip a1 (grey levels)"
    full = aam.aam_accuracy_table(fits, 1, ("a1", 3.5), np.arange(101) / 100.0, 0.9)
    assert full["value"].tolist()[4:] == [0.5, 0.95, 0.9]
    assert full["metric"].iloc[4].startswith("landmark error median")
