"""SWIPE' by SPTK (``pysptk.swipe``) against :func:`talkinghead.swipe.swipe`: agreement and speed.

``agree``: both through :func:`talkinghead.pitch.f0_track` (the same resampling to 16 kHz),
``impl="sptk"`` against ``impl="numpy"``, per group of signals: frames exactly equal, voicing
agreement, the largest |difference| in cents on frames voiced in both, and the signals whose
tracks differ at all. Groups: the generated corpus's clips (``--corpus``: its
``corpus/AudioData`` wavs; at the features' scale and at the ground truth's 16-bit scale), real
speech (CMU ARCTIC ``arctic_a0007`` at 16 kHz, its 8 kHz telephone band, Debian's
``/usr/share/sounds/alsa`` prompts at 48 kHz), white noise, digital silence, a 440 Hz tone, and
short buffers like the live streamer's (0.05-0.5 s at random offsets into ARCTIC, seeded).

``speed``: median ms per call of both on 16 kHz ARCTIC cut (or tiled) to 0.05, 0.2, 1 and 4 s,
the two interleaved call by call (A/B/A/B) so that a shared machine's load falls on both; the
minima and the load average are printed beside. Pin it to one core:

    taskset -c 1 .venv/bin/python benchmarks/bench_f0.py speed [--repeats 41]
    .venv/bin/python benchmarks/bench_f0.py agree --corpus results/synthetic/corpus
"""

from __future__ import annotations

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import glob  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

warnings.simplefilter("ignore")

SR = 16000
HOP = 80
F0_MIN, F0_MAX = 60.0, 400.0
SPEED_DURATIONS_S = (0.05, 0.2, 1.0, 4.0)
SHORT_RANGE_S = (0.05, 0.5)


def compare(a: np.ndarray, b: np.ndarray) -> dict:
    """Frame counts of two F0 tracks (Hz, 0 unvoiced): equal, voicing agreeing, max |cents|."""
    both = (a > 0) & (b > 0)
    cents = 1200 * np.abs(np.log2(a[both] / b[both])) if both.any() else np.zeros(0)
    return {
        "frames": int(a.size),
        "equal": int(np.sum(a == b)),
        "voicing": int(np.sum((a > 0) == (b > 0))),
        "max_cents": float(cents.max()) if cents.size else 0.0,
        "same_len": a.size == b.size,
    }


def groups(corpus: Path | None, n_short: int, seed: int) -> dict[str, list]:
    """Group name -> list of ``(label, signal, sr, scale)``."""
    import pysptk
    from bench_pause_closure import telephone

    from talkinghead.audio import INT16_SCALE, load_audio

    out: dict[str, list] = {}
    if corpus is not None:
        wavs = sorted(glob.glob(str(corpus / "AudioData" / "**" / "*.wav"), recursive=True))
        clips = [(Path(p).name, *load_audio(p)) for p in wavs]
        out["corpus, features' scale"] = [(n, x, sr, 1.0) for n, x, sr in clips]
        out["corpus, 16-bit scale"] = [(n, x, sr, INT16_SCALE) for n, x, sr in clips]
    arctic, asr = load_audio(pysptk.util.example_audio_file())
    out["arctic 16k"] = [("arctic_a0007", arctic, asr, 1.0), ("16-bit", arctic, asr, INT16_SCALE)]
    tel, tsr = telephone(arctic, asr)
    out["arctic 8k telephone"] = [("tel", tel, tsr, 1.0), ("tel 16-bit", tel, tsr, INT16_SCALE)]
    alsa = sorted(glob.glob("/usr/share/sounds/alsa/*.wav"))
    out["alsa 48k"] = [(Path(p).name, *load_audio(p), s) for p in alsa for s in (1.0, INT16_SCALE)]
    rng = np.random.default_rng(seed)
    noise = (0.3 * rng.standard_normal(2 * SR)).astype(np.float32)
    t = np.arange(2 * SR) / SR
    out["white noise"] = [("noise", noise, SR, 1.0), ("noise 16-bit", noise, SR, INT16_SCALE)]
    out["silence"] = [("zeros", np.zeros(SR, np.float32), SR, 1.0)]
    tone = (0.5 * np.sin(2 * np.pi * 440 * t)).astype(np.float32)
    out["440 Hz tone"] = [("tone", tone, SR, 1.0), ("tone 16-bit", tone, SR, INT16_SCALE)]
    short = []
    for i in range(n_short):
        n = int(rng.uniform(*SHORT_RANGE_S) * asr)
        start = int(rng.integers(0, arctic.size - n))
        scale = INT16_SCALE if i % 2 else 1.0
        short.append((f"{start}+{n}", arctic[start : start + n], asr, scale))
    out["short arctic buffers"] = short
    return out


def agree(args: argparse.Namespace) -> None:
    from talkinghead.pitch import f0_track

    print(
        "group\tsignals\tframes\tequal\tvoicing agree\tmax |cents| (both voiced)\tsignals differing"
    )
    for name, items in groups(args.corpus, args.short, args.seed).items():
        tot = {"frames": 0, "equal": 0, "voicing": 0, "max_cents": 0.0}
        differ = []
        for label, x, sr, scale in items:
            a, _ = f0_track(x, sr, f0_min=F0_MIN, f0_max=F0_MAX, scale=scale, impl="sptk")
            b, _ = f0_track(x, sr, f0_min=F0_MIN, f0_max=F0_MAX, scale=scale, impl="numpy")
            c = compare(a, b)
            if not c["same_len"]:
                raise SystemExit(f"{name} {label}: track lengths differ ({a.size} vs {b.size})")
            for key in ("frames", "equal", "voicing"):
                tot[key] += c[key]
            tot["max_cents"] = max(tot["max_cents"], c["max_cents"])
            if c["equal"] != c["frames"]:
                idx = np.nonzero(a != b)[0]
                differ.append(
                    f"{label}: frames {idx[:5].tolist()} sptk {a[idx[:5]].round(3).tolist()} "
                    f"numpy {b[idx[:5]].round(3).tolist()}"
                )
        print(
            f"{name}\t{len(items)}\t{tot['frames']}\t{tot['equal']}\t"
            f"{100 * tot['voicing'] / max(tot['frames'], 1):.3f} %\t"
            f"{tot['max_cents']:.3f}\t{len(differ)}"
        )
        for line in differ[: args.show]:
            print(f"    {line}")


def speed(args: argparse.Namespace) -> None:
    import pysptk

    from talkinghead.audio import load_audio
    from talkinghead.swipe import swipe

    arctic, sr = load_audio(pysptk.util.example_audio_file())
    if sr != SR:
        raise SystemExit(f"arctic is at {sr} Hz, expected {SR}")
    x16 = np.asarray(arctic, np.float64)
    affinity = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else "?"
    print(f"cpus {affinity}, load before {os.getloadavg()}")
    t0 = time.perf_counter()
    swipe(x16[: SR // 10], SR, HOP, F0_MIN, F0_MAX)
    print(
        f"numpy first call (plan + numba load/compile): {1e3 * (time.perf_counter() - t0):.1f} ms"
    )
    print("duration s\tsptk median ms\tnumpy median ms\tsptk / numpy\t(min ms: sptk, numpy)")
    for dur in SPEED_DURATIONS_S:
        n = int(round(dur * SR))
        x = np.resize(x16, n) if n > x16.size else x16[:n]
        ta, tb = [], []
        for _ in range(args.repeats):
            t = time.perf_counter()
            pysptk.swipe(x, SR, HOP, min=F0_MIN, max=F0_MAX, otype="f0")
            ta.append(time.perf_counter() - t)
            t = time.perf_counter()
            swipe(x, SR, HOP, F0_MIN, F0_MAX)
            tb.append(time.perf_counter() - t)
        ma, mb = 1e3 * statistics.median(ta), 1e3 * statistics.median(tb)
        print(
            f"{dur}\t{ma:.2f}\t{mb:.2f}\t{ma / mb:.2f}\t({1e3 * min(ta):.2f}, {1e3 * min(tb):.2f})"
        )
    print(f"load after {os.getloadavg()}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="what", required=True)
    p_agree = sub.add_parser("agree", help="track agreement, SPTK vs numpy")
    p_agree.add_argument("--corpus", type=Path, default=None, help="a run's results/<x>/corpus")
    p_agree.add_argument("--short", type=int, default=200, help="short buffers to test")
    p_agree.add_argument("--seed", type=int, default=0)
    p_agree.add_argument("--show", type=int, default=5, help="differing signals shown per group")
    p_speed = sub.add_parser("speed", help="median ms per call, interleaved")
    p_speed.add_argument("--repeats", type=int, default=41)
    args = parser.parse_args()
    agree(args) if args.what == "agree" else speed(args)


if __name__ == "__main__":
    main()
