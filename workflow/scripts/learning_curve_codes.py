"""The corpus's clips coded from their true landmarks (the AAM's shape codes, no fitting), for
the learning curve."""

from pathlib import Path

import numpy as np

from talkinghead import aam, dataset
from talkinghead.io import write_npz
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    model = aam.load_model(snakemake.input.model)
    out = Path(snakemake.output[0])
    for path in snakemake.input.truth:
        with np.load(path) as truth:
            codes = aam.shape_code_from_landmarks(model, np.asarray(truth["landmarks"], float))
        write_npz(out / f"{dataset.clip_of(path)}.npz", {"codes": codes.astype(np.float32)})
    log.info("%d clips, %d shape components", len(snakemake.input.truth), model.n_shape)
