"""Where each network loses what the voice carries: its recovered share of every driver of the
codes on the test clips, beside the linear oracles' (issue 27)."""

import numpy as np

from talkinghead import aam, dataset, oracle
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    model = aam.load_model(snakemake.input.model)
    truths = {dataset.clip_of(p): dict(np.load(p)) for p in snakemake.input.truth}
    train, sets = oracle.budget_clips(list(truths), snakemake.params.split)
    test = sets["test"]

    def encode(shapes):
        return aam.shape_code_from_landmarks(model, shapes).astype(np.float64)

    codes = oracle.true_codes(truths, encode)
    test_truths = {c: truths[c] for c in test}
    predictors = oracle.seed_averaged(snakemake.input.predictions, snakemake.params.networks)
    oracles = oracle.oracle_codes(test_truths, encode, codes, train)
    predictors |= {f"oracle {name}": oracles[name] for name in snakemake.params.oracles}
    contributions = oracle.driver_contributions(test_truths, encode)
    account = oracle.driver_account(predictors, contributions, codes, test)
    account.to_csv(snakemake.output.table, sep="\t", index=False, float_format="%.4f")
    title = (
        f"{snakemake.params.corpus}, {len(test)} test clips: share of each driver's contribution "
        "to the shape codes that a prediction recovers (networks averaged over seeds)"
    )
    oracle.plot_account(account, title).savefig(snakemake.output.figure, dpi=110)
    wide = account.pivot(index="predictor", columns="driver", values="recovered")
    log.info("\n%s", wide.loc[list(predictors), list(contributions)].round(3).to_string())
