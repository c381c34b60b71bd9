"""Lost frames, fit accuracy against the true landmarks (default corpus) and reconstruction."""

import numpy as np

from talkinghead import aam, dataset, figures
from talkinghead.frames import iter_images, load_images
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    model = aam.load_model(snakemake.input.model)
    fits = {dataset.clip_of(p): dict(np.load(p)) for p in snakemake.input.codes}
    failures = aam.failure_table({c: list(f["status"]) for c, f in fits.items()})
    failures.to_csv(snakemake.output.failures, sep="\t", index=False)
    example = dataset.clip_of(snakemake.input.example[0])
    original = load_images(snakemake.input.example[0])
    decoded = aam.decode(model, fits[example]["codes"], placement=fits[example]["poses"])
    recon = aam.reconstruction_rmse(decoded, original)
    errors = corr = None
    if snakemake.output.true_codes:
        truth = {dataset.clip_of(p): np.load(p)["landmarks"] for p in snakemake.input.truth}
        true_codes = {}
        for path in snakemake.input.truth_frames:
            clip = dataset.clip_of(path)
            true_codes[clip] = aam.codes_from_landmarks(model, truth[clip], iter_images(path))
        np.savez(snakemake.output.true_codes, **true_codes)
        errors, corr = aam.fit_accuracy(fits, truth, true_codes)
    table = aam.aam_accuracy_table(fits, len(failures), (example, recon), errors, corr)
    table.to_csv(snakemake.output.accuracy, sep="\t", index=False)
    fig = figures.plot_frame_strip(
        {"original": original, "AAM encode+decode": decoded},
        step=20,
        title=f"clip {example}: frames and their facial codes decoded",
    )
    fig.savefig(snakemake.output.reconstruction, dpi=110)
    log.info("\n%s", table.to_string(index=False))
