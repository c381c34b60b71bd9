"""Shared fixtures: a tiny SAVEE-shaped tree written with the bundled ffmpeg."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")

REPO = Path(__file__).resolve().parents[1]


def write_tiny_clip(
    root: Path,
    speaker: str,
    clip: str,
    n_frames: int = 20,
    fps: float = 60.0,
    size: tuple[int, int] = (64, 48),
    sr: int = 44100,
    audio_frames: int | None = None,
    nested: bool = False,
    separate_wav: bool = True,
) -> None:
    """Write ``AudioVisualClip/<spk>/<clip>.avi`` (and ``AudioData/<spk>/<emo><nn>.wav``)."""
    from talkinghead.audio import write_wav
    from talkinghead.savee import parse_clip_id
    from talkinghead.video import write_video

    name = parse_clip_id(clip)
    rng = np.random.default_rng(sum(map(ord, clip)))
    width, height = size
    frames = np.zeros((n_frames, height, width, 3), np.uint8)
    for i in range(n_frames):
        frames[i, :, :, 0] = 40 + 8 * i  # a brightness ramp tells frames apart
        frames[i, 10:20, 10:20, 1] = 200
    n_aud = n_frames if audio_frames is None else audio_frames
    t = np.arange(int(round(n_aud / fps * sr))) / sr
    signal = (0.3 * np.sin(2 * np.pi * 150 * t) + 0.01 * rng.standard_normal(t.size)).astype(
        np.float32
    )
    kind = Path("AudioVisualClip") / ("AudioVisualClip" if nested else "")
    write_video(root / kind / speaker / f"{clip}.avi", frames, fps, audio=(signal, sr))
    if separate_wav:
        write_wav(root / "AudioData" / speaker / f"{name.audio_stem}.wav", signal, sr)


@pytest.fixture
def tiny_savee(tmp_path: Path) -> Path:
    """A SAVEE-layout tree, speaker DC: two clips of each emotion, four neutral."""
    root = tmp_path / "savee"
    for emo in ("a", "d", "f", "h", "sa", "su"):
        for n in (1, 2):
            write_tiny_clip(root, "DC", f"{emo}{n}", n_frames=12 + n)
    for n in (1, 2, 3, 4):
        write_tiny_clip(root, "DC", f"n{n}", n_frames=14, audio_frames=12)
    return root


SNAKEMAKE = str(Path(sys.executable).with_name("snakemake"))


def run_snakemake(workdir: Path, *args: str, configfile: Path | None = None, timeout=1500):
    """Run the repository's workflow in ``workdir`` (a subprocess, output captured)."""
    import subprocess

    cmd = [SNAKEMAKE, *args, "--snakefile", str(REPO / "Snakefile"), "--directory", str(workdir)]
    if configfile is not None:
        cmd += ["--configfile", str(configfile)]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=workdir, timeout=timeout)


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory) -> Path:
    """The whole DAG on config/tiny.yaml, once per test session; returns the work directory."""
    work = tmp_path_factory.mktemp("tiny_run")
    proc = run_snakemake(work, "--cores", "2", configfile=REPO / "config" / "tiny.yaml")
    (work / "snakemake.out").write_text(proc.stdout + proc.stderr)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-6000:]
    return work
