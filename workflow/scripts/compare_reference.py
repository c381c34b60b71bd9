"""This run's fingerprint, stage by stage, against the committed reference run's."""

import json

import pandas as pd

from talkinghead import reference
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    table = reference.network_scores(pd.read_csv(snakemake.input.per_clip, sep="\t"))
    stages = {name: list(getattr(snakemake.input, name)) for name in snakemake.params.stages}
    numerics = reference.training_numerics(snakemake.input.checkpoints)
    current = reference.snapshot(stages, snakemake.params.corpus, table, numerics)
    reference.write_snapshot(snakemake.output.snapshot, current)
    spread = reference.seed_spread(
        [row["network"] for row in table], pd.read_csv(snakemake.input.table)
    )
    result = reference.compare(
        reference.read_reference(snakemake.params.reference), current, spread
    )
    with open(snakemake.output.comparison, "w") as f:
        json.dump(result, f, indent=1)
    with open(snakemake.output.markdown, "w") as f:
        f.write(reference.comparison_markdown(result, snakemake.params.reference))
    log.info("%s", result["summary"])
