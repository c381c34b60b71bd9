"""The coupling sweep's table and figure (issue 13)."""

from talkinghead import sweep
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    p, inputs = snakemake.params, snakemake.input
    train = [c for c, s in p.split.items() if s == "train"]
    runs = sweep.sweep_runs(p.grid, p.seeds)  # the rule's predictions, in its order
    codes, ceilings, predictions = sweep.load_sweep(
        p.grid, inputs.codes, inputs.ceilings, runs, inputs.predictions
    )
    per_clip = sweep.score_predictions(predictions, codes, train)
    table = sweep.sweep_table(per_clip, ceilings, n_boot=p.bootstrap)
    per_clip.to_csv(snakemake.output.per_clip, sep="\t", index=False, float_format="%.4f")
    table.to_csv(snakemake.output.table, sep="\t", index=False, float_format="%.4f")
    title = f"{p.arch}, seeds {p.seeds}: trained on codes from the true landmarks"
    sweep.plot_sweep(table, title).savefig(snakemake.output.figure, dpi=110)
    log.info("\n%s", table.to_string(index=False))
