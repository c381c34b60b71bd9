"""Benchmark of the synthetic default corpus (talkinghead.simulated).

Measures, on one core (OpenCV and BLAS limited to one thread):

1. rendering speed: piecewise-affine warps of the photograph (:mod:`talkinghead.warp`, the
   rasteriser decoding uses) to the true landmarks of a real generated clip, 320x256 RGB,
   frames per second (target >= 300);
2. generation time of ``--clips`` clips of the default 120-clip plan (Festival x2,
   measurement, landmarks, rendering, MJPEG encoding, all files), per clip;
3. optionally (``--frames``) the frame count of the whole default plan from
   Festival's front end alone (no rendering), against the paper's 27,765.

Run: ``.venv/bin/python benchmarks/bench_corpus.py [--clips 4 --render-frames 1000 --frames]``
"""

from __future__ import annotations

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from talkinghead.simulated import clip_paths, generate_clip, plan_corpus  # noqa: E402
from talkinghead.simulated.face import anchor_depths, project_head, takeo  # noqa: E402
from talkinghead.simulated.prosody import retime  # noqa: E402
from talkinghead.simulated.render import FaceRenderer, build_canvas, face_layout  # noqa: E402
from talkinghead.simulated.speech import festival_phones  # noqa: E402


def bench_render(gt_path: Path, n_frames: int, size: tuple[int, int]) -> float:
    """Frames per second of FaceRenderer.render over a clip's true landmarks (looped)."""
    gt = np.load(gt_path)
    landmarks = gt["landmarks"].astype(float)
    photo, points = takeo()
    canvas, neutral = build_canvas(photo, points, face_layout(points, size))
    renderer = FaceRenderer(canvas, neutral)
    depth = anchor_depths(neutral, renderer.anchors, gt["point_depth"])
    anchors = project_head(renderer.anchors, depth, gt["head_pose"], gt["head_pivot"])
    for i in range(min(20, len(landmarks))):  # warm-up
        renderer.render(landmarks[i], anchors[i])
    best = 0.0
    for _ in range(3):
        start = time.perf_counter()
        for i in range(n_frames):
            k = i % len(landmarks)
            renderer.render(landmarks[k], anchors[k])
        best = max(best, n_frames / (time.perf_counter() - start))
    return best


def plan_frames(fps: float) -> np.ndarray:
    """Frame count of every clip of the default plan (Festival front end + timing only)."""
    counts = []
    for entry in plan_corpus():
        rng = np.random.default_rng([entry.seed, 1])  # generate_clip's first draws
        phones, _ = festival_phones(entry.text, entry.prosody.duration_stretch)
        timing, _ = retime(phones, entry.stressed_words, entry.prosody, rng, fps)
        counts.append(int(round(timing.ends[-1] * fps)))
    return np.array(counts)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clips", type=int, default=4, help="clips to generate")
    parser.add_argument("--render-frames", type=int, default=1000)
    parser.add_argument("--frames", action="store_true", help="count the whole plan's frames")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    plan = plan_corpus()
    # Spread the sample over emotions: a1, d1, f1, ... then the next numbers.
    order = sorted(plan, key=lambda p: (p.number, p.emotion_code))[: args.clips]
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        summaries = []
        start = time.perf_counter()
        for entry in order:
            summaries.append(generate_clip(root, entry))
        total = time.perf_counter() - start
        fps_render = bench_render(
            clip_paths(root, order[0])["ground_truth"], args.render_frames, (320, 256)
        )
    print(f"rendering: {fps_render:.0f} frames/s on one core at 320x256 (target >= 300)")
    frames = np.array([s["n_frames"] for s in summaries])
    per_clip = total / len(summaries)
    print(f"generated {len(summaries)} clips in {total:.1f} s: {per_clip:.2f} s/clip,")
    print(f"  {frames.mean():.1f} frames/clip ({frames.sum() / total:.0f} frames/s end to end)")
    for s in summaries:
        print(f"  {s['clip']:>5} {s['emotion']:<10} {s['n_frames']:4d} frames {s['seconds']:.2f} s")
    print(f"  estimate for the 120-clip corpus on one core: {120 * total / len(summaries):.0f} s")
    if args.frames:
        start = time.perf_counter()
        counts = plan_frames(60.0)
        print(
            f"default plan: {counts.sum()} frames in 120 clips ({counts.mean():.1f}/clip, "
            f"min {counts.min()}, max {counts.max()}; paper 27765, 231.4/clip) "
            f"[{time.perf_counter() - start:.0f} s]"
        )


if __name__ == "__main__":
    main()
