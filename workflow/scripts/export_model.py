"""The model bundle for synthesis: the acoustic network best on the validation clips, the
causal network, and the AAM, with a manifest the command line reads (sample rate and frame
rate: the corpus's own, from its manifest)."""

from pathlib import Path

import numpy as np

from talkinghead import evaluation as ev
from talkinghead import experiment as ex
from talkinghead import savee
from talkinghead.runlog import rule_log
from talkinghead.synthesize import export_bundle
from talkinghead.training import fit_stats

with rule_log(snakemake) as log:
    split = snakemake.params.split
    codes = {ex.clip_of(p): ex.load_codes(p) for p in snakemake.input.codes}
    stats = fit_stats([y for c, y in codes.items() if split[c] == "train"])
    val = sorted(c for c in codes if split[c] == "val")
    scores = {}
    for name, path in zip(snakemake.params.networks, snakemake.input.predictions, strict=True):
        with np.load(path) as data:
            predicted = {c: data[c] for c in val}
        scored = ev.score_clips(predicted, codes, val, stats.mean, stats.std)
        scores[name] = scored["corr_frame"].mean()
    scores = {k: float(v) if np.isfinite(v) else None for k, v in scores.items()}  # JSON-safe
    best = max(scores, key=lambda k: -2.0 if scores[k] is None else scores[k])
    sample_rate, fps = savee.corpus_rates(savee.read_manifest(snakemake.input.manifest))
    export_bundle(
        Path(snakemake.output.bundle).parent,
        snakemake.input.networks[snakemake.params.networks.index(best)],
        snakemake.input.aam,
        snakemake.input.causal[0] if snakemake.input.causal else None,
        sample_rate=sample_rate,
        fps=fps,
        corpus=snakemake.params.corpus,
        network_name=best,
        corr=scores[best],
        chosen_on="validation clips (per-frame CORR)",
        validation_corr=scores,
    )
    log.info("bundle: %s (validation CORR %s), %d Hz, %g fps", best, scores[best], sample_rate, fps)
