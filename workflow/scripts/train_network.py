"""Train one network (layout x input x seed) and predict the held-out clips (paper 4.2)."""

import numpy as np

from talkinghead import experiment as ex
from talkinghead.models import build_model, count_parameters
from talkinghead.runlog import rule_log
from talkinghead.training import plot_history, save_checkpoint, train, write_history_tsv

with rule_log(snakemake) as log:
    wc, settings = snakemake.wildcards, snakemake.params.train
    data = ex.load_split_data(
        snakemake.input.features, snakemake.input.codes, snakemake.params.split
    )
    x_stats, y_stats = ex.load_stats(snakemake.input.stats), ex.code_stats(data["train"])
    if snakemake.params.drop_emotion:
        data, x_stats = ex.without_emotion(data, x_stats)
    train_x, train_y = ex.standardised(data["train"], x_stats, y_stats)
    val_x, val_y = ex.standardised(data["val"], x_stats, y_stats)
    features = snakemake.params.features
    hyper = snakemake.params.hyper  # the feature set whose learning rate it takes
    lr = ex.chosen_learning_rate(settings, hyper, snakemake.input.get("lr") or None)
    config = ex.train_config(settings, hyper, lr, int(wc.seed), snakemake.threads)
    model = build_model(
        wc.arch,
        train_x[0].shape[1],
        snakemake.params.width,
        16,
        settings["dropout"],
        seed=int(wc.seed),
        input_delay=snakemake.params.input_delay,
    )
    log.info(
        "%s %s: width %d, %d parameters, input delay %d frames, lr %g",
        wc.inp,
        wc.arch,
        snakemake.params.width,
        count_parameters(model),
        model.input_delay,
        lr,
    )
    result = train(model, train_x, train_y, val_x, val_y, config, log=log.info)
    meta = {
        "input": wc.inp,
        "feature_set": features,
        "drop_emotion": bool(snakemake.params.drop_emotion),
        "seed": int(wc.seed),
        "lr": lr,
        "best_epoch": result.best_epoch,
        "parameters": count_parameters(model),
        "input_stats": x_stats,
        "code_stats": y_stats,
        "features": snakemake.params.acoustic,
        "fps": float(snakemake.config["media"]["fps"]),
        "corpus": snakemake.config["corpus"]["name"],
    }
    save_checkpoint(snakemake.output.model, model, meta)
    write_history_tsv(snakemake.output.history, result.history)
    plot_history(result.history, title=f"{wc.inp} {wc.arch} (seed {wc.seed})").savefig(
        snakemake.output.curve, dpi=110
    )
    predicted = ex.predict_clips(model, [data["val"], data["test"]], x_stats, y_stats)
    np.savez(snakemake.output.predictions, **predicted)
    log.info("best epoch %d, val loss %.4f", result.best_epoch, result.best_val_loss)
