"""Time both input feature sets on a SAVEE-sized job: 120 clips of ~3.9 s at 44.1 kHz, one core.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_features.py [--source synthetic|festival]

``synthetic`` (default): harmonic-rich voiced signals with a moving F0 contour, syllable-rate
amplitude modulation, pauses and noise bursts. ``festival``: Festival speech of a few sentences
(resampled to 44.1 kHz, repeated to 120 clips; synthesis time is not counted). Phone labels for
the 148-dim input are random 46-phone sequences of 40-150 ms segments. Target: < 60 s in all.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from talkinghead import acoustic, phonetic, pitch  # noqa: E402
from talkinghead.frames import frame_count, frame_times  # noqa: E402

SR = 44100
FPS = 60
N_CLIPS = 120
DURATION_S = 3.9


def synthetic_clip(rng: np.random.Generator) -> np.ndarray:
    n = int(DURATION_S * SR)
    t = np.arange(n) / SR
    f0 = rng.uniform(90, 180) * (1 + 0.25 * np.sin(2 * np.pi * rng.uniform(0.3, 1.0) * t))
    phase = 2 * np.pi * np.cumsum(f0) / SR
    voiced = sum(np.cos(k * phase) / k for k in range(1, 25))
    syllables = 0.5 + 0.5 * np.sin(2 * np.pi * rng.uniform(3, 5) * t) ** 2
    x = 0.1 * voiced * syllables + 0.02 * rng.standard_normal(n)
    for _ in range(3):  # pauses
        s = rng.integers(0, n - SR // 4)
        x[s : s + SR // 5] *= 0.01
    return (x / np.abs(x).max() * 0.8).astype(np.float32)


def festival_clips() -> list[np.ndarray]:
    from talkinghead.alignment import festival_utterance
    from talkinghead.audio import resample

    texts = [
        "She had your dark suit in greasy wash water all year.",
        "Don't ask me to carry an oily rag like that.",
        "Who authorized the unlimited expense account?",
        "Please take this dirty table cloth to the cleaners for me.",
    ]
    out = []
    for text in texts:
        x, sr, _, _ = festival_utterance(text, duration_stretch=1.2)
        out.append(resample(x, sr, SR))
    return [out[i % len(out)] for i in range(N_CLIPS)]


def random_labels(rng: np.random.Generator, phones: list[str], duration: float) -> list:
    labels, t = [], 0.0
    while t < duration:
        d = rng.uniform(0.04, 0.15)
        labels.append((t, min(t + d, duration), phones[rng.integers(len(phones))]))
        t += d
    return labels


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--source", choices=["synthetic", "festival"], default="synthetic")
    ap.add_argument("--f0-method", choices=list(pitch.F0_METHODS), default="swipe")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    clips = (
        festival_clips()
        if args.source == "festival"
        else [synthetic_clip(rng) for _ in range(N_CLIPS)]
    )
    phones = [f"p{i:02d}" for i in range(46)]
    labels = [random_labels(rng, phones, len(c) / SR) for c in clips]
    total_audio = sum(len(c) for c in clips) / SR

    t_mfcc = t_f0 = t_ph = 0.0
    n_frames = 0
    for k, (x, lab) in enumerate(zip(clips, labels, strict=True)):
        times = frame_times(frame_count(len(x), SR, FPS, rounding="ceil"), FPS)
        n_frames += len(times)
        t0 = time.perf_counter()
        base = acoustic.mfcc_energy(x, SR, times)
        d1 = acoustic.deltas(base)
        acoustic.deltas(d1)
        t1 = time.perf_counter()
        acoustic.f0(x, SR, times, method=args.f0_method)
        t2 = time.perf_counter()
        phonetic.phonetic_features(lab, times, phones, emotion_index=k % 7)
        t3 = time.perf_counter()
        t_mfcc, t_f0, t_ph = t_mfcc + t1 - t0, t_f0 + t2 - t1, t_ph + t3 - t2

    # sanity: the full 40-dim call costs what its parts cost
    t0 = time.perf_counter()
    feats = acoustic.acoustic_features(clips[0], SR, frame_times(234, FPS))
    t_one = time.perf_counter() - t0
    assert feats.shape == (234, 40) and np.all(np.isfinite(feats))

    total = t_mfcc + t_f0 + t_ph
    print(
        f"source={args.source} f0={args.f0_method} clips={N_CLIPS} audio={total_audio:.1f} s "
        f"@ {SR} Hz, frames={n_frames} ({FPS} fps), threads=1"
    )
    print(f"MFCC+energy+deltas (39 dims): {t_mfcc:7.2f} s")
    print(f"F0 ({args.f0_method}):{'':17s}{t_f0:7.2f} s")
    print(f"phonetic (148 dims):{'':10s}{t_ph:7.2f} s")
    print(
        f"total both feature sets:{'':6s}{total:7.2f} s  ({total / N_CLIPS * 1000:.0f} ms/clip, "
        f"{total_audio / total:.0f}x real time) -> {'PASS' if total < 60 else 'FAIL'} (< 60 s)"
    )
    print(f"one acoustic_features call on a 3.9 s clip: {t_one * 1000:.0f} ms")


if __name__ == "__main__":
    main()
