"""Clip manifest and the fixed-seed split of a SAVEE-layout corpus (paper 2.1, 4.1.1)."""

from talkinghead import savee
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    split = snakemake.params.split
    table = savee.build_manifest(
        snakemake.params.root,
        snakemake.params.speaker,
        split["seed"],
        split["n_val"],
        split["n_test"],
        tolerance_frames=snakemake.config["corpus"].get("av_tolerance_frames", 1),
    )
    table.to_csv(snakemake.output.manifest, sep="\t", index=False)
    table[["clip", "emotion", "split"]].assign(seed=split["seed"]).to_csv(
        snakemake.output.split, sep="\t", index=False
    )
    counts = table["split"].value_counts().to_dict()
    log.info(
        "%d clips (%s); %d paired frames in total", len(table), counts, table["n_frames"].sum()
    )
    trimmed = table[table["n_video_frames"] != table["n_audio_frames"]]
    log.info("%d clips trimmed to the shorter of audio and video", len(trimmed))
