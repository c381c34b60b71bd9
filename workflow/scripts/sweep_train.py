"""One network of the coupling sweep: trained on one coupling's codes (wildcard ``rho``), its
test clips predicted."""

from pathlib import Path

import numpy as np

from talkinghead import dataset, training
from talkinghead.runlog import rule_log
from talkinghead.sweep import train_and_predict

with rule_log(snakemake) as log:
    wc, settings = snakemake.wildcards, snakemake.params.train
    codes = [str(Path(snakemake.input.codes) / f"{dataset.clip_of(p)}.npz")
             for p in snakemake.input.features]  # fmt: skip
    data = dataset.load_split_data(snakemake.input.features, codes, snakemake.params.split)
    x_stats = dataset.load_stats(snakemake.input.stats)
    lr = training.chosen_learning_rate(
        settings, snakemake.params.features, snakemake.input.get("lr")
    )
    predicted, best = train_and_predict(
        data, x_stats, settings, wc.arch, snakemake.params.width, int(wc.seed), lr,
        snakemake.threads, log.info, inp=snakemake.params.features,
    )  # fmt: skip
    np.savez(snakemake.output[0], **predicted)
    log.info("rho %s %s %s seed %s: lr %g, best epoch %d", wc.rho, wc.inp, wc.arch, wc.seed, lr,
             best)  # fmt: skip
