"""The phone inventory of the corpus's labels (paper 4.1.2: I phones)."""

from talkinghead import phonetic
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    labels = [phonetic.read_labels(p) for p in snakemake.input.labels]
    phones = phonetic.phone_set([lab for lab in labels if lab])
    phonetic.write_phone_set(snakemake.output[0], phones)
    excluded = sum(1 for lab in labels if not lab)
    log.info("I = %d phones (paper: 46); %d clips without labels", len(phones), excluded)
