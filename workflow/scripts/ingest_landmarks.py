"""Validate and gather the 68-point annotations (paper 3.2); counts per split."""

import numpy as np
import pandas as pd

from talkinghead import landmarks, savee
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    manifest = savee.read_manifest(snakemake.input.manifest)
    clips = {r.clip: (r.n_frames, r.height, r.width) for r in manifest.itertuples()}
    keys, shapes = landmarks.ingest_annotations(
        snakemake.params.folder, snakemake.params.speaker, clips
    )
    split = dict(zip(manifest["clip"], manifest["split"], strict=True))
    table = pd.DataFrame(keys, columns=["clip", "frame"]).assign(
        split=lambda t: t["clip"].map(split)
    )
    np.savez(
        snakemake.output.annotations,
        clips=table["clip"].to_numpy(str),
        frames=table["frame"].to_numpy(int),
        shapes=shapes,
    )
    summary = (
        table.groupby("split")
        .agg(annotated_frames=("frame", "size"), annotated_clips=("clip", "nunique"))
        .reset_index()
    )
    summary.to_csv(snakemake.output.summary, sep="\t", index=False)
    log.info("%d annotated frames of %d clips", len(table), table["clip"].nunique())
    for row in summary.itertuples():
        log.info(
            "  %s: %d frames of %d clips", row.split, row.annotated_frames, row.annotated_clips
        )
