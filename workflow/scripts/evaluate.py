"""Table 1 (paper 4.3) with spreads, findings, the AAM ceiling, and the CORR figures."""

import json

import numpy as np
import pandas as pd

from talkinghead import evaluation as ev
from talkinghead import experiment as ex
from talkinghead.models import count_parameters
from talkinghead.runlog import rule_log
from talkinghead.training import fit_stats, load_checkpoint

with rule_log(snakemake) as log:
    split = snakemake.params.split
    codes = {ex.clip_of(p): ex.load_codes(p) for p in snakemake.input.codes}
    stats = fit_stats([y for c, y in codes.items() if split[c] == "train"])
    test = sorted(c for c in codes if split[c] == "test")
    tables, predicted = [], {}
    for name, path in zip(snakemake.params.networks, snakemake.input.predictions, strict=True):
        inp, arch, seed = ev.parse_network(name)
        with np.load(path) as data:
            predicted[name] = {c: data[c] for c in data.files}
        clips = [c for c in test if c in predicted[name]]
        scores = ev.score_clips(predicted[name], codes, clips, stats.mean, stats.std)
        tables.append(scores.assign(network=name, input=inp, arch=arch, seed=seed))
    if snakemake.input.ceiling:
        with np.load(snakemake.input.ceiling) as data:
            true_codes = {c: data[c] for c in data.files if c in test}
        scores = ev.score_clips(codes, true_codes, sorted(true_codes), stats.mean, stats.std)
        tables.append(scores.assign(network="ceiling", input="ceiling", arch="AAM fit", seed=0))
    per_clip = pd.concat(tables, ignore_index=True)
    per_clip.to_csv(snakemake.output.per_clip, sep="\t", index=False)
    table = ev.table1(per_clip, n_boot=snakemake.params.bootstrap)
    sizes, lookahead = {}, {}
    for name, path in zip(snakemake.params.networks, snakemake.input.networks, strict=True):
        inp, arch, _ = ev.parse_network(name)
        model, meta = load_checkpoint(path)
        sizes[(inp, arch)] = count_parameters(model)
        lookahead[(inp, arch)] = ev.streaming_lookahead_ms(model, meta, snakemake.params.sr)
    table["parameters"] = [sizes.get((r.input, r.arch), 0) for r in table.itertuples()]
    table["lookahead_ms"] = [lookahead.get((r.input, r.arch)) for r in table.itertuples()]
    table.to_csv(snakemake.output.table, index=False)
    found = ev.findings(table[table["input"].isin(["acoustic", "phonetic"])])
    found["corpus"] = snakemake.params.corpus
    with open(snakemake.output.findings, "w") as f:
        json.dump(found, f, indent=2)
    with open(snakemake.output.markdown, "w") as f:
        f.write(ev.table1_markdown(table, snakemake.params.corpus))
    ceiling = table.loc[table["input"] == "ceiling", "corr"]
    six = table[table["input"].isin(["acoustic", "phonetic"])]
    ev.plot_corr_bars(six, ceiling.iloc[0] if len(ceiling) else None).savefig(
        snakemake.output.bars, dpi=110
    )
    networks = per_clip[
        per_clip["arch"].isin(["BBF", "ceiling"]) | (per_clip["input"] == "acoustic")
    ]
    ev.plot_per_emotion(networks).savefig(snakemake.output.emotions, dpi=110)
    clip = test[0]
    series = {"fitted (truth)": codes[clip]}
    series.update({n: p[clip] for n, p in predicted.items() if "BBF" in n and clip in p})
    ev.plot_trajectories(series, snakemake.params.fps, title=f"test clip {clip}").savefig(
        snakemake.output.trajectories, dpi=110
    )
    log.info("\n%s", ev.table1_markdown(table, snakemake.params.corpus))
    log.info("findings: %s", found)
