"""Whole-frame reconstruction of the test clips: fitted codes decoded by both renderers against
the real frames (PSNR, SSIM, the seam along the hull), and three frames side by side."""

import numpy as np

from talkinghead import aam, dataset
from talkinghead import frames as frame_store
from talkinghead import render_quality as rq
from talkinghead.runlog import rule_log


def fitted_clips(log):
    """``(clip, real frames, codes, poses)`` of each test clip's successful fits."""
    for code_path, frame_path in zip(snakemake.input.codes, snakemake.input.frames, strict=True):
        clip = dataset.clip_of(code_path)
        with np.load(code_path) as fit:
            ok = np.array([not s.startswith("failed") for s in fit["status"]])
            codes, poses = fit["codes"][ok], fit["poses"][ok]
        if not ok.any():
            log.warning("%s: every fit failed; left out", clip)
            continue
        log.info("%s: %d frames compared (%d failed fits left out)", clip, ok.sum(), (~ok).sum())
        yield clip, frame_store.load_images(frame_path, np.flatnonzero(ok)), codes, poses


with rule_log(snakemake) as log:
    model = aam.load_model(snakemake.input.model)
    summary, shown, titles = rq.compare_renderers(model, fitted_clips(log))
    summary.to_csv(snakemake.output.table, sep="\t", index=False)
    rq.plot_comparison(shown, titles).savefig(snakemake.output.figure, dpi=110)
    log.info("\n%s", summary.to_string(index=False))
