"""This run's fingerprint, stage by stage, against the committed reference run's."""

import json

import pandas as pd

from talkinghead import evaluation as ev
from talkinghead import reference
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    per_clip = pd.read_csv(snakemake.input.per_clip, sep="\t")
    scores = ["corr_frame", "corr_time", "rmse"]
    table = per_clip.groupby("network", sort=False)[scores].mean().reset_index()
    stages = {name: list(getattr(snakemake.input, name)) for name in snakemake.params.stages}
    numerics = reference.training_numerics(snakemake.input.checkpoints)
    current = reference.snapshot(
        stages, snakemake.params.corpus, table.to_dict("records"), numerics
    )
    reference.write_snapshot(snakemake.output.snapshot, current)
    rows = pd.read_csv(snakemake.input.table).set_index(["input", "arch"])
    spread = {}
    for name in table["network"]:
        inp, arch, _ = ev.parse_network(name)
        if (inp, arch) in rows.index:
            spread[name] = {s: float(rows.loc[(inp, arch), f"{s}_seed_sd"]) for s in scores}
    result = reference.compare(
        reference.read_reference(snakemake.params.reference), current, spread
    )
    with open(snakemake.output.comparison, "w") as f:
        json.dump(result, f, indent=1)
    with open(snakemake.output.markdown, "w") as f:
        f.write(reference.comparison_markdown(result, snakemake.params.reference))
    log.info("%s", result["summary"])
