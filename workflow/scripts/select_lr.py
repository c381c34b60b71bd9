"""Choose the learning rate of an input on the validation split, keeping the evidence."""

import dataclasses

from talkinghead import dataset, training
from talkinghead.runlog import rule_log
from talkinghead.training import plot_history, select_learning_rate

with rule_log(snakemake) as log:
    inp, settings = snakemake.wildcards.inp, snakemake.params.train
    data = dataset.load_split_data(
        snakemake.input.features, snakemake.input.codes, snakemake.params.split
    )
    x_stats, y_stats = dataset.load_stats(snakemake.input.stats), dataset.code_stats(data["train"])
    train_x, train_y = dataset.standardised(data["train"], x_stats, y_stats)
    val_x, val_y = dataset.standardised(data["val"], x_stats, y_stats)
    paper_lr = settings["learning_rate"][inp]
    config = training.train_config(settings, inp, paper_lr, settings["seeds"][0], snakemake.threads)
    config = dataclasses.replace(config, max_epochs=settings["lr_probe_epochs"])
    selection = select_learning_rate(
        snakemake.params.arch,
        train_x[0].shape[1],
        snakemake.params.width,
        train_x,
        train_y,
        val_x,
        val_y,
        training.lr_candidates(settings, inp),
        config=config,
        dropout=settings["dropout"],
        log=log.info,
    )
    table = training.lr_selection_table(selection.results, selection.best_lr, paper_lr)
    table.to_csv(snakemake.output.table, sep="\t", index=False)
    fig = plot_history(
        {f"lr {lr:g}": r.history for lr, r in selection.results.items()},
        title=f"{inp} {snakemake.params.arch}: learning rates on the validation split",
    )
    fig.savefig(snakemake.output.curves, dpi=110)
    log.info("%s: chosen lr %g (paper %g)", inp, selection.best_lr, paper_lr)
