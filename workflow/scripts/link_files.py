"""Place files (or folders) from a staging tree under their final names by hard link."""

from pathlib import Path

from talkinghead.runlog import rule_log
from talkinghead.savee import place_staged

with rule_log(snakemake):
    stage = Path(snakemake.input[0])
    for rel, dst in zip(snakemake.params.sources, snakemake.output, strict=True):
        place_staged(stage / rel, dst)
