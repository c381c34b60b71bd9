"""Issue 27's F0 ablation: the BBF networks on the three F0 inputs scored as Table 1, and their
paired differences (talkinghead.f0_ablation)."""

import numpy as np

from talkinghead.f0_ablation import ablation_differences, ablation_markdown, ablation_table
from talkinghead.io import write_text_atomic
from talkinghead.networks import F0_ABLATION_INPUTS
from talkinghead.runlog import rule_log
from talkinghead.table1 import score_run

with rule_log(snakemake) as log:
    p, inputs, out = snakemake.params, snakemake.input, snakemake.output
    run = score_run(p.networks, inputs.predictions, inputs.networks, inputs.codes, p.split, p.sr)
    run.per_clip.to_csv(out.per_clip, sep="\t", index=False)
    table = ablation_table(run.per_clip, p.corpus, p.bootstrap)
    table.to_csv(out.table, index=False)
    diffs = ablation_differences(run.per_clip, p.corpus, n_boot=p.bootstrap)
    diffs.to_csv(out.differences, index=False)
    widths = {
        inp: int(np.load(path, mmap_mode="r").shape[1])
        for inp, path in zip(F0_ABLATION_INPUTS, inputs.features, strict=True)
    }
    markdown = ablation_markdown(table, diffs, widths, p.headline)
    write_text_atomic(out.markdown, markdown)
    log.info("\n%s", markdown)
