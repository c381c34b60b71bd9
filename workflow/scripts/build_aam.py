"""Build the AAM on (a seeded choice of at most max_training_frames) annotated training frames,
decoded from the clips' videos as the build streams through them."""

import pandas as pd

from talkinghead import aam, dataset
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    settings = snakemake.params.aam
    frames, shapes = dataset.annotated_training_frames(
        snakemake.input.annotations,
        snakemake.input.frames,
        settings["max_training_frames"],
        settings["seed"],
    )
    log.info("building the AAM on %d annotated training frames", len(shapes))
    model = aam.build_aam(
        frames,
        shapes,
        n_shape=settings["n_shape"],
        n_appearance=settings["n_appearance"],
        scales=settings["scales"],
        batch_size=settings["batch_size"],
        working_components=settings["working_components"],
        threads=snakemake.threads,  # the rule's threads: > 1 overlaps decoding, warping, PCA
    )
    aam.save_model(model, snakemake.output.model)
    rows = [
        {"part": part, "components": settings[f"n_{part}"], "variance_kept": kept, "paper": paper}
        for (part, kept), paper in zip(model.variance.items(), (0.980, 0.799), strict=True)
    ]
    pd.DataFrame(rows).to_csv(snakemake.output.variance, sep="\t", index=False)
    aam.plot_modes(model, snakemake.output.modes)
    log.info("variance kept: %s; build facts: %s", model.variance, model.info)
