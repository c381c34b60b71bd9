"""The model bundle for synthesis: the acoustic network best on the validation clips, the
causal network, and the AAM, with a manifest the command line reads."""

import shutil
from pathlib import Path

import numpy as np

from talkinghead import evaluation as ev
from talkinghead import experiment as ex
from talkinghead.runlog import rule_log
from talkinghead.synthesize import write_bundle_manifest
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
    best = max(scores, key=scores.get)
    out = Path(snakemake.output.bundle).parent
    shutil.copyfile(
        snakemake.input.networks[snakemake.params.networks.index(best)], snakemake.output.network
    )
    shutil.copyfile(snakemake.input.aam, snakemake.output.aam)
    if snakemake.input.causal:
        shutil.copyfile(snakemake.input.causal[0], out / "causal.pt")
    write_bundle_manifest(
        out,
        bool(snakemake.input.causal),
        corpus=snakemake.params.corpus,
        sample_rate=getattr(snakemake.params, "sample_rate", 44100),
        network_name=best,
        corr=float(scores[best]),
        chosen_on="validation clips (CORR)",
        validation_corr={k: float(v) for k, v in scores.items()},
    )
    log.info("bundle: %s (validation CORR %.3f)", best, scores[best])
