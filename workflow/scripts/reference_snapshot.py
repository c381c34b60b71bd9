"""Make this run the reference: copy its fingerprint to the committed reference file."""

from talkinghead import reference
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    data = reference.read_reference(snakemake.input.snapshot)
    reference.write_snapshot(snakemake.output[0], data)
    log.info("reference for corpus %r written to %s", data["corpus"], snakemake.output[0])
