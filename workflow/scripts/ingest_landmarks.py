"""Validate and gather the 68-point annotations (paper 3.2); counts per split."""

import numpy as np

from talkinghead import landmarks, savee
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    manifest = savee.read_manifest(snakemake.input.manifest)
    clips = {r.clip: (r.n_frames, r.height, r.width) for r in manifest.itertuples()}
    keys, shapes = landmarks.ingest_annotations(
        snakemake.params.folder, snakemake.params.speaker, clips
    )
    split = dict(zip(manifest["clip"], manifest["split"], strict=True))
    clips_of, frames_of = zip(*keys, strict=True)
    np.savez(
        snakemake.output.annotations,
        clips=np.array(clips_of, dtype=str),
        frames=np.array(frames_of, dtype=int),
        shapes=shapes,
    )
    summary = landmarks.annotation_summary(keys, split)
    summary.to_csv(snakemake.output.summary, sep="\t", index=False)
    log.info("%d annotated frames of %d clips", len(keys), len(set(clips_of)))
    for row in summary.itertuples():
        log.info(
            "  %s: %d frames of %d clips", row.split, row.annotated_frames, row.annotated_clips
        )
