"""Clips, paired frames and duration per emotion (paper 2.1: 27,765 pairs for DC)."""

from talkinghead import savee
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    table = savee.corpus_summary(savee.read_manifest(snakemake.input[0]))
    table.to_csv(snakemake.output[0], sep="\t", index=False)
    log.info("\n%s", table.to_string(index=False))
