"""The model bundle for synthesis: the acoustic network best on the validation clips, the
causal network, the AAM and the controls' data (neutral and per-emotion mean codes of the
training clips), with a manifest the command line reads (sample rate and frame rate: the
corpus's own, from its manifest)."""

import tempfile
from pathlib import Path

from talkinghead import controls, savee
from talkinghead import experiment as ex
from talkinghead.bundle import export_bundle
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    names = snakemake.params.networks
    predictions = dict(zip(names, snakemake.input.predictions, strict=True))
    scores = ex.validation_scores(predictions, snakemake.input.codes, snakemake.params.split)
    best = ex.best_network(scores)
    sample_rate, fps = savee.corpus_rates(savee.read_manifest(snakemake.input.manifest))
    data = controls.corpus_control_data(snakemake.input.codes, snakemake.params.split)
    with tempfile.TemporaryDirectory() as scratch:
        export_bundle(
            Path(snakemake.output.bundle).parent,
            snakemake.input.networks[names.index(best)],
            snakemake.input.aam,
            snakemake.input.causal[0] if snakemake.input.causal else None,
            controls=controls.save_control_data(Path(scratch) / "controls.npz", data),
            sample_rate=sample_rate,
            fps=fps,
            corpus=snakemake.params.corpus,
            network_name=best,
            corr=scores[best],
            chosen_on="validation clips (per-frame CORR)",
            validation_corr=scores,
        )
    log.info("emotions with mean codes: %s", ", ".join(map(str, data["emotions"])) or "none")
    log.info("bundle: %s (validation CORR %s), %d Hz, %g fps", best, scores[best], sample_rate, fps)
