"""The whole DAG end to end on the tiny config (config/tiny.yaml), then its report in Chromium."""

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from talkinghead import numerics, reference
from talkinghead.annotate.mapping import REGIONS
from talkinghead.savee import read_manifest

from .conftest import REPO, run_snakemake

R = "results/tiny"


def test_corpus_and_paired_frames(tiny_run):
    manifest = read_manifest(tiny_run / R / "manifest.tsv")
    assert len(manifest) == 9 and manifest["split"].value_counts().to_dict() == {
        "train": 6,
        "test": 2,
        "val": 1,
    }
    assert (manifest["fps"] == 60).all() and (manifest["sample_rate"] == 44100).all()
    root = tiny_run / R / "corpus"
    assert (root / "AudioVisualClip/SYN/a1.avi").is_file()
    assert (root / "AudioData/SYN/a01.wav").is_file()
    assert (root / "PhoneLabels/SYN/n03.lab").is_file()
    log = (tiny_run / R / "logs/ingest.log").read_text()
    assert f"{manifest['n_frames'].sum()} paired frames in total" in log


def test_oracle_budget_and_voice_profile(tiny_run):
    from talkinghead.oracle import DRIVERS, ORACLES

    shares = pd.read_csv(tiny_run / R / "oracle/budget.tsv", sep="\t")
    assert list(shares["driver"]) == [*DRIVERS, "sum"]
    ceilings = pd.read_csv(tiny_run / R / "oracle/ceilings.tsv", sep="\t")
    assert set(ceilings["oracle"]) == set(ORACLES) and set(ceilings["clips"]) == {"test", "all"}
    assert (tiny_run / R / "oracle/budget.png").stat().st_size > 0
    profile = pd.read_csv(tiny_run / R / "oracle/voice_profile.tsv", sep="\t")
    assert profile["emotion"].iloc[0] == "neutral" and len(profile) == 7


def test_driver_account_covers_every_network_and_oracle(tiny_run):
    from talkinghead.oracle import ACCOUNT_DRIVERS

    account = pd.read_csv(tiny_run / R / "oracle/driver_account.tsv", sep="\t")
    assert list(dict.fromkeys(account["driver"])) == list(ACCOUNT_DRIVERS)
    predictors = set(account["predictor"])
    assert {"acoustic BBF", "phonetic BBF", "oracle voice_all"} <= predictors
    assert np.isfinite(account["recovered"]).all()
    recovered = account.set_index(["predictor", "driver"])["recovered"]
    assert recovered["oracle voice_all", "voice_head"] > 0.5  # it is handed the voice's head
    assert abs(recovered["oracle phones_label", "voice_head"]) < 0.3  # and this one is not
    assert (tiny_run / R / "oracle/driver_account.png").stat().st_size > 0


def test_every_frame_has_features_and_a_code(tiny_run):
    manifest = read_manifest(tiny_run / R / "manifest.tsv")
    phones = (tiny_run / R / "features/phones.txt").read_text().split()
    for row in manifest.itertuples():
        acoustic = np.load(tiny_run / R / f"features/acoustic/{row.clip}.npy")
        phonetic = np.load(tiny_run / R / f"features/phonetic/{row.clip}.npy")
        with np.load(tiny_run / R / f"codes/{row.clip}.npz") as fit:
            codes, status = fit["codes"], fit["status"]
        assert acoustic.shape == (row.n_frames, 40) and np.isfinite(acoustic).all()
        assert phonetic.shape == (row.n_frames, 3 * len(phones) + 3 + 7)
        assert codes.shape == (row.n_frames, 16) and len(status) == row.n_frames
    accuracy = pd.read_csv(tiny_run / R / "aam/accuracy.tsv", sep="\t").set_index("metric")
    err = accuracy.loc["landmark error median (fraction of inter-ocular distance)", "value"]
    assert 0 < err < 0.1  # the encoder tracks the simulated face
    failures = pd.read_csv(tiny_run / R / "aam/failures.tsv", sep="\t")
    n_failed = accuracy.loc["frames failed", "value"]
    assert len(failures) == n_failed
    # the simulated annotator's annotations against the true landmarks (about 1 % of the IOD)
    annotated = pd.read_csv(tiny_run / R / "landmarks/accuracy.tsv", sep="\t")
    assert list(annotated["region"]) == ["overall", *REGIONS]
    assert set(annotated["source"]) == {"manual"}
    n_annotated = len(np.load(tiny_run / R / "landmarks/annotations.npz")["frames"])
    assert (annotated["frames"] == n_annotated).all()
    assert 0.1 < annotated.set_index("region").loc["overall", "median_pct_iod"] < 5


def test_table1_and_figures(tiny_run):
    table = pd.read_csv(tiny_run / R / "evaluate/table1.csv")
    six = table[
        table["input"].isin(["acoustic", "phonetic"]) & table["arch"].isin(["FBF", "BFF", "BBF"])
    ]
    assert len(six) == 6 and (six["n_seeds"] == 1).all()  # tiny: seeds [0]
    for score in ("corr_frame", "corr_time"):
        assert six[score].between(-1, 1).all()
        assert (six[f"{score}_ci_low"] <= six[score]).all()
        assert (six[score] <= six[f"{score}_ci_high"]).all()
        np.testing.assert_allclose(six[score], six[f"{score}_s0"])  # every seed's value kept
    assert (six["parameters"] > 0).all()
    rows = set(zip(table["input"], table["arch"], strict=True))
    assert {("ceiling", "AAM fit"), ("label_only", "mean code"), ("phones", "BBF")} <= rows
    assert {("realistic", a) for a in ("FBF", "BFF", "BBF")} <= rows
    assert "UUF" in set(table["arch"])
    label_only = table.set_index("input").loc["label_only"]
    assert label_only["corr_time"] == 0.0  # constant over each clip
    # the causal network's streaming look-ahead: 83.3 ms of features less its 2-frame delay
    lookahead = table[table["input"] == "acoustic"].set_index("arch")["lookahead_ms"]
    assert lookahead["UUF"] == pytest.approx(1000 * (4 / 60 + 1 / 60 - 2 / 60), abs=0.5)
    assert six["lookahead_ms"].isna().all()
    assert set(six["paper_corr"].round(5)) >= {0.38857, 0.17053}
    diffs = pd.read_csv(tiny_run / R / "evaluate/differences.csv")
    assert set(diffs["finding"]) >= {"speech_beats_phonemes", "bbf_best", "speech_beats_realistic"}
    assert set(diffs["verdict"]) <= {"holds", "reversed", "not resolved"}
    findings = json.loads((tiny_run / R / "evaluate/findings.json").read_text())
    assert findings["corpus"] == "tiny" and findings["headline"] == "corr_time"
    assert set(findings["readings"]) == {"corr_frame", "corr_time"}
    assert findings["bbf_best"] in ("holds", "reversed", "not resolved")
    assert "Verdicts on the paper's findings" in (tiny_run / R / "evaluate/table1.md").read_text()
    dims = pd.read_csv(tiny_run / R / "evaluate/corr_per_dimension.csv")
    assert {"corr_time_d16", "corr_frame_shape", "corr_time_appearance"} <= set(dims.columns)
    realistic = pd.read_csv(tiny_run / R / "evaluate/realistic_inputs.tsv", sep="\t")
    assert len(realistic) == 2 and realistic["included"].all()
    comparison = (tiny_run / R / "reference/comparison.md").read_text()
    assert "no reference for this corpus" in comparison
    for png in [
        "evaluate/corr_bars.png",
        "evaluate/corr_per_emotion.png",
        "evaluate/corr_per_dimension.png",
        "evaluate/trajectories.png",
        "stimuli/fig4_every20.png",
        "stimuli/fig5_every5.png",
        "aam/modes.png",
        "aam/reconstruction.png",
        "train/lr_acoustic.png",
        "questionnaire/screenshot.png",
        "questionnaire/fig6_emotion.png",
    ]:
        assert (tiny_run / R / png).read_bytes()[:4] == b"\x89PNG", png


def test_study_is_blinded_and_has_no_answers_yet(tiny_run):
    study = tiny_run / R / "study"
    assert (study / "index.html").is_file() and not (study / "key.json").exists()
    design = json.loads((study / "design.json").read_text())
    text = json.dumps(design) + (study / "index.html").read_text()
    assert "proposed" not in text and "phoneme" not in text.replace("phoneme-", "")
    results = json.loads((tiny_run / R / "questionnaire/results.json").read_text())
    assert results["status"] == "no answers yet"


def test_training_rerun_gives_the_same_numbers(tiny_run, tmp_path):
    target = f"{R}/train/acoustic_BBF_s0.pt"
    before = dict(np.load(tiny_run / R / "predictions/acoustic_BBF_s0.npz"))
    proc = run_snakemake(
        tiny_run, "--cores", "1", "--force", target, configfile=REPO / "config/tiny.yaml"
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    after = dict(np.load(tiny_run / R / "predictions/acoustic_BBF_s0.npz"))
    assert before.keys() == after.keys()
    for clip in before:
        np.testing.assert_array_equal(before[clip], after[clip])


@pytest.mark.browser
def test_report_opens_in_chromium(tiny_run):
    if not Path("/usr/bin/chromium").exists():
        pytest.skip("Debian's chromium is not installed (envs/apt.txt)")
    proc = run_snakemake(
        tiny_run, "--report", "report.html", configfile=REPO / "config/tiny.yaml", timeout=600
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    from playwright.sync_api import sync_playwright

    args = ["--no-sandbox", "--disable-gpu", "--disable-background-networking"]
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path="/usr/bin/chromium", args=args)
        page = browser.new_page(viewport={"width": 1200, "height": 900})
        page.goto((tiny_run / "report.html").as_uri())
        page.wait_for_timeout(1500)
        body = page.inner_text("body")
        assert "simulated speaker" in body
        page.get_by_text("5. Evaluation").first.click()
        page.wait_for_timeout(800)
        body = page.inner_text("body")
        assert "table1.csv" in body and "corr_bars.png" in body
        shot = tiny_run / "report.png"
        page.screenshot(path=str(shot), full_page=False)
        browser.close()
    assert shot.read_bytes()[:4] == b"\x89PNG"
    keep = Path(REPO / "results" / "test-artifacts")
    keep.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(shot, keep / "report.png")


def test_reference_snapshot_is_written_from_the_run(tiny_run):
    proc = run_snakemake(
        tiny_run, "--cores", "1", "reference_snapshot", configfile=REPO / "config/tiny.yaml"
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    written = reference.read_reference(tiny_run / "reference/tiny.json")
    ours = reference.read_reference(tiny_run / R / "reference/snapshot.json")
    assert written["corpus"] == "tiny" and reference.compare(written, ours)["status"] == "same"
    assert set(written["stages"]) == {"corpus_audio", "corpus_landmarks", "features_acoustic",
                                      "features_phonetic", "codes", "predictions"}  # fmt: skip
    assert len(written["stages"]["codes"]) == 9 and written["table1"]
    if numerics.pin_possible() and numerics.pin_wanted():  # the jobs ran with the pin
        assert written["numerics"]["pin"] == numerics.BASELINE
        assert written["numerics"]["environment"] == numerics.PIN
    comparison = json.loads((tiny_run / R / "reference/comparison.json").read_text())
    assert comparison["numerics"] is None or "numeric paths" in comparison["summary"]
    (tiny_run / "reference/tiny.json").unlink()


def test_export_frames_for_annotation(tiny_run):
    proc = run_snakemake(
        tiny_run, "--cores", "1", "export_annotation_frames", configfile=REPO / "config/tiny.yaml"
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    listing = pd.read_csv(tiny_run / R / "to_annotate/frames.tsv", sep="\t")
    assert len(listing) == 10 and listing[["clip", "frame"]].drop_duplicates().shape[0] == 10
    split = pd.read_csv(tiny_run / R / "split.tsv", sep="\t").set_index("clip")["split"]
    assert (listing["clip"].map(split) == "train").all()
    for name in listing["image"]:
        assert (tiny_run / R / "to_annotate/images" / name).read_bytes()[:4] == b"\x89PNG"


def test_exported_bundle_is_data_only_with_the_corpus_rates(tiny_run):
    from talkinghead.bundle import load_bundle

    folder = tiny_run / R / "model"
    assert sorted(p.name for p in folder.iterdir()) == [
        "aam.npz",
        "causal.pt",
        "controls.npz",
        "model.json",
        "network.pt",
    ]
    bundle = load_bundle(folder)  # SHA-256 of each file checked
    assert "neutral" in bundle.controls["emotions"]  # the emotion override has its codes
    manifest = read_manifest(tiny_run / R / "manifest.tsv")
    assert bundle.sample_rate == int(manifest["sample_rate"].iloc[0]) and bundle.fps == 60.0
    for meta in (bundle.network_meta, bundle.causal_meta):  # what the manifest is checked by
        assert meta["sample_rate"] == bundle.sample_rate and meta["fps"] == bundle.fps
    assert (tiny_run / R / "aam/model.npz").is_file()


def test_exported_model_is_robust_and_never_heard_augmented_test_clips(tiny_run):
    """Issue 16: the bundle's networks read the robust features; only training clips have
    augmented renditions, and the rendition table names each session's drawn voice and path."""
    from talkinghead.bundle import load_bundle

    bundle = load_bundle(tiny_run / R / "model")
    assert bundle.manifest["network_name"].startswith("robust_")
    assert bundle.features["variant"] == "robust"
    assert bundle.causal_meta["features"]["variant"] == "robust"
    split = pd.read_csv(tiny_run / R / "split.tsv", sep="\t").set_index("clip")["split"]
    augmented = {p.stem for p in (tiny_run / R / "features/robust_aug/1").glob("*.npy")}
    assert augmented == set(split[split == "train"].index)
    table = pd.read_csv(tiny_run / R / "features/robust_aug/renditions.tsv", sep="\t")
    assert set(",".join(table["clips"]).split(",")) == augmented
