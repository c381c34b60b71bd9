"""The annotations the AAM is built from against the generated corpus's true landmarks."""

from pathlib import Path

import numpy as np

from talkinghead import landmarks
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    data = np.load(snakemake.input.annotations)
    truth = {Path(p).stem: np.load(p)["landmarks"] for p in snakemake.input.truth}
    table = landmarks.annotation_accuracy(data["clips"], data["frames"], data["shapes"], truth)
    table.insert(0, "source", snakemake.params.source)
    table.to_csv(snakemake.output.table, sep="\t", index=False, float_format="%.3f")
    for row in table.itertuples():
        log.info(
            "%s %-10s median %.2f %% IOD, p95 %.2f %% (%d frames)",
            row.source,
            row.region,
            row.median_pct_iod,
            row.p95_pct_iod,
            row.frames,
        )
