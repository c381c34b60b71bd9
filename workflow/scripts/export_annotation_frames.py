"""Export a seeded random choice of training frames as PNG images, with a list, for annotation."""

from pathlib import Path

import pandas as pd
from PIL import Image

from talkinghead import landmarks, savee
from talkinghead.frames import iter_images
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    manifest = savee.read_manifest(snakemake.input.manifest)
    train = manifest[manifest["split"] == "train"]
    chosen = landmarks.select_frames_to_annotate(
        dict(zip(train["clip"], train["n_frames"], strict=True)),
        min(snakemake.params.n, int(train["n_frames"].sum())),
        snakemake.params.seed,
    )
    out = Path(snakemake.output.images)
    out.mkdir(parents=True, exist_ok=True)
    frames_by_clip = {Path(p).stem: p for p in snakemake.input.frames}
    rows = []
    for clip in sorted({c for c, _ in chosen}):
        numbers = [f for c, f in chosen if c == clip]  # sorted: chosen is by clip and frame
        for f, image in zip(numbers, iter_images(frames_by_clip[clip], numbers), strict=True):
            name = f"{clip}_{f:05d}.png"
            Image.fromarray(image).save(out / name)
            rows.append(
                {"clip": clip, "frame": f, "image": name, "annotation": f"{clip}/{f:05d}.pts"}
            )
    pd.DataFrame(rows).to_csv(snakemake.output.listing, sep="\t", index=False)
    log.info("exported %d frames of %d clips to %s", len(rows), len({c for c, _ in chosen}), out)
