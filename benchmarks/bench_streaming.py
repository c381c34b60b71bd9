"""Benchmark of the streaming mode: latency from audio in to frame out, per chunk, one core.

Model: a causal UUF network of width 262 on the 40 acoustic inputs (random weights; 874,048
parameters) and an AAM (8 + 8 components) built on 30 frames of
:func:`talkinghead.simulated.warped_photos.warped_photos` at 320x256. Audio: CMU ARCTIC
``arctic_a0007`` (the pysptk sample, 4.0 s) at 44.1 kHz, pushed as a live microphone would, in
chunks of 10, 20 and
50 ms, in the exact and the low-latency mode, with and without decoding frames.

The causal network reads its input late by as many frames as the workflow trains it to
(``train.causal.input_delay`` in config/config.yaml), so its codes need that many frame periods
less look-ahead than the features.

For each frame: end-to-end latency = the moment the frame is ready - its centre time, on one
core fed in real time: a chunk is processed once its last sample has arrived and the core is
free (a slow chunk, e.g. one that runs SWIPE', delays the chunks behind it). It is the
algorithmic look-ahead + waiting for the chunk to fill + queueing + computing. One thread
(OMP/MKL/torch). Also checked: the streamed codes against the offline causal network on the
same audio (equal in the exact mode; the low-latency mode's F0 differs a little), and how many
SWIPE' analyses the stream ran. Each setting runs ``--repeats`` times (fresh streamers); the
figures are medians over them, with the p95's spread (max - min) beside it, and the mean
computing time per chunk as a multiple of the machine reference (SWIPE' on the utterance,
printed first and last), so that two machines compare.

Run: ``.venv/bin/python benchmarks/bench_streaming.py [--repeats 5]``
"""

from __future__ import annotations

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

from talkinghead import numerics  # noqa: E402

numerics.pin_environment()  # as the command line does (TALKINGHEAD_NUMERIC_PIN=off: not)

import argparse  # noqa: E402
import tempfile  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import torch  # noqa: E402

warnings.simplefilter("ignore")
torch.set_num_threads(1)

# the same real-size bundle as the synthesis benchmark (run from any folder: this one is on path)
from bench_synthesize import (  # noqa: E402
    CAUSAL_INPUT_DELAY,
    FPS,
    SETTINGS,
    SR,
    load_utterance,
    machine_reference,
    make_bundle,
)

from talkinghead.bundle import load_bundle  # noqa: E402
from talkinghead.streaming import (  # noqa: E402
    Streamer,
    algorithmic_latency_s,
    latency_summary,
    stream_signal,
)
from talkinghead.synthesize import speech_codes  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="runs per setting (medians)")
    parser.add_argument("--features", choices=("paper", "robust"), default="paper")
    parser.add_argument(
        "--input-delay",
        type=int,
        default=CAUSAL_INPUT_DELAY,
        help=f"frames the causal network reads late (default: the workflow's {CAUSAL_INPUT_DELAY})",
    )
    args = parser.parse_args()
    signal, ref_ms = load_utterance()
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(scratch) / "model"
        bundle = load_bundle(make_bundle(folder, signal, args.features, args.input_delay))
    offline = speech_codes(bundle, signal, SR, causal=True)
    for low in (False, True):
        print(
            f"\n{'low-latency' if low else 'exact'} mode: algorithmic latency "
            f"{1000 * algorithmic_latency_s(SR, FPS, SETTINGS, low, args.input_delay):.1f} ms"
        )
        print(
            "  chunk render | computing per chunk, ms: wall mean/max, CPU mean/max |"
            " audio in -> frame out, ms: wall p50/p95/max/max after start-up, CPU p50/p95/max |"
            " x real time | p95 spread | compute / reference |"
            " max |code - offline| | F0 analyses"
        )
        for chunk_ms in (10, 20, 50):
            for render in (False, True):
                chunk = int(round(chunk_ms / 1000 * SR))
                runs = []
                for _ in range(args.repeats):
                    streamer = Streamer(bundle, render=render, low_latency=low)
                    frames = list(stream_signal(streamer, signal, chunk))
                    runs.append((latency_summary(streamer, frames, chunk), frames, streamer))
                med = {
                    k: float(np.median([getattr(r[0], k) for r in runs]))
                    for k in vars(runs[0][0])
                    if isinstance(getattr(runs[0][0], k), float)
                }
                p95s = [r[0].end_to_end_p95_ms for r in runs]
                frames, streamer = runs[0][1], runs[0][2]
                diff = max(np.abs(np.stack([f.code for f in r[1]]) - offline).max() for r in runs)
                print(
                    f"  {chunk_ms:2d} ms {'yes' if render else 'no ':<3} |"
                    f" {med['compute_mean_ms']:6.1f} {med['compute_max_ms']:6.1f}"
                    f" {med['compute_cpu_mean_ms']:6.1f} {med['compute_cpu_max_ms']:6.1f} |"
                    f" {med['end_to_end_p50_ms']:6.1f} {med['end_to_end_p95_ms']:6.1f}"
                    f" {med['end_to_end_max_ms']:6.1f} {med['end_to_end_max_steady_ms']:6.1f}"
                    f"  {med['end_to_end_cpu_p50_ms']:6.1f}"
                    f" {med['end_to_end_cpu_p95_ms']:6.1f} {med['end_to_end_cpu_max_ms']:6.1f} |"
                    f" {med['realtime_factor']:5.1f}x | {max(p95s) - min(p95s):5.1f} |"
                    f" {med['compute_mean_ms'] / ref_ms:6.3f} |"
                    f" {diff:.1e} | {streamer.f0_analyses}"
                )
    print("\ntarget: audio in -> frame out under 100 ms on one core")
    print(
        f"load average at the end: {os.getloadavg()[0]:.1f}; machine speed reference at the "
        f"end: {machine_reference():.1f} ms (at the start: {ref_ms:.1f} ms)"
    )


if __name__ == "__main__":
    main()
