"""The reference run: snapshots of a run's stages and naming the first stage that differs."""

import numpy as np
import pytest
import soundfile as sf

from talkinghead import reference
from talkinghead.errors import InputError


def fake_run(root, seed=0):
    """A run's outputs in three stages (audio, landmarks folders, features) and a table; the
    stages' names are not in alphabetical order, their order is the DAG's."""
    rng = np.random.default_rng(seed)
    stages = {"corpus_audio": [], "corpus_landmarks": [], "acoustic_features": []}
    for clip in ("a1", "n1"):
        wav = root / "audio" / f"{clip}.wav"
        wav.parent.mkdir(parents=True, exist_ok=True)
        sf.write(wav, 0.1 * rng.standard_normal(800), 16000)
        folder = root / "Landmarks" / clip
        folder.mkdir(parents=True, exist_ok=True)
        for k in range(2):
            (folder / f"{k}.pts").write_text(f"{{\n{rng.random():.4f} {rng.random():.4f}\n}}\n")
        feats = root / "features" / f"{clip}.npz"
        feats.parent.mkdir(parents=True, exist_ok=True)
        np.savez(feats, codes=rng.standard_normal((30, 16)))
        stages["corpus_audio"].append(wav)
        stages["corpus_landmarks"].append(folder)
        stages["acoustic_features"].append(feats)
    table = [{"network": "acoustic_BBF_s0", "corr_time": 0.4, "corr_frame": 0.6}]
    return stages, table


def test_same_run_is_same_and_rewritten_npz_counts_as_same(tmp_path):
    stages, table = fake_run(tmp_path)
    ref = reference.snapshot(stages, "demo", table)
    path = stages["acoustic_features"][0]
    with np.load(path) as data:
        arrays = dict(data)
    np.savez(path, **arrays)  # same arrays, new zip time stamps
    result = reference.compare(ref, reference.snapshot(stages, "demo", table))
    assert result["status"] == "same" and result["first_stage"] is None
    assert set(ref["stages"]["acoustic_features"]) == {"features/a1.npz", "features/n1.npz"}


@pytest.mark.parametrize("stage", ["corpus_landmarks", "acoustic_features"])
def test_altered_stage_is_named_first(tmp_path, stage):
    stages, table = fake_run(tmp_path)
    reference.write_snapshot(tmp_path / "ref.json", reference.snapshot(stages, "demo", table))
    ref = reference.read_reference(tmp_path / "ref.json")  # as stored: keys sorted
    altered = stages[stage][1] if stage == "acoustic_features" else stages[stage][0]
    if stage == "acoustic_features":
        path = altered
        with np.load(path) as data:
            codes = data["codes"]
        np.savez(path, codes=codes * 1.01)
    else:
        (stages["corpus_landmarks"][0] / "1.pts").write_text("{\n0.5 0.5\n}\n")
    if stage == "corpus_landmarks":  # a later stage differs too: the earlier one is named
        np.savez(stages["acoustic_features"][0], codes=np.zeros((30, 16)))
    ours = reference.snapshot(stages, "demo", [table[0] | {"corr_time": 0.45}])
    result = reference.compare(ref, ours, {"acoustic_BBF_s0": {"corr_time": 0.01}})
    assert result["status"] == "differs" and result["first_stage"] == stage
    assert "1 of 1 values moved more than 2 seed SDs" in result["summary"]
    assert result["stages"][stage]["changed"] == [reference.item_key(altered)]
    assert result["stages"]["corpus_audio"]["same"]
    if stage == "acoustic_features":
        assert result["stages"]["acoustic_features"]["largest_relative_change"] == pytest.approx(
            0.01, rel=0.05
        )
    assert result["table1"][0]["difference"] == pytest.approx(0.05)
    assert stage in result["summary"]
    text = reference.comparison_markdown(result, "reference/demo.json")
    assert "| acoustic_features |" in text


def test_absent_or_other_corpus_reference_is_no_reference(tmp_path):
    stages, table = fake_run(tmp_path)
    ours = reference.snapshot(stages, "demo", table)
    assert reference.read_reference(tmp_path / "missing.json") is None
    for ref in (None, reference.snapshot(stages, "other", table)):
        result = reference.compare(ref, ours)
        assert result["status"] == "no reference"
        assert result["summary"].startswith("no reference for this corpus")
    path = tmp_path / "ref" / "demo.json"
    reference.write_snapshot(path, ours)
    assert reference.compare(reference.read_reference(path), ours)["status"] == "same"
    path.write_text('{"format": "something else"}')
    with pytest.raises(InputError, match="not a talkinghead-reference file"):
        reference.read_reference(path)
    path.write_text('{"format": "talkinghead-reference", "version": 99}')
    with pytest.raises(InputError, match="version 99.*record a new reference"):
        reference.read_reference(path)


def test_network_scores_and_seed_spread_for_the_comparison():
    import pandas as pd

    per_clip = pd.DataFrame(
        {
            "network": ["phonetic_BBF_s0", "phonetic_BBF_s0", "acoustic_BBF_s1", "acoustic_BBF_s1"],
            "clip": ["a1", "a2", "a1", "a2"],
            "corr_frame": [0.2, 0.4, 0.5, 0.7],
            "corr_time": [0.1, 0.3, 0.6, 0.8],
            "rmse": [1.0, 2.0, 3.0, 5.0],
        }
    )
    rows = reference.network_scores(per_clip)
    assert [r["network"] for r in rows] == ["phonetic_BBF_s0", "acoustic_BBF_s1"]  # first seen
    assert rows[1] == pytest.approx(
        {"network": "acoustic_BBF_s1", "corr_frame": 0.6, "corr_time": 0.7, "rmse": 4.0}
    )
    table1 = pd.DataFrame(
        {"input": ["acoustic"], "arch": ["BBF"]}
        | {f"{s}_seed_sd": [0.01 * (i + 1)] for i, s in enumerate(reference.SCORES)}
    )
    spread = reference.seed_spread([r["network"] for r in rows], table1)
    assert spread == {"acoustic_BBF_s1": {"corr_frame": 0.01, "corr_time": 0.02, "rmse": 0.03}}
