"""Table 1 (paper 4.3) over seeds, with both CORR readings, baselines, differences, verdicts,
breakdowns, the AAM ceiling, and the figures (talkinghead.table1)."""

from talkinghead.runlog import rule_log
from talkinghead.table1 import score_run, write_table1

with rule_log(snakemake) as log:
    p, inputs = snakemake.params, snakemake.input
    run = score_run(
        p.networks,
        inputs.predictions,
        inputs.networks,
        inputs.codes,
        p.split,
        p.sr,
        realistic=inputs.realistic or None,
        ceiling=inputs.ceiling or None,
    )
    markdown = write_table1(
        run,
        dict(snakemake.output.items()),
        bootstrap=p.bootstrap,
        headline=p.headline,
        corpus=p.corpus,
        fps=p.fps,
        first_seed=p.seeds[0],
    )
    log.info("\n%s", markdown)
