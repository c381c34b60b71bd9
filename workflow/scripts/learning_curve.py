"""The learning curve's table, figure and trend (issue 27 item 2, talkinghead.learning_curve)."""

from pathlib import Path

import pandas as pd

from talkinghead import dataset
from talkinghead import learning_curve as lc
from talkinghead.evaluation import READINGS
from talkinghead.io import write_text_atomic
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    p, inputs, out = snakemake.params, snakemake.input, snakemake.output
    codes = {dataset.clip_of(f): dataset.load_codes(f) for f in Path(inputs.codes).glob("*.npz")}
    predictions = lc.load_predictions(p.runs, inputs.predictions)
    per_clip = lc.score_runs(predictions, codes, p.split, p.arch)
    per_clip.to_csv(out.per_clip, sep="\t", index=False, float_format="%.5f")
    ceilings = pd.read_csv(inputs.ceilings, sep="\t")
    table, diffs = lc.curve_table(per_clip, ceilings, n_boot=p.bootstrap)
    table.to_csv(out.table, sep="\t", index=False, float_format="%.5f")
    diffs.to_csv(out.differences, sep="\t", index=False, float_format="%.5f")
    trends = [lc.trend(per_clip, score, n_boot=p.bootstrap) for score in READINGS]
    pd.DataFrame(trends).to_csv(out.trend, sep="\t", index=False, float_format="%.5f")
    accuracy = lc.true_code_accuracy(codes, p.split)
    title = (f"{p.arch} on both inputs, codes from the true landmarks (not the AAM fit); "
             f"95 % intervals over seeds and test clips; corpus {p.corpus}")  # fmt: skip
    lc.plot_curve(table, accuracy, title).savefig(out.figure, dpi=110)
    markdown = lc.curve_markdown(table, diffs, trends, p.corpus, p.headline, accuracy)
    write_text_atomic(out.markdown, markdown)
    log.info("\n%s", markdown)
