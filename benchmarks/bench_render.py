"""Benchmark of the decoder's two renderers: milliseconds per frame, one core.

Model: an AAM (8 + 8 components) built on 30 warped photographs
(:func:`talkinghead.simulated.warped_photos.warped_photos`) at 320x256, as in
``bench_synthesize.py``;
240 codes (a 4 s utterance at 60 fps) drawn from the model's prior (unit normal). Each renderer
(``"mask"``: the face on the mean background, the earlier decoder; ``"plate"``: the whole frame
warped from the plate, the face feathered in) in both pixel formats (RGB, and the I420 frames
the synthesis hands the encoder), interleaved, CPU time per frame, best and median of
``--repeats`` passes (the machine may be shared).

Run: ``.venv/bin/python benchmarks/bench_render.py [--repeats 15]``
"""

from __future__ import annotations

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from talkinghead import aam  # noqa: E402
from talkinghead.simulated.warped_photos import warped_photos  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args()
    frames, shapes = warped_photos(30, frame_size=(256, 320), seed=0)
    model = aam.build_aam(frames, shapes, n_shape=8, n_appearance=8)
    codes = np.random.default_rng(0).standard_normal((240, model.n_code))
    settings = [(r, f) for r in aam.RENDERERS for f in aam.PIXEL_FORMATS]
    for renderer, fmt in settings:  # tables built and kernels compiled outside the timing
        list(aam.iter_decode(model, codes[:2], pixel_format=fmt, renderer=renderer))
    spent = {s: [] for s in settings}
    for _ in range(args.repeats):
        for renderer, fmt in settings:
            t0 = time.process_time()
            for _frame in aam.iter_decode(model, codes, pixel_format=fmt, renderer=renderer):
                pass
            spent[renderer, fmt].append((time.process_time() - t0) / len(codes) * 1e3)
    print(f"load average {os.getloadavg()[0]:.1f}; 240 frames 320x256, CPU ms per frame")
    print("renderer  format     best  median")
    for (renderer, fmt), times in spent.items():
        print(f"{renderer:<9} {fmt:<9} {min(times):6.3f} {np.median(times):6.3f}")


if __name__ == "__main__":
    main()
