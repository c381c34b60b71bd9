"""Benchmark of the synthesis command: speed on a 4 s utterance, peak memory on a long recording.

Model: real size, random weights -- a BBF network of width 262 on the 40 acoustic inputs
(599,472 parameters, as in paper 4.2; input statistics from the utterance itself so the inputs
are standardised as in use), and an AAM (8 + 8 components) built on 30 frames of
:func:`talkinghead.simulated.warped_photos.warped_photos` at 320x256. Audio: CMU ARCTIC
``arctic_a0007`` (the pysptk sample, 4.0 s), resampled to 44.1 kHz like the training corpora,
read from a WAV file.

Measured per run: reading the file, features, network, AAM decoding of every frame straight
into I420 (time spent producing frames) and encoding (H.264 x264 ``ultrafast`` at constant QP
23 + AAC through ffmpeg, the rest of the video writing). One thread in this process
(OMP/MKL/torch); ffmpeg runs as a child process with ``-threads 1``, so the work uses two
single-threaded processes: the script reports wall time, CPU time of both (user + sys, the
one-core cost) and wall time with the whole run pinned to one core, at the network's 60 fps and
at 30 fps (``--fps 30``). Best, median and spread (interquartile range / median) of
``--repeats`` runs (the machine may be shared; 15 by default: issue 30 asks for a median stable
to 5 % between two invocations on a quiet host -- compare two invocations' medians, the spread
column says how noisy each was). Each run is preceded by its own machine reference (median of
3), and each part is also given as the median over runs of part / that run's reference: this
VM's host changes its speed by a third within minutes, which moves the seconds between two
invocations but cancels in the ratio. Then decoding and encoding alone, and the encoder
settings side by side.

Start-up: a fresh process imports the package (torch, scipy, cv2), loads the bundle and
synthesises twice; start-up = interpreter start and exit (the process's wall time less what it
timed itself) + imports + bundle load + the first call's extra time over the second (numba's import
and first cache load, most of it, and the decoder's tables), its own row.

Before / after: ``--baseline SRC`` (the ``src`` folder of another tree, e.g. an older commit
from ``git archive``) runs the pinned 60 fps synthesis in fresh processes, alternating between
that tree and this one (``--rounds`` pairs of ``--ab-repeats`` runs each, the same bundle and
audio), and prints the medians of both and their ratio per part: less sensitive to the host's
load than absolute figures (on a busy host read the CPU row; wall times there include waiting
for the core).

Long input: ``--long-minutes`` (default 10) of speech (the utterance repeated with pauses) goes
through the command line in a fresh process; its peak resident memory (``ru_maxrss``) is
reported (about 300 MB of it is the interpreter with torch, menpo and cv2 loaded).

The machine-speed reference printed first (SWIPE' on the utterance) lets figures from a busy
and a quiet machine be compared: this VM's host ran it in 38 ms when quiet and 83 ms when busy,
and everything below scales with it.

Run: ``.venv/bin/python benchmarks/bench_synthesize.py [--repeats 15] [--long-minutes 10]
[--baseline OLD/src]``
"""

from __future__ import annotations

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

from talkinghead import numerics  # noqa: E402

numerics.pin_environment()  # as the command line does (TALKINGHEAD_NUMERIC_PIN=off: not)

import argparse  # noqa: E402
import json  # noqa: E402
import resource  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import torch  # noqa: E402
import yaml  # noqa: E402

warnings.simplefilter("ignore")
torch.set_num_threads(1)

from talkinghead import aam, acoustic  # noqa: E402
from talkinghead.audio import load_audio, resample, write_wav  # noqa: E402
from talkinghead.bundle import load_bundle, write_bundle  # noqa: E402
from talkinghead.frames import frame_count, frame_times  # noqa: E402
from talkinghead.models import build_model, count_parameters  # noqa: E402
from talkinghead.simulated.warped_photos import warped_photos  # noqa: E402
from talkinghead.synthesize import synthesize  # noqa: E402
from talkinghead.training import NormStats  # noqa: E402

SR = 44100
FPS = 60.0
SETTINGS = {"window_s": 0.0333333}
#: frames, as the workflow trains the causal network (``train.causal.input_delay``)
CAUSAL_INPUT_DELAY = int(
    yaml.safe_load((Path(__file__).resolve().parents[1] / "config" / "config.yaml").read_text())[
        "train"
    ]["causal"]["input_delay"]
)


def make_bundle(
    folder: Path,
    signal: np.ndarray,
    variant: str = "paper",
    input_delay: int = CAUSAL_INPUT_DELAY,
) -> Path:
    """Real-size random-weight networks (BBF 262, causal UUF 262 reading its input
    ``input_delay`` frames late: by default the workflow's delay) and a 320x256 AAM;
    ``variant``: the acoustic feature set (paper or robust)."""
    settings = dict(SETTINGS, variant=variant)
    frames, shapes = warped_photos(30, frame_size=(256, 320), seed=0)
    face = aam.build_aam(frames, shapes, n_shape=8, n_appearance=8)
    n = frame_count(signal.size, SR, FPS, rounding="ceil")
    feats = acoustic.acoustic_features(signal, SR, frame_times(n, FPS), **settings)
    meta = {
        "input": "acoustic",
        "input_stats": NormStats(feats.mean(0).astype(float), feats.std(0).astype(float) + 1e-3),
        "code_stats": NormStats(np.zeros(16), np.full(16, 0.5)),
        "features": settings,
        "fps": FPS,
        "n_shape": face.n_shape,
    }
    bbf = build_model("BBF", 40, 262, 16, seed=0)
    uuf = build_model("UUF", 40, 262, 16, seed=1, input_delay=input_delay)
    print(
        f"model: BBF width 262 ({count_parameters(bbf):,} parameters), causal UUF width 262 "
        f"({count_parameters(uuf):,}); AAM {face.n_shape}+{face.n_appearance} components, "
        f"frames {face.frame_size[1]}x{face.frame_size[0]}; {variant} features"
    )
    return write_bundle(folder, (bbf, meta), face, (uuf, dict(meta)), sample_rate=SR)


def reference_ms(speech: np.ndarray, sr: int, repeats: int = 7) -> float:
    """A machine-speed gauge to read the other figures by: SPTK's SWIPE' on the 4 s utterance
    at its own 16 kHz, median of ``repeats``, in ms (about 38 ms on a quiet core of the
    development VM, 83 ms when its host was busy; every figure here scales with it)."""
    import pysptk

    x = np.asarray(speech, np.float64)
    spent = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        pysptk.swipe(x, sr, int(0.005 * sr), min=60.0, max=400.0, otype="f0")
        spent.append(time.perf_counter() - t0)
    return 1000.0 * float(np.median(spent))


def machine_reference(repeats: int = 7) -> float:
    """:func:`reference_ms` on the pysptk sample at its own rate."""
    import pysptk

    speech, sr = load_audio(pysptk.util.example_audio_file())
    return reference_ms(speech, sr, repeats)


def load_utterance() -> tuple[np.ndarray, float]:
    """Print the machine's state and speed reference; return the utterance at :data:`SR` and
    the reference (ms)."""
    import pysptk

    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} at start")
    ref = machine_reference()
    print(f"machine speed reference (SWIPE' on the 4 s utterance, median of 7): {ref:.1f} ms")
    speech, sr = load_audio(pysptk.util.example_audio_file())
    return resample(speech, sr, SR), ref


def cpu_seconds() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def timed_runs(wav: Path, bundle, out: Path, repeats: int, fps: float | None = None) -> list[dict]:
    """``repeats`` syntheses, each after its own machine reference (:func:`machine_reference`,
    median of 3, in ms: ``row["reference"]``), so that each run's parts can be read as
    multiples of the machine's speed at that moment, not at the start of the benchmark."""
    rows = []
    for _ in range(repeats):
        reference = machine_reference(repeats=3)
        c0, t0 = cpu_seconds(), time.perf_counter()
        result = synthesize(wav, bundle, video=out, fps=fps, progress=False)
        row = dict(result.timings)
        row["wall"] = time.perf_counter() - t0
        row["cpu"] = cpu_seconds() - c0
        row["reference"] = reference
        rows.append(row)
    return rows


KEYS = ("load", "features", "network", "decode", "encode", "wall", "cpu")


def spread(values) -> float:
    """Interquartile range over median (a fraction)."""
    q1, q2, q3 = np.percentile(values, [25, 50, 75])
    return float((q3 - q1) / q2) if q2 > 0 else 0.0


def report(label: str, rows: list[dict], duration: float) -> None:
    """Best / median / spread per part in seconds, then the median over runs of each part over
    its run's own machine reference (the figure to compare between invocations and machines:
    it follows the host's speed from run to run), real time."""
    refs = [r["reference"] for r in rows]
    print(
        f"\n{label} ({len(rows)} runs; seconds: best / median / spread (IQR/median); then the"
        f" median of each run's part over its own reference, and that ratio's spread)"
    )
    print(f"  reference {min(refs):7.1f} / {np.median(refs):7.1f} / {100 * spread(refs):4.1f} % ms")
    for k in KEYS:
        values = [r[k] for r in rows]
        ratios = [1000 * r[k] / r["reference"] for r in rows]
        med = np.median(values)
        print(
            f"  {k:<9} {min(values):7.3f} / {med:7.3f} / {100 * spread(values):4.1f} %"
            f"   = {np.median(ratios):5.2f} x reference ({100 * spread(ratios):4.1f} %)"
        )
    wall = float(np.median([r["wall"] for r in rows]))
    cpu = float(np.median([r["cpu"] for r in rows]))
    print(
        f"  => median wall {wall:.3f} s = {duration / wall:.1f}x real time; median CPU "
        f"{cpu:.3f} s = {duration / cpu:.1f}x real time on one core; best wall "
        f"{min(r['wall'] for r in rows):.3f} s (targets: 10x, < {duration / 10:.2f} s; "
        f"issue 30: 20x, < {duration / 20:.2f} s)"
    )


def encoder_presets(bundle, duration: float, signal: np.ndarray, folder: Path) -> None:
    """Encoding only, on frames decoded beforehand: the synthesis path (I420 frames, x264
    ultrafast at constant QP 23, AAC) against RGB frames, no audio, and the corpus quality."""
    from talkinghead.synthesize import speech_codes
    from talkinghead.video import write_video

    codes = speech_codes(bundle, signal, SR)
    # (RGB decoding is not warmed by the synthesis runs: a fresh checkout compiles it here)
    list(aam.iter_decode(bundle.aam, codes[:2]))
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


_STARTUP = """
import json, sys, time
t0 = time.perf_counter()
import torch
torch.set_num_threads(1)
from talkinghead.bundle import load_bundle
from talkinghead.synthesize import synthesize
t1 = time.perf_counter()
bundle = load_bundle(sys.argv[1])
t2 = time.perf_counter()
synthesize(sys.argv[2], bundle, video=sys.argv[3], progress=False)
t3 = time.perf_counter()
synthesize(sys.argv[2], bundle, video=sys.argv[3], progress=False)
t4 = time.perf_counter()
print(json.dumps({"imports": t1 - t0, "bundle": t2 - t1, "first": t3 - t2, "second": t4 - t3}))
"""

_PINNED = """
import json, os, resource, sys, time
import torch
torch.set_num_threads(1)
from talkinghead.bundle import load_bundle
from talkinghead.synthesize import synthesize
cpus = os.sched_getaffinity(0)
os.sched_setaffinity(0, {min(cpus)})
bundle = load_bundle(sys.argv[1])
synthesize(sys.argv[2], bundle, video=sys.argv[3], progress=False)
def cpu():
    a, b = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return a.ru_utime + a.ru_stime + b.ru_utime + b.ru_stime
rows = []
for _ in range(int(sys.argv[4])):
    c0, t0 = cpu(), time.perf_counter()
    result = synthesize(sys.argv[2], bundle, video=sys.argv[3], progress=False)
    row = dict(result.timings)
    row["wall"], row["cpu"] = time.perf_counter() - t0, cpu() - c0
    rows.append(row)
print(json.dumps(rows))
"""


def _child(snippet: str, src: Path, *args) -> object:
    """Run ``snippet`` in a fresh interpreter with ``src`` first on the path; its JSON line."""
    env = dict(os.environ, PYTHONPATH=str(src))
    cmd = [sys.executable, "-c", snippet, *map(str, args)]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if proc.returncode != 0:
        print(proc.stderr)
        raise SystemExit(f"child process on {src} failed")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def own_src() -> Path:
    import talkinghead

    return Path(talkinghead.__file__).resolve().parents[1]


def startup(bundle_dir: Path, wav: Path, folder: Path, ref_ms: float, repeats: int = 3) -> None:
    """Start-up of a fresh process (median of ``repeats``): imports, bundle, first call."""
    rows = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        row = _child(_STARTUP, own_src(), bundle_dir, wav, folder / "s.mp4")
        row["process"] = time.perf_counter() - t0
        rows.append(row)
    med = {k: float(np.median([r[k] for r in rows])) for k in rows[0]}
    interpreter = med["process"] - med["imports"] - med["bundle"] - med["first"] - med["second"]
    total = interpreter + med["imports"] + med["bundle"] + med["first"] - med["second"]
    print(
        f"\nstart-up of a fresh process (median of {repeats}; seconds): interpreter start and exit "
        f"{interpreter:.3f}, imports (torch, scipy, cv2) {med['imports']:.3f}, bundle "
        f"load {med['bundle']:.3f}, first call's extra time {med['first'] - med['second']:.3f} "
        f"(first {med['first']:.3f}, second {med['second']:.3f}) => start-up {total:.3f} s = "
        f"{1000 * total / ref_ms:.1f} x reference"
    )


def baseline_runs(
    base: Path, bundle_dir: Path, wav: Path, folder: Path, rounds: int, repeats: int
) -> None:
    """Interleaved before / after: fresh processes, pinned to one core, alternating trees."""
    trees = {"baseline": base.resolve(), "this": own_src()}
    rows: dict[str, list] = {k: [] for k in trees}
    for _ in range(rounds):
        for name, src in trees.items():
            rows[name] += _child(_PINNED, src, bundle_dir, wav, folder / "ab.mp4", repeats)
    print(
        f"\nbefore / after, interleaved ({rounds} rounds x {repeats} runs each, pinned to one "
        f"core, 60 fps; baseline {trees['baseline']}): median seconds, baseline / this"
    )
    for k in KEYS:
        old = float(np.median([r[k] for r in rows["baseline"]]))
        new = float(np.median([r[k] for r in rows["this"]]))
        print(f"  {k:<9} {old:7.3f} {new:7.3f}   ratio {old / new:5.2f}")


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
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--long-minutes", type=float, default=10.0, help="0 skips the long run")
    parser.add_argument("--features", choices=acoustic.VARIANTS, default="paper")
    parser.add_argument("--baseline", type=Path, help="src folder of a tree to compare with")
    parser.add_argument("--rounds", type=int, default=4, help="baseline / this pairs")
    parser.add_argument("--ab-repeats", type=int, default=5, help="runs per process")
    parser.add_argument("--skip-startup", action="store_true")
    args = parser.parse_args()
    signal, ref_ms = load_utterance()
    duration = signal.size / SR
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(scratch)
        bundle_dir = make_bundle(folder / "model", signal, args.features)
        bundle = load_bundle(bundle_dir)
        wav = folder / "utterance.wav"
        write_wav(wav, signal, SR)
        n_frames = frame_count(signal.size, SR, FPS, rounding="ceil")
        print(f"utterance: {duration:.2f} s, {n_frames} frames")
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
        if not args.skip_startup:
            startup(bundle_dir, wav, folder, ref_ms)
        if args.baseline is not None:
            baseline_runs(args.baseline, bundle_dir, wav, folder, args.rounds, args.ab_repeats)
        if args.long_minutes > 0:
            long_run(bundle_dir, signal, args.long_minutes, folder)
    print(
        f"\nload average at the end: {os.getloadavg()[0]:.1f}; machine speed reference at the "
        f"end: {machine_reference():.1f} ms"
    )


if __name__ == "__main__":
    main()
