"""The corpus's clips coded from their true landmarks (the AAM's shape codes, no fitting), for
the learning curve, as one folder (all or nothing)."""

import numpy as np

from talkinghead import aam, dataset
from talkinghead.io import replace_folder, write_npz
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    model = aam.load_model(snakemake.input.model)

    def build(out):
        for path in snakemake.input.truth:
            with np.load(path) as truth:
                shapes = np.asarray(truth["landmarks"], float)
            codes = aam.shape_code_from_landmarks(model, shapes).astype(np.float32)
            write_npz(out / f"{dataset.clip_of(path)}.npz", {"codes": codes})

    replace_folder(snakemake.output[0], build)
    log.info("%d clips, %d shape components", len(snakemake.input.truth), model.n_shape)
