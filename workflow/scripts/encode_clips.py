"""Encode every frame of one job's clips to 16-dim facial codes (paper 3.2), flagging lost
frames."""

import numpy as np

from talkinghead import aam
from talkinghead.frames import iter_images
from talkinghead.io import atomic_output
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    p = snakemake.params
    model = aam.load_model(snakemake.input.model)
    for clip, frames, out in zip(p.clips, snakemake.input.frames, snakemake.output, strict=True):
        result = aam.encode_clip(
            model,
            iter_images(frames),  # decoded from the clip's video as it is fitted
            max_iters=p.aam["max_iters"],
            fail_threshold=p.aam["fail_threshold"],
        )
        with atomic_output(out) as tmp:  # (tmp ends in .npz: kept as it is)
            np.savez(tmp, **{k: np.asarray(v) for k, v in result.items()})
        log.info(
            "%s: %d frames, %d failed, %d re-initialised",
            clip,
            len(result["codes"]),
            sum(s.startswith("failed") for s in result["status"]),
            sum(s == "reinitialised" for s in result["status"]),
        )
