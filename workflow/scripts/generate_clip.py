"""One clip of the embedded default speaker, as a SAVEE tree of its own (talkinghead.simulated)."""

from talkinghead import simulated
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    syn, split = snakemake.params.synthetic, snakemake.params.split
    plan = simulated.plan_from_config(syn, split, snakemake.params.speaker)
    entry = next(p for p in plan if p.clip_id == snakemake.wildcards.clip)
    summary = simulated.generate_clip(
        snakemake.output[0],
        entry,
        fps=syn["fps"],
        size=(syn["width"], syn["height"]),
        sr=syn["sample_rate"],
        annotate_frames=syn["annotated_frames_per_clip"],
        annotator_noise_px=syn["annotator_noise_px"],
    )
    log.info("%s", summary)
