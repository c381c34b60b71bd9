"""Train one network (layout x input x seed) and predict the held-out clips (paper 4.2)."""

import numpy as np

from talkinghead import aam, savee
from talkinghead import experiment as ex
from talkinghead.runlog import rule_log
from talkinghead.training import plot_history, save_checkpoint, write_history_tsv

with rule_log(snakemake) as log:
    wc, p = snakemake.wildcards, snakemake.params
    sample_rate, _ = savee.corpus_rates(savee.read_manifest(snakemake.input.manifest))
    face = aam.load_model(snakemake.input.aam)  # the code's split: shape, then appearance
    net = ex.train_network(
        snakemake.input.features,
        snakemake.input.codes,
        p.split,
        snakemake.input.stats,
        p.train,
        inp=wc.inp,
        arch=wc.arch,
        seed=int(wc.seed),
        width=p.width,
        features=p.features,
        hyper=p.hyper,  # the feature set whose learning rate it takes
        fps=snakemake.config["media"]["fps"],
        corpus=snakemake.config["corpus"]["name"],
        n_shape=face.n_shape,
        n_appearance=face.n_appearance,
        sample_rate=sample_rate,
        input_delay=p.input_delay,
        drop_emotion=p.drop_emotion,
        lr_table=snakemake.input.get("lr") or None,
        acoustic=p.acoustic,
        threads=snakemake.threads,
        log=log.info,
    )
    save_checkpoint(snakemake.output.model, net.model, net.meta)
    write_history_tsv(snakemake.output.history, net.result.history)
    plot_history(net.result.history, title=f"{wc.inp} {wc.arch} (seed {wc.seed})").savefig(
        snakemake.output.curve, dpi=110
    )
    np.savez(snakemake.output.predictions, **net.predicted)
    log.info("best epoch %d, val loss %.4f", net.result.best_epoch, net.result.best_val_loss)
