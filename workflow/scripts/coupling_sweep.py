"""The coupling sweep's table and figure (issue 13)."""

from pathlib import Path

import numpy as np
import pandas as pd

from talkinghead import experiment as ex
from talkinghead import sweep
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    split, arch = snakemake.params.split, snakemake.params.arch
    train = [c for c, s in split.items() if s == "train"]
    codes, ceilings = {}, {}
    for folder, table in zip(snakemake.input.codes, snakemake.input.ceilings, strict=True):
        rho = float(Path(folder).parent.name.removeprefix("rho"))
        codes[rho] = {ex.clip_of(p): ex.load_codes(p) for p in Path(folder).glob("*.npz")}
        ceilings[rho] = pd.read_csv(table, sep="\t")
    predictions = {}
    for path in snakemake.input.predictions:
        rho = float(Path(path).parent.name.removeprefix("rho"))
        inp, _, seed = Path(path).stem.rpartition(f"_{arch}_s")
        with np.load(path) as data:
            predictions[(rho, inp, int(seed))] = {c: data[c] for c in data.files}
    per_clip = sweep.score_predictions(predictions, codes, train)
    table = sweep.sweep_table(per_clip, ceilings, n_boot=snakemake.params.bootstrap)
    per_clip.to_csv(snakemake.output.per_clip, sep="\t", index=False, float_format="%.4f")
    table.to_csv(snakemake.output.table, sep="\t", index=False, float_format="%.4f")
    title = f"{arch}, seeds {snakemake.params.seeds}: trained on codes from the true landmarks"
    sweep.plot_sweep(table, title).savefig(snakemake.output.figure, dpi=110)
    log.info("\n%s", table.to_string(index=False))
