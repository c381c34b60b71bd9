"""End to end through the first stage on a tiny SAVEE-layout tree (the real-SAVEE code path)."""

import numpy as np
import pandas as pd
import yaml

from talkinghead.frames import load_paired

from .conftest import REPO, run_snakemake


def test_savee_tree_to_paired_frames(tiny_savee, tmp_path):
    config = yaml.safe_load((REPO / "config" / "savee.yaml").read_text())
    config["corpus"].update(name="dc", root=str(tiny_savee), transcripts="")
    config["corpus"]["av_tolerance_frames"] = 2  # the n clips: audio 2 frames short
    config["split"] = {"seed": 0, "n_val": 2, "n_test": 2}
    cfg = tmp_path / "dc.yaml"
    cfg.write_text(yaml.safe_dump(config))
    work = tmp_path / "work"
    work.mkdir()
    frames = [f"results/dc/frames/{c}.npz" for c in ("a1", "n4", "su2")]
    proc = run_snakemake(work, "--cores", "2", "results/dc/manifest.tsv", *frames, configfile=cfg)
    assert proc.returncode == 0, proc.stderr[-3000:]
    manifest = pd.read_csv(work / "results/dc/manifest.tsv", sep="\t")
    assert len(manifest) == 16 and manifest["split"].value_counts()["train"] == 12
    assert (work / "results/dc/split.tsv").is_file()
    clip = load_paired(work / "results/dc/frames/n4.npz")
    assert clip.n_frames == 12 and clip.n_video == 14  # trimmed to the shorter audio
    assert clip.images.shape[1:] == (48, 64, 3) and np.isfinite(clip.audio_frames).all()
    logs = "".join(p.read_text() for p in (work / "results/dc/logs/split_frames").glob("g*.log"))
    assert "n4: 12 paired frames" in logs  # one job per group of clips, one line per clip
    assert list((work / "results/dc/benchmarks/split_frames").glob("g*.tsv"))


def test_bad_config_value_is_named(tiny_savee, tmp_path):
    config = yaml.safe_load((REPO / "config" / "savee.yaml").read_text())
    config["corpus"].update(root=str(tiny_savee))
    config["split"] = {"n_test": "six"}  # merged over the default split
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(yaml.safe_dump(config))
    proc = run_snakemake(tmp_path, "-n", configfile=cfg)
    assert proc.returncode != 0
    assert "'six' is not of type 'integer'" in proc.stderr + proc.stdout


def test_missing_corpus_root_is_named(tmp_path):
    config = yaml.safe_load((REPO / "config" / "savee.yaml").read_text())
    config["corpus"].update(root=str(tmp_path / "no_such_savee"))
    cfg = tmp_path / "missing.yaml"
    cfg.write_text(yaml.safe_dump(config))
    proc = run_snakemake(tmp_path, "-n", configfile=cfg)
    assert proc.returncode != 0
    assert "corpus root not found" in proc.stderr + proc.stdout


def test_clip_without_wav_uses_its_own_audio(tiny_savee, tmp_path):
    """A clip with no AudioData .wav: the DAG still builds (its video's audio track is used)."""
    (tiny_savee / "AudioData" / "DC" / "a01.wav").unlink()
    config = yaml.safe_load((REPO / "config" / "savee.yaml").read_text())
    config["corpus"].update(name="dc", root=str(tiny_savee), transcripts="")
    config["split"] = {"seed": 0, "n_val": 2, "n_test": 2}
    config["aam"] = {"n_shape": 1, "n_appearance": 1}  # (no annotations here)
    cfg = tmp_path / "dc.yaml"
    cfg.write_text(yaml.safe_dump(config))
    proc = run_snakemake(tmp_path, "-n", "results/dc/frames/a1.npz", configfile=cfg)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-3000:]
    assert "split_frames" in proc.stdout
