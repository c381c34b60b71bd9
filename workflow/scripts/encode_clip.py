"""Encode every frame of a clip to its 16-dim facial code (paper 3.2), flagging lost frames."""

import numpy as np

from talkinghead import aam
from talkinghead.frames import iter_images
from talkinghead.io import atomic_output
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    settings = snakemake.params.aam
    model = aam.load_model(snakemake.input.model)
    result = aam.encode_clip(
        model,
        iter_images(snakemake.input.frames),  # decoded from the clip's video as it is fitted
        max_iters=settings["max_iters"],
        fail_threshold=settings["fail_threshold"],
    )
    with atomic_output(snakemake.output[0]) as tmp:  # (tmp ends in .npz: kept as it is)
        np.savez(tmp, **{k: np.asarray(v) for k, v in result.items()})
    failed = [i for i, s in enumerate(result["status"]) if s.startswith("failed")]
    log.info(
        "%s: %d frames, %d failed, %d re-initialised",
        snakemake.wildcards.clip,
        len(result["codes"]),
        len(failed),
        sum(s == "reinitialised" for s in result["status"]),
    )
