"""One job's clips of the embedded default speaker, written into the SAVEE-layout corpus root
(talkinghead.simulated)."""

from pathlib import Path

from talkinghead import simulated
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    syn, p = snakemake.params.synthetic, snakemake.params
    # the corpus root the rule's outputs are made from (corpus.root): not parsed from them,
    # and not a param, so that the jobs' params stay those of the runs already made
    root = snakemake.config["corpus"]["root"]
    plan = {entry.clip_id: entry for entry in simulated.plan_from_config(syn, p.split, p.speaker)}
    for clip, annotations in zip(p.clips, snakemake.output.annotations, strict=True):
        summary = simulated.generate_clip(
            root,
            plan[clip],
            fps=syn["fps"],
            size=(syn["width"], syn["height"]),
            sr=syn["sample_rate"],
            annotate_frames=syn["annotated_frames_per_clip"],
            annotator_noise_px=syn["annotator_noise_px"],
        )
        Path(annotations).mkdir(parents=True, exist_ok=True)  # none for a clip not in training
        log.info("%s", summary)
