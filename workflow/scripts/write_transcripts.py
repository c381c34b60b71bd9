"""The default corpus's transcripts (clip<TAB>text), as a SAVEE user would supply them."""

from pathlib import Path

from talkinghead import simulated
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    plan = simulated.plan_from_config(
        snakemake.params.synthetic, snakemake.params.split, snakemake.params.speaker
    )
    simulated.write_transcripts(Path(snakemake.output[0]).parent, plan)
    log.info("%d transcripts", len(plan))
