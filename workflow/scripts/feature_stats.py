"""Per-dimension mean and std of an input over the training clips only."""

import numpy as np

from talkinghead.runlog import rule_log
from talkinghead.training import fit_stats

with rule_log(snakemake) as log:
    arrays = [a for a in (np.load(p) for p in snakemake.input) if len(a)]
    stats = fit_stats(arrays)
    np.savez(snakemake.output[0], mean=stats.mean, std=stats.std, n_clips=len(arrays))
    log.info(
        "%s: %d dims over %d training clips", snakemake.wildcards.inp, stats.mean.size, len(arrays)
    )
