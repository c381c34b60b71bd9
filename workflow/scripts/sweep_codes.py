"""One coupling of the coupling sweep (wildcard ``rho``): the faces rebuilt at that coupling,
their codes, the oracle."""

from dataclasses import replace
from pathlib import Path

import numpy as np

from talkinghead import aam, dataset, oracle, simulated
from talkinghead.io import write_npz
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    syn, coupling = snakemake.params.synthetic, float(snakemake.wildcards.rho)
    planned = simulated.plan_from_config(syn, snakemake.params.split, snakemake.params.speaker)
    plans = {p.clip_id: p for p in planned}
    couplings = replace(simulated.Couplings.from_config(syn.get("affect")), coupling=coupling)
    model = aam.load_model(snakemake.input.model)

    def encode(shapes):
        return aam.shape_code_from_landmarks(model, shapes).astype(np.float64)

    truths = {}
    for path in snakemake.input.truth:
        clip = dataset.clip_of(path)
        truths[clip] = simulated.truth_at_couplings(dict(np.load(path)), plans[clip], couplings)
    codes = oracle.true_codes(truths, encode)
    out = Path(snakemake.output.codes)
    for clip, c in codes.items():
        write_npz(out / f"{clip}.npz", {"codes": c.astype(np.float32)})
    train, sets = oracle.budget_clips(list(truths), snakemake.params.clip_split)
    shares, ceilings = oracle.oracle_budget(truths, encode, train, sets, codes=codes)
    shares.to_csv(snakemake.output.shares, sep="\t", index=False, float_format="%.4f")
    ceilings.to_csv(snakemake.output.ceilings, sep="\t", index=False, float_format="%.4f")
    tables = shares.to_string(index=False), ceilings.to_string(index=False)
    log.info("rho %g\n%s\n%s", coupling, *tables)
