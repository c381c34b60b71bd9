"""Benchmark of the synthesis command: speed on a 4 s utterance, peak memory on a long recording.

Model: real size, random weights -- a BBF network of width 262 on the 40 acoustic inputs
(599,472 parameters, as in paper 4.2; input statistics from the utterance itself so the inputs
are standardised as in use), and an AAM (8 + 8 components) built on 30 frames of
:func:`talkinghead.simulated.test_faces.test_faces` at 320x256. Audio: CMU ARCTIC
``arctic_a0007`` (the pysptk sample, 4.0 s), resampled to 44.1 kHz like the training corpora,
read from a WAV file.

Measured per run: reading the file, features, network, AAM decoding of every frame straight
into I420 (time spent producing frames) and encoding (H.264 x264 ``ultrafast`` at constant QP
23 + AAC through ffmpeg, the rest of the video writing). One thread in this process
(OMP/MKL/torch); ffmpeg runs as a child process with ``-threads 1``, so the work uses two
single-threaded processes: the script reports wall time, CPU time of both (user + sys, the
one-core cost) and wall time with the whole run pinned to one core, at the network's 60 fps and
at 30 fps (``--fps 30``). Best and median of ``--repeats`` runs (the machine may be shared).
Then decoding and encoding alone, and the encoder settings side by side.

Long input: ``--long-minutes`` (default 10) of speech (the utterance repeated with pauses) goes
through the command line in a fresh process; its peak resident memory (``ru_maxrss``) is
reported (about 300 MB of it is the interpreter with torch, menpo and cv2 loaded).

The machine-speed reference printed first (SWIPE' on the utterance) lets figures from a busy
and a quiet machine be compared: this VM's host ran it in 38 ms when quiet and 83 ms when busy,
and everything below scales with it.

Run: ``.venv/bin/python benchmarks/bench_synthesize.py [--repeats 5] [--long-minutes 10]``
"""

from __future__ import annotations

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import resource  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import torch  # noqa: E402

warnings.simplefilter("ignore")
torch.set_num_threads(1)

from talkinghead import aam, acoustic  # noqa: E402
from talkinghead.audio import load_audio, resample, write_wav  # noqa: E402
from talkinghead.bundle import load_bundle, write_bundle  # noqa: E402
from talkinghead.models import build_model, count_parameters  # noqa: E402
from talkinghead.simulated.test_faces import test_faces  # noqa: E402
from talkinghead.synthesize import synthesize  # noqa: E402
from talkinghead.training import NormStats  # noqa: E402

SR = 44100
FPS = 60.0
SETTINGS = {"window_s": 0.0333333}
CAUSAL_INPUT_DELAY = 2  # frames, as the workflow trains the causal network (config/config.yaml)


def make_bundle(folder: Path, signal: np.ndarray, variant: str = "paper") -> Path:
    """Real-size random-weight networks (BBF 262, causal UUF 262 with the workflow's input
    delay) and a 320x256 AAM; ``variant``: the acoustic feature set (paper or robust)."""
    settings = dict(SETTINGS, variant=variant)
    frames, shapes = test_faces(30, frame_size=(256, 320), seed=0)
    face = aam.build_aam(frames, shapes, n_shape=8, n_appearance=8)
    n = acoustic.n_frames_for(signal.size, SR, FPS)
    feats = acoustic.acoustic_features(signal, SR, acoustic.frame_times_for(n, FPS), **settings)
    meta = {
        "input": "acoustic",
        "input_stats": NormStats(feats.mean(0).astype(float), feats.std(0).astype(float) + 1e-3),
        "code_stats": NormStats(np.zeros(16), np.full(16, 0.5)),
        "features": settings,
        "fps": FPS,
    }
    bbf = build_model("BBF", 40, 262, 16, seed=0)
    uuf = build_model("UUF", 40, 262, 16, seed=1, input_delay=CAUSAL_INPUT_DELAY)
    print(
        f"model: BBF width 262 ({count_parameters(bbf):,} parameters), causal UUF width 262 "
        f"({count_parameters(uuf):,}); AAM {face.n_shape}+{face.n_appearance} components, "
        f"frames {face.frame_size[1]}x{face.frame_size[0]}; {variant} features"
    )
    return write_bundle(folder, (bbf, meta), face, (uuf, dict(meta)), sample_rate=SR)


def reference_ms(speech: np.ndarray, sr: int) -> float:
    """A machine-speed gauge to read the other figures by: SPTK's SWIPE' on the 4 s utterance
    at its own 16 kHz, best of 3, in ms (about 38 ms on a quiet core of the development VM, 83 ms
    when its host was busy; every figure here scales with it)."""
    import pysptk

    x = np.asarray(speech, np.float64)
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        pysptk.swipe(x, sr, int(0.005 * sr), min=60.0, max=400.0, otype="f0")
        best = min(best, time.perf_counter() - t0)
    return 1000.0 * best


def load_utterance() -> np.ndarray:
    """Print the machine's state and speed reference; return the utterance at :data:`SR`."""
    import pysptk

    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} at start")
    speech, sr = load_audio(pysptk.util.example_audio_file())
    print(
        f"machine speed reference (SWIPE' on the 4 s utterance): {reference_ms(speech, sr):.1f} ms"
    )
    return resample(speech, sr, SR)


def cpu_seconds() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def timed_runs(wav: Path, bundle, out: Path, repeats: int, fps: float | None = None) -> list[dict]:
    rows = []
    for _ in range(repeats):
        c0, t0 = cpu_seconds(), time.perf_counter()
        result = synthesize(wav, bundle, video=out, fps=fps, progress=False)
        row = dict(result.timings)
        row["wall"] = time.perf_counter() - t0
        row["cpu"] = cpu_seconds() - c0
        rows.append(row)
    return rows


def report(label: str, rows: list[dict], duration: float) -> None:
    keys = ("load", "features", "network", "decode", "encode", "wall", "cpu")
    best = {k: min(r[k] for r in rows) for k in keys}
    median = {k: float(np.median([r[k] for r in rows])) for k in keys}
    print(f"\n{label} ({len(rows)} runs; best / median, seconds)")
    for k in keys:
        print(f"  {k:<9} {best[k]:7.3f} / {median[k]:7.3f}")
    print(
        f"  => best wall {best['wall']:.3f} s = {duration / best['wall']:.1f}x real time; "
        f"CPU {best['cpu']:.3f} s = {duration / best['cpu']:.1f}x real time on one core "
        f"(target: 10x, < {duration / 10:.2f} s)"
    )


def encoder_presets(bundle, duration: float, signal: np.ndarray, folder: Path) -> None:
    """Encoding only, on frames decoded beforehand: the synthesis path (I420 frames, x264
    ultrafast at constant QP 23, AAC) against RGB frames, no audio, and the corpus quality."""
    from talkinghead.synthesize import speech_codes
    from talkinghead.video import write_video

    codes = speech_codes(bundle, signal, SR)
    t0 = time.perf_counter()
    i420 = list(aam.iter_decode(bundle.aam, codes, pixel_format="yuv420p"))
    decode_i420 = time.perf_counter() - t0
    t0 = time.perf_counter()
    rgb = list(aam.iter_decode(bundle.aam, codes))
    decode_rgb = time.perf_counter() - t0
    print(
        f"\ndecoding only, {len(i420)} frames 320x256: I420 {decode_i420:.3f} s "
        f"({len(i420) / decode_i420:.0f} frames/s), RGB {decode_rgb:.3f} s "
        f"({len(rgb) / decode_rgb:.0f} frames/s)"
    )
    print("encoding only (python + ffmpeg CPU seconds, best of 3):")
    cases = (
        ("I420, fast (x264 ultrafast qp 23) + AAC [synthesis]", i420, "fast", True),
        ("I420, fast, no audio", i420, "fast", False),
        ("RGB, fast + AAC (ffmpeg converts the colours)", rgb, "fast", True),
        ("I420, high (x264 veryfast crf 18) + AAC [corpus, stimuli]", i420, "high", True),
    )
    for label, frames, quality, audio in cases:

        def encode(frames=frames, quality=quality, audio=audio):
            write_video(
                folder / "enc.mp4",
                iter(frames),
                FPS,
                audio=(signal, SR) if audio else None,
                quality=quality,
            )

        best = min(_cpu_clock(encode) for _ in range(3))
        print(f"  {label}: {best:.3f} s")


def _cpu_clock(fn) -> float:
    c0 = cpu_seconds()
    fn()
    return cpu_seconds() - c0


_LONG = """
import resource, sys, time
import torch
torch.set_num_threads(1)
from talkinghead.cli import main
t0 = time.perf_counter()
code = main(sys.argv[1:])
wall = time.perf_counter() - t0
own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(code, own, wall)
"""


def long_run(bundle_dir: Path, signal: np.ndarray, minutes: float, folder: Path) -> None:
    pause = np.zeros(SR // 2, np.float32)
    unit = np.concatenate([signal, pause])
    reps = int(np.ceil(minutes * 60 * SR / unit.size))
    long = np.tile(unit, reps)[: int(minutes * 60 * SR)]
    wav = folder / "long.wav"
    write_wav(wav, long, SR)
    del long
    out = folder / "long.mp4"
    cmd = [sys.executable, "-c", _LONG, "synthesize", str(wav), "-o", str(out)]
    cmd += ["--model", str(bundle_dir), "-q"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        print(proc.stderr)
        raise SystemExit("long run failed")
    code, own, wall = proc.stdout.split()
    from talkinghead.video import probe_video

    info = probe_video(out)
    print(
        f"\n{minutes:g}-minute recording ({wav.stat().st_size / 1e6:.0f} MB WAV, 44.1 kHz) -> "
        f"{info['n_frames']} frames {info['size'][0]}x{info['size'][1]}: "
        f"{float(wall):.1f} s ({minutes * 60 / float(wall):.1f}x real time); peak RSS of the "
        f"python process {int(own) / 1024:.0f} MB -- target < 1 GB"
    )
    # (ffmpeg's own ru_maxrss is not reported: Linux keeps the high-water mark across the
    # fork + exec, so it would show the python process's size at the time it started ffmpeg)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--long-minutes", type=float, default=10.0, help="0 skips the long run")
    parser.add_argument("--features", choices=acoustic.VARIANTS, default="paper")
    args = parser.parse_args()
    signal = load_utterance()
    duration = signal.size / SR
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(scratch)
        bundle_dir = make_bundle(folder / "model", signal, args.features)
        bundle = load_bundle(bundle_dir)
        wav = folder / "utterance.wav"
        write_wav(wav, signal, SR)
        print(f"utterance: {duration:.2f} s, {acoustic.n_frames_for(signal.size, SR, FPS)} frames")
        synthesize(wav, bundle, video=folder / "warm.mp4", progress=False)  # warm caches
        report(
            f"4 s utterance -> MP4 with sound at {FPS:g} fps (the network's rate, the default)",
            timed_runs(wav, bundle, folder / "o.mp4", args.repeats),
            duration,
        )
        if hasattr(os, "sched_setaffinity"):
            cpus = os.sched_getaffinity(0)
            os.sched_setaffinity(0, {min(cpus)})
            try:
                for fps in (FPS, 30.0):
                    rows = timed_runs(wav, bundle, folder / "p.mp4", args.repeats, fps)
                    report(
                        f"same at {fps:g} fps, whole run (python + ffmpeg) pinned to one core",
                        rows,
                        duration,
                    )
            finally:
                os.sched_setaffinity(0, cpus)
        encoder_presets(bundle, duration, signal, folder)
        if args.long_minutes > 0:
            long_run(bundle_dir, signal, args.long_minutes, folder)
    print(f"\nload average at the end: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
