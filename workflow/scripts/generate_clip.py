"""One clip of the embedded default speaker, in SAVEE's layout (talkinghead.synthetic)."""

from talkinghead import synthetic
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    syn = snakemake.params.synthetic
    summary = synthetic.generate_clip_files(
        clip_id=snakemake.wildcards.clip,
        outputs=dict(snakemake.output),
        config=syn,
        speaker=snakemake.params.speaker,
        is_training=snakemake.params.split == "train",
    )
    log.info("%s: %s", snakemake.wildcards.clip, summary)
