"""The oracle budget of the generated corpus: variance shares and CORR ceilings (issue 13)."""

import numpy as np

from talkinghead import aam, dataset, oracle
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    model = aam.load_model(snakemake.input.model)
    truths = {dataset.clip_of(p): dict(np.load(p)) for p in snakemake.input.truth}
    train, sets = oracle.budget_clips(list(truths), snakemake.params.split)

    def encode(shapes):
        return aam.shape_code_from_landmarks(model, shapes).astype(np.float64)

    shares, ceilings = oracle.oracle_budget(truths, encode, train, sets)
    shares.to_csv(snakemake.output.shares, sep="\t", index=False, float_format="%.4f")
    ceilings.to_csv(snakemake.output.ceilings, sep="\t", index=False, float_format="%.4f")
    title = f"{snakemake.params.corpus}: shape codes from the true landmarks (AAM shape model)"
    oracle.plot_budget(shares, ceilings, title).savefig(snakemake.output.figure, dpi=110)
    log.info("\n%s\n%s", shares.to_string(index=False), ceilings.to_string(index=False))
