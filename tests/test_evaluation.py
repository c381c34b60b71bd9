"""Table 1 assembly, findings and the experiment's data plumbing, on small generated data."""

import numpy as np
import pandas as pd
import pytest

from talkinghead import evaluation as ev
from talkinghead import experiment as ex
from talkinghead.errors import InputError


def fake_per_clip(rng, corr_by_net):
    rows = []
    for (inp, arch), level in corr_by_net.items():
        for k in range(6):
            rows.append(
                {"network": f"{inp}_{arch}_s0", "input": inp, "arch": arch, "seed": 0,
                 "clip": f"a{k + 1}", "corr": level + 0.01 * rng.standard_normal(),
                 "corr_time": level / 2, "rmse": 1 - level}
            )  # fmt: skip
    return pd.DataFrame(rows)


def test_table1_means_intervals_and_findings():
    rng = np.random.default_rng(0)
    levels = {
        (inp, arch): base + step
        for inp, base in (("acoustic", 0.30), ("phonetic", 0.10))
        for arch, step in (("FBF", 0.0), ("BFF", 0.03), ("BBF", 0.06))
    }
    per_clip = fake_per_clip(rng, levels)
    table = ev.table1(per_clip, n_boot=200)
    assert len(table) == 6
    for row in table.itertuples():
        expected = per_clip[(per_clip["input"] == row.input) & (per_clip["arch"] == row.arch)]
        assert row.corr == pytest.approx(expected["corr"].mean())
        assert row.corr_ci_low <= row.corr <= row.corr_ci_high
        assert row.paper_corr == ev.PAPER_TABLE1[row.input][row.arch]
    found = ev.findings(table)
    assert found["proposed_beats_phonetic_all"] and found["bbf_best_acoustic"]
    assert found["best_layout_phonetic"] == "BBF"
    swapped = table.copy()
    swapped.loc[swapped["input"] == "acoustic", "corr"] = 0.0
    assert ev.findings(swapped)["proposed_beats_phonetic"] == "0 of 3 layouts"
    text = ev.table1_markdown(table, "demo")
    assert "| BBF |" in text and "0.38857" in text and "'demo'" in text


def test_score_clips_perfect_and_noise():
    rng = np.random.default_rng(1)
    truth = {c: rng.standard_normal((50, 16)) for c in ("a1", "n2")}
    mean, std = np.zeros(16), np.ones(16)
    same = ev.score_clips(truth, truth, ["a1", "n2"], mean, std)
    assert np.allclose(same["corr"], 1) and np.allclose(same["rmse"], 0)
    assert list(same["emotion"]) == ["anger", "neutral"]
    noise = {c: rng.standard_normal((50, 16)) for c in truth}
    assert abs(ev.score_clips(noise, truth, ["a1", "n2"], mean, std)["corr"].mean()) < 0.15


def test_landmark_errors_are_relative_to_interocular_distance():
    truth = np.zeros((2, 68, 2))
    truth[:, 45, 0] = 40.0  # outer eye corners 40 px apart
    fitted = truth + np.array([3.0, 4.0])  # every point 5 px off
    np.testing.assert_allclose(ex.landmark_errors(fitted, truth), 5 / 40)
    with pytest.raises(InputError):
        ex.landmark_errors(fitted[:, :10], truth)


def test_failure_table_lists_every_failed_frame():
    table = ex.failure_table(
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
    data = ex.load_split_data(feats, codes, split)
    assert data["train"].clips == ["a1"] and data["val"].clips == ["a2"]
    assert data["test"].inputs[0].shape == (12, 3)
    np.save(tmp_path / "a1.npy", np.zeros((3, 3)))
    with pytest.raises(InputError, match="3 feature frames but 10 code frames"):
        ex.load_split_data(feats, codes, split)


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
    frames, got = ex.annotated_training_frames(tmp_path / "ann.npz", paths, 10, seed=0)
    frames = list(frames)  # decoded from the clips' videos, clip by clip, in frame order
    assert len(frames) == 4  # the t1 annotation is not a training clip's
    np.testing.assert_array_equal(got, shapes[[2, 1, 4, 0]])
    a1, a2 = load_images(paths[0]), load_images(paths[1])
    for frame, truth in zip(frames, [a1[0], a1[2], a2[1], a2[3]], strict=True):
        np.testing.assert_array_equal(frame, truth)
    few, shapes_few = ex.annotated_training_frames(tmp_path / "ann.npz", paths, 2, seed=0)
    assert len(list(few)) == len(shapes_few) == 2
