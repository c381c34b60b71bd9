"""Issue 27 item 3, the F0 ablation: its column sets, its paired differences, and its target
end to end on the tiny config (reusing the session's tiny run)."""

import shutil

import numpy as np
import pandas as pd
import pytest

from talkinghead import f0_ablation as fa
from talkinghead import networks
from talkinghead.acoustic import FEATURE_DIM
from talkinghead.errors import InputError

from .conftest import REPO, run_snakemake


def _paper_rows(n=50, seed=0):
    rows = np.random.default_rng(seed).normal(size=(n, FEATURE_DIM))
    hz = np.full(n, 0.0)
    hz[10:20] = np.linspace(100, 200, 10)
    hz[30:40] = 150.0
    rows[:, 39] = hz
    return rows


def test_log_f0_is_interpolated_through_unvoiced_frames_with_a_voicing_flag():
    rows = _paper_rows()
    out = fa.f0_input_features(rows, "f0log")
    assert out.shape == (50, 41) and len(fa.F0_INPUT_NAMES) == 41
    np.testing.assert_array_equal(out[:, :39], rows[:, :39])  # the rest is the paper's
    np.testing.assert_array_equal(out[:, 40], rows[:, 39] > 0)
    np.testing.assert_allclose(out[10:20, 39], np.log(rows[10:20, 39]))
    assert np.all(out[:10, 39] == np.log(100.0)) and np.all(out[40:, 39] == np.log(150.0))
    gap = out[20:30, 39]  # between 200 Hz and 150 Hz: linear in log F0
    assert np.all(np.diff(gap) < 0) and np.log(150) < gap.min() < gap.max() < np.log(200)
    np.testing.assert_array_equal(fa.f0_input_features(rows, "acoustic"), rows)


def test_utterance_normalised_input_is_relative_to_the_clips_mean():
    rows = _paper_rows()
    b, c = fa.f0_input_features(rows, "f0log"), fa.f0_input_features(rows, "f0norm")
    voiced = rows[:, 39] > 0
    assert abs(c[voiced, 39].mean()) < 1e-12 and abs(c[:, 12].mean()) < 1e-12
    np.testing.assert_allclose(c[:, 39], b[:, 39] - b[voiced, 39].mean())
    np.testing.assert_allclose(c[:, 12], b[:, 12] - b[:, 12].mean())
    keep = [i for i in range(41) if i not in (12, 39)]
    np.testing.assert_array_equal(c[:, keep], b[:, keep])
    silent = rows.copy()
    silent[:, 39] = 0.0  # nothing voiced: log F0 deviation 0 everywhere, flag 0
    out = fa.f0_input_features(silent, "f0norm")
    assert np.all(out[:, 39] == 0) and np.all(out[:, 40] == 0)


@pytest.mark.parametrize(
    "rows, kind, match",
    [
        (np.zeros((5, 39)), "f0log", r"\(F, 40\)"),
        (np.zeros((5, 40)), "pitch", "expected one of acoustic, f0log, f0norm"),
    ],
)
def test_bad_f0_inputs_are_refused(rows, kind, match):
    with pytest.raises(InputError, match=match):
        fa.f0_input_features(rows, kind)


def test_the_ablation_inputs_are_network_inputs_with_the_acoustic_hyperparameters():
    assert tuple(fa.F0_INPUTS) == networks.F0_ABLATION_INPUTS
    for inp in networks.F0_ABLATION_INPUTS:
        assert networks.network_input(inp).hyper_features == "acoustic"


def _per_clip(shift: dict[str, float], seeds=(0, 1, 2), clips=6, seed=0):
    rng = np.random.default_rng(seed)
    base = rng.uniform(0.3, 0.6, size=(len(seeds), clips))
    rows = []
    for inp in networks.F0_ABLATION_INPUTS:
        noise = rng.normal(0, 0.002, size=base.shape)
        for i, s in enumerate(seeds):
            for j in range(clips):
                value = base[i, j] + shift[inp] + noise[i, j]
                rows.append(
                    {"input": inp, "arch": "BBF", "seed": s, "clip": f"c{j}",
                     "corr_time": value, "corr_frame": value, "rmse": 1 - value}
                )  # fmt: skip
    return pd.DataFrame(rows)


def test_paired_differences_recover_known_shifts():
    per_clip = _per_clip({"acoustic": 0.0, "f0log": 0.05, "f0norm": 0.05})
    table = fa.ablation_table(per_clip, "unit", n_boot=200)
    assert list(table["input"]) == list(networks.F0_ABLATION_INPUTS)
    diffs = fa.ablation_differences(per_clip, "unit", n_boot=200).set_index(["finding", "reading"])
    b_a = diffs.loc[("f0log_minus_acoustic", "corr_time")]
    assert b_a["difference"] == pytest.approx(0.05, abs=0.003) and b_a["verdict"] == "holds"
    c_b = diffs.loc[("f0norm_minus_f0log", "corr_time")]
    assert abs(c_b["difference"]) < 0.003 and c_b["verdict"] == "not resolved"
    assert (b_a["n_seeds"], b_a["n_clips"]) == (3, 6)
    markdown = fa.ablation_markdown(table, diffs.reset_index(), {"acoustic": 40}, "corr_time")
    assert "| (b) log F0 interpolated + voicing flag | ? |" in markdown
    assert f"| f0log - acoustic | corr_time | {b_a['difference']:+.3f} [" in markdown
    assert "| a better |" in markdown


def test_f0_ablation_target_on_the_tiny_run(tiny_run, tmp_path):
    work = tmp_path / "work"
    shutil.copytree(tiny_run / "results", work / "results")  # file times kept, no run records
    proc = run_snakemake(work, "--cores", "2", "f0_ablation", configfile=REPO / "config/tiny.yaml")
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-6000:]
    log = proc.stdout + proc.stderr
    assert "rule f0_input_features" in log and "rule build_aam" not in log
    results = work / "results/tiny"
    for kind in ("f0log", "f0norm"):
        assert np.load(results / f"features/{kind}/a1.npy").shape[1] == 41
    table = pd.read_csv(results / "f0_ablation/table.csv")
    assert list(table["input"]) == list(networks.F0_ABLATION_INPUTS)
    assert table["corr_time"].notna().all() and set(table["arch"]) == {"BBF"}
    diffs = pd.read_csv(results / "f0_ablation/differences.csv")
    assert len(diffs) == 2 * len(fa.PAIRS) and diffs["difference"].notna().all()
    markdown = (results / "f0_ablation/f0_ablation.md").read_text()
    assert "| (a) F0 in Hz, 0 unvoiced (paper) | 40 |" in markdown
    assert "| (b) log F0 interpolated + voicing flag | 41 |" in markdown
