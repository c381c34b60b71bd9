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


def shared_session_folder(tmp_path_factory, name: str) -> Path:
    """A folder made once per test run: under pytest-xdist (``make test``) one shared by every
    worker, beside their own base folders; without it, the session's own."""
    if os.environ.get("PYTEST_XDIST_WORKER") is None:
        return tmp_path_factory.mktemp(name)
    return tmp_path_factory.getbasetemp().parent / name


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory) -> Path:
    """The whole DAG on config/tiny.yaml, once per test run (the first worker to ask runs it,
    the others wait on its lock); returns the work directory."""
    from filelock import FileLock

    work = shared_session_folder(tmp_path_factory, "tiny_run")
    with FileLock(str(work) + ".lock"):
        done, failed = work / "snakemake.out", work / "snakemake.failed"
        if failed.exists():
            pytest.fail("the tiny run failed in another worker:\n" + failed.read_text()[-6000:])
        if not done.exists():
            work.mkdir(exist_ok=True)
            proc = run_snakemake(work, "--cores", "2", configfile=REPO / "config" / "tiny.yaml")
            output = proc.stdout + proc.stderr
            if proc.returncode != 0:
                failed.write_text(output)
                pytest.fail(output[-6000:])
            done.write_text(output)
    return work


# ---------------------------------------------------------------- the synthesis test bundle
# (test_synthesize, test_streaming, test_cli, test_hostile, test_robust_features)

SYNTH_SR = 16000  # the test bundle's sample rate, Hz
SYNTH_FPS = 60.0  # and frame rate
SYNTH_SETTINGS = {"window_s": 1 / 30}  # its acoustic settings
_SYNTH_CACHE: dict = {}


def _speechlike(rng: np.random.Generator, seconds: float, sr: int = SYNTH_SR) -> np.ndarray:
    """Bursts of harmonic 'voice' (random pitch and loudness) between stretches of silence."""
    out = np.zeros(int(seconds * sr), np.float32)
    pos = int(rng.uniform(0.05, 0.3) * sr)
    while pos < out.size:
        n = int(rng.uniform(0.15, 0.6) * sr)
        t = np.arange(n) / sr
        f0 = rng.uniform(90, 260) * (1 + 0.1 * np.sin(2 * np.pi * rng.uniform(1, 4) * t))
        phase = 2 * np.pi * np.cumsum(f0) / sr
        voice = sum(np.sin(k * phase) / k for k in range(1, 8))
        env = np.sin(np.pi * np.arange(n) / n) ** 0.5 * rng.uniform(0.05, 0.5)
        burst = (env * (voice + 0.1 * rng.standard_normal(n))).astype(np.float32)
        out[pos : pos + n] = burst[: out.size - pos]
        pos += n + int(rng.uniform(0.1, 0.5) * sr)
    return out


def _mouth_codes(face) -> tuple[np.ndarray, np.ndarray]:
    """Codes of the most closed and the most open mouth among the AAM's training shapes."""
    from talkinghead import aam
    from talkinghead.landmarks import mouth_opening

    frames, shapes = _SYNTH_CACHE["faces"]
    shape_codes = aam.shape_code_from_landmarks(face, shapes)
    opening = mouth_opening(shapes)
    closed = np.concatenate([shape_codes[np.argmin(opening)], np.zeros(face.n_appearance)])
    opened = np.concatenate([shape_codes[np.argmax(opening)], np.zeros(face.n_appearance)])
    return closed, opened


def _loudness_codes(features: np.ndarray, closed: np.ndarray, opened: np.ndarray) -> np.ndarray:
    """Target codes: closed mouth in silence, opening with the log energy (column 12)."""
    s = np.clip((features[:, 12] - 12.0) / 10.0, 0.0, 1.0)[:, None]
    return (closed + s * (opened - closed)).astype(np.float32)


def _make_synth_bundle(tmp_path_factory) -> dict:
    """Build (once per test session) the trained tiny bundle; returns paths and pieces."""
    if "info" in _SYNTH_CACHE:
        return _SYNTH_CACHE["info"]
    from talkinghead import aam, acoustic
    from talkinghead.bundle import write_bundle
    from talkinghead.frames import frame_count, frame_times
    from talkinghead.models import build_model
    from talkinghead.simulated.warped_photos import warped_photos
    from talkinghead.training import TrainConfig, fit_stats, train

    root = tmp_path_factory.mktemp("bundle")
    _SYNTH_CACHE["faces"] = warped_photos(24, frame_size=(96, 120), seed=0)
    face = aam.build_aam(*_SYNTH_CACHE["faces"], n_shape=8, n_appearance=8)
    closed, opened = _mouth_codes(face)
    rng = np.random.default_rng(0)
    xs, ys = [], []
    for _ in range(16):
        signal = _speechlike(rng, 2.0)
        n = frame_count(signal.size, SYNTH_SR, SYNTH_FPS, rounding="ceil")
        feats = acoustic.acoustic_features(
            signal, SYNTH_SR, frame_times(n, SYNTH_FPS), **SYNTH_SETTINGS
        )
        xs.append(feats)
        ys.append(_loudness_codes(feats, closed, opened))
    x_stats, y_stats = fit_stats(xs[:12]), fit_stats(ys[:12])
    tx, ty = [x_stats.apply(x) for x in xs], [y_stats.apply(y) for y in ys]
    config = TrainConfig(lr=0.01, max_epochs=60, patience=60, batch_size=4)
    nets = {}
    for arch in ("FBF", "UUF"):
        model = build_model(arch, 40, 16, 16, dropout=0.0, seed=0)
        train(model, tx[:12], ty[:12], tx[12:], ty[12:], config)
        nets[arch] = model

    def meta():
        return {
            "input": "acoustic",
            "input_stats": x_stats,
            "code_stats": y_stats,
            "features": dict(SYNTH_SETTINGS),
            "fps": SYNTH_FPS,
            "sample_rate": SYNTH_SR,
            "seed": 0,
            "n_shape": face.n_shape,
        }

    bundle = write_bundle(
        root / "model",
        (nets["FBF"], meta()),
        face,
        (nets["UUF"], meta()),
        corpus="test",
        network_name="acoustic_FBF_s0",
        corr=0.9,
        sample_rate=SYNTH_SR,
    )
    no_causal = write_bundle(
        root / "model_nocausal", (nets["FBF"], meta()), face, sample_rate=SYNTH_SR
    )
    _SYNTH_CACHE["info"] = {
        "bundle": bundle,
        "no_causal": no_causal,
        "closed": closed,
        "opened": opened,
        "face": face,
    }
    return _SYNTH_CACHE["info"]


@pytest.fixture(scope="session")
def speechlike():
    """``speechlike(rng, seconds, sr=16000)``: bursts of harmonic 'voice' (random pitch and
    loudness) between stretches of silence, ``(samples,)`` float32."""
    return _speechlike


@pytest.fixture(scope="session")
def synth_bundle(tmp_path_factory) -> dict:
    """The small trained model bundle of the synthesis tests (built once a session): paths
    ``bundle`` (FBF + causal UUF) and ``no_causal``, the AAM ``face`` and its ``closed`` and
    ``opened`` mouth codes; 16 kHz, 60 fps, window 1/30 s."""
    return _make_synth_bundle(tmp_path_factory)


@pytest.fixture(scope="module")
def bundle(synth_bundle):
    """:data:`synth_bundle`'s FBF + causal UUF bundle, loaded (once a test module)."""
    from talkinghead.bundle import load_bundle

    return load_bundle(synth_bundle["bundle"])


@pytest.fixture(scope="session")
def arctic_path() -> str:
    """CMU ARCTIC arctic_a0007 (16 kHz, about 4 s), a real recorded utterance shipped inside
    pysptk: the path of its wav."""
    import pysptk

    return pysptk.util.example_audio_file()


def default_config_with(*overlays: str) -> dict:
    """The shipped default config with ``config/<overlay>`` files merged over it, in order."""
    import yaml
    from snakemake.utils import update_config

    def load(name):
        return yaml.safe_load((REPO / "config" / name).read_text())

    config = load("config.yaml")
    for name in overlays:
        update_config(config, load(name))
    return config


@pytest.fixture
def tiny_config() -> dict:
    """The default config with the tiny one over it (a fresh copy per test)."""
    return default_config_with("tiny.yaml")
