"""The F0 ablation's column sets (b) and (c) of every clip, made from its paper feature rows
(talkinghead.f0_ablation.f0_input_features)."""

from pathlib import Path

import numpy as np

from talkinghead.f0_ablation import f0_input_features
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    for kind in ("f0log", "f0norm"):
        for source, dest in zip(snakemake.input, snakemake.output[kind], strict=True):
            assert Path(source).name == Path(dest).name
            paper = np.load(source)
            rows = f0_input_features(paper, kind, snakemake.params.f0_min)
            np.save(dest, rows.astype(paper.dtype))
        log.info("%s: %d clips, %d columns", kind, len(snakemake.input), rows.shape[1])
