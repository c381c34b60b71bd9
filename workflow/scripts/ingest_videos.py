"""Clip manifest and the fixed-seed split of a folder of one's own videos (issue 25 item 2)."""

from talkinghead import videos
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    p = snakemake.params
    table = videos.build_manifest(
        p.screen,
        p.split_of,
        p.labels,
        p.speaker,
        tolerance_frames=snakemake.config["corpus"].get("av_tolerance_frames", 1),
    )
    table.to_csv(snakemake.output.manifest, sep="\t", index=False)
    table[["clip", "emotion", "split"]].assign(seed=p.seed).to_csv(
        snakemake.output.split, sep="\t", index=False
    )
    left = sum(bool(r["reason"]) for r in p.screen)
    log.info(
        "%d usable clips (%s), %d left out; %d paired frames in total",
        len(table),
        table["split"].value_counts().to_dict(),
        left,
        table["n_frames"].sum(),
    )
