"""Table 1 with the paper's acoustic features beside the recording-path-robust ones, per
layout, and robust minus paper (talkinghead.table1.write_robust_table1)."""

from talkinghead.runlog import rule_log
from talkinghead.table1 import score_run, write_robust_table1

with rule_log(snakemake) as log:
    p, inputs = snakemake.params, snakemake.input
    args = (p.networks, inputs.predictions, inputs.networks, inputs.codes, p.split)
    run = score_run(*args, p.sr)  # the code's split: the checkpoints' record
    settings = {k: getattr(p, k) for k in ("bootstrap", "headline", "corpus", "exported")}
    markdown = write_robust_table1(run, dict(snakemake.output.items()), **settings)
    log.info("\n%s", markdown)
