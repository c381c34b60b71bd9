"""The coupling sweep's scoring and table (talkinghead.sweep) on constructed data."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from talkinghead import sweep
from talkinghead.metrics import crossed_bootstrap_ci


def test_coupling_names_match_the_grid_paths():
    grid = (0.0, 0.25, 0.5, 0.75, 1.0)  # the config's coupling_sweep.coupling
    assert [sweep.coupling_name(r) for r in grid] == ["0.0", "0.25", "0.5", "0.75", "1.0"]
    assert sweep.coupling_name(1) == "1.0" and sweep.coupling_name(0) == "0.0"


def _ceilings(voice_all: float) -> pd.DataFrame:
    rows = []
    for oracle, value in (("phones_label", 0.5), ("voice_all", voice_all)):
        for clips in ("test", "all"):
            rows.append({"oracle": oracle, "clips": clips, "n_clips": 2,
                         "corr_frame": value, "corr_time": value - 0.1})  # fmt: skip
    return pd.DataFrame(rows)


def test_sweep_table_matches_a_direct_computation():
    rng = np.random.default_rng(0)
    rows = []
    for rho in (0.0, 1.0):
        for inp in ("acoustic", "phonetic"):
            for seed in (0, 1, 2):
                for clip in ("a1", "n1", "h2"):
                    key = {"rho": rho, "input": inp, "seed": seed, "clip": clip}
                    rows.append(key | {"corr_frame": rng.random(), "corr_time": rng.random()})
    per_clip = pd.DataFrame(rows)
    table = sweep.sweep_table(per_clip, {0.0: _ceilings(0.6), 1.0: _ceilings(0.9)}, n_boot=200)
    for rho in (0.0, 1.0):
        part = per_clip[per_clip["rho"] == rho]
        row = table[table["rho"] == rho].iloc[0]
        for score in ("corr_frame", "corr_time"):
            a = part[part["input"] == "acoustic"].pivot(index="seed", columns="clip", values=score)
            b = part[part["input"] == "phonetic"].pivot(index="seed", columns="clip", values=score)
            diff = (a - b).to_numpy()
            assert row[f"{score}_diff"] == pytest.approx(diff.mean())
            assert row[f"{score}_acoustic"] == pytest.approx(a.to_numpy().mean())
            low, high = crossed_bootstrap_ci(diff, 200, 0)
            assert row[f"{score}_diff_ci_low"] == pytest.approx(low)
            assert row[f"{score}_diff_ci_high"] == pytest.approx(high)
    assert table.loc[table["rho"] == 1.0, "corr_frame_headroom"].item() == pytest.approx(0.4)
    assert table.loc[table["rho"] == 0.0, "corr_time_headroom"].item() == pytest.approx(0.1)
    assert list(table["n_seeds"]) == [3, 3] and list(table["n_clips"]) == [3, 3]


def test_scores_use_the_training_statistics():
    rng = np.random.default_rng(1)
    codes = {0.5: {c: rng.normal(size=(30, 4)) for c in ("a1", "a2", "n1")}}
    perfect = {(0.5, "acoustic", 0): {"n1": codes[0.5]["n1"].copy()}}
    table = sweep.score_predictions(perfect, codes, ["a1", "a2"])
    assert table[["corr_frame", "corr_time"]].to_numpy() == pytest.approx(1.0)
    assert list(table.columns) == ["rho", "input", "seed", "clip", "corr_frame", "corr_time"]


def test_train_and_predict_outputs_the_codes_dims():
    from talkinghead.dataset import SplitData
    from talkinghead.training import fit_stats

    rng = np.random.default_rng(2)

    def part(clips):
        return SplitData(list(clips), [rng.normal(size=(20, 5)) for _ in clips],
                         [rng.normal(size=(20, 3)) for _ in clips])  # fmt: skip

    data = {"train": part(["a1", "a2"]), "val": part(["a3"]), "test": part(["n1"])}
    settings = {"dropout": 0.0, "max_epochs": 2, "patience": 2, "batch_size": 2,
                "device": "cpu"}  # fmt: skip
    predicted, best = sweep.train_and_predict(
        data, fit_stats(data["train"].inputs), settings, "BBF", 4, 0, 0.01
    )
    assert list(predicted) == ["n1"] and predicted["n1"].shape == (20, 3)
    assert 0 <= best <= 2


def test_runs_are_in_the_order_of_the_workflow_paths():
    runs = sweep.sweep_runs([0.0, 1], [0, 2])
    assert runs == [(0.0, "acoustic", 0), (0.0, "acoustic", 2), (0.0, "phonetic", 0),
                    (0.0, "phonetic", 2), (1.0, "acoustic", 0), (1.0, "acoustic", 2),
                    (1.0, "phonetic", 0), (1.0, "phonetic", 2)]  # fmt: skip
    assert all(isinstance(c, float) and isinstance(s, int) for c, _, s in runs)


def test_the_sweep_inputs_are_labelled_by_their_values_not_their_paths(tmp_path):
    """load_sweep takes each file's coupling, input and seed from the lists it is given:
    files named anything at all are read as the run they were made for."""
    pd.DataFrame({"oracle": ["voice_all"], "clips": ["test"]}).to_csv(
        tmp_path / "oracle.tsv", sep="\t", index=False
    )
    folders, predictions = [], []
    for k, coupling in enumerate((0.25, 1.0)):
        folder = tmp_path / f"folder{k}"
        folder.mkdir()
        np.savez(folder / "n1.npz", codes=np.full((3, 2), coupling))
        folders.append(folder)
    runs = sweep.sweep_runs([0.25, 1.0], [7])
    for k in range(len(runs)):
        np.savez(tmp_path / f"p{k}.npz", n1=np.full((3, 2), k))
        predictions.append(tmp_path / f"p{k}.npz")
    codes, ceilings, predicted = sweep.load_sweep(
        [0.25, 1.0], folders, [tmp_path / "oracle.tsv"] * 2, runs, predictions
    )
    assert list(codes) == [0.25, 1.0] and codes[1.0]["n1"][0, 0] == 1.0
    assert list(ceilings) == [0.25, 1.0] and list(ceilings[0.25]["oracle"]) == ["voice_all"]
    assert list(predicted) == runs
    assert [predicted[r]["n1"][0, 0] for r in runs] == [0, 1, 2, 3]
    with pytest.raises(ValueError):  # a list of runs that does not match the files
        sweep.load_sweep([0.25, 1.0], folders, [tmp_path / "oracle.tsv"] * 2, runs[:3],
                         predictions)  # fmt: skip
