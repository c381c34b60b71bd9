"""Table 1 (paper 4.3) over seeds, with both CORR readings, baselines, differences, verdicts,
breakdowns, the AAM ceiling, and the figures."""

import json

import numpy as np
import pandas as pd

from talkinghead import evaluation as ev
from talkinghead import experiment as ex
from talkinghead.models import count_parameters
from talkinghead.runlog import rule_log
from talkinghead.training import fit_stats, load_checkpoint, predict_codes

with rule_log(snakemake) as log:
    p = snakemake.params
    split, n_shape, headline = p.split, p.n_shape, p.headline
    codes = {ex.clip_of(f): ex.load_codes(f) for f in snakemake.input.codes}
    train = sorted(c for c in codes if split[c] == "train")
    stats = fit_stats([codes[c] for c in train])
    test = sorted(c for c in codes if split[c] == "test")

    def scored(predictions, inp, arch, seed, truth=codes):
        clips = [c for c in test if c in predictions]
        table = ev.score_clips(predictions, truth, clips, stats.mean, stats.std, n_shape)
        return table.assign(network=f"{inp}_{arch}_s{seed}", input=inp, arch=arch, seed=seed)

    realistic = {}
    if snakemake.input.realistic:
        with np.load(snakemake.input.realistic) as data:
            realistic = {c: data[c] for c in data.files}
    tables, predicted, sizes, lookahead = [], {}, {}, {}
    for name, pred, net in zip(
        p.networks, snakemake.input.predictions, snakemake.input.networks, strict=True
    ):
        inp, arch, seed = ev.parse_network(name)
        with np.load(pred) as data:
            predicted[name] = {c: data[c] for c in data.files}
        tables.append(scored(predicted[name], inp, arch, seed))
        model, meta = load_checkpoint(net)
        sizes[(inp, arch)] = count_parameters(model)
        lookahead[(inp, arch)] = ev.streaming_lookahead_ms(model, meta, p.sr)
        if inp == "phonetic" and realistic:
            clips = sorted(realistic)
            out = predict_codes(
                model, [realistic[c] for c in clips], meta["input_stats"], meta["code_stats"]
            )
            tables.append(scored(dict(zip(clips, out, strict=True)), "realistic", arch, seed))
            sizes[("realistic", arch)] = sizes[(inp, arch)]
    label_only = ev.label_only_codes(codes, train, test)
    tables.append(scored(label_only, "label_only", ev.LABEL_ONLY_ARCH, 0))
    if snakemake.input.ceiling:
        with np.load(snakemake.input.ceiling) as data:
            true_codes = {c: data[c] for c in data.files if c in test}
        tables.append(scored(codes, "ceiling", "AAM fit", 0, truth=true_codes))
    per_clip = pd.concat(tables, ignore_index=True)
    per_clip.to_csv(snakemake.output.per_clip, sep="\t", index=False)

    table = ev.table1(per_clip, n_boot=p.bootstrap)
    table.insert(3, "parameters", [sizes.get((r.input, r.arch), 0) for r in table.itertuples()])
    table.insert(4, "lookahead_ms", [lookahead.get((r.input, r.arch)) for r in table.itertuples()])
    table.to_csv(snakemake.output.table, index=False)
    diffs = ev.differences(per_clip, n_boot=p.bootstrap)
    diffs.to_csv(snakemake.output.differences, index=False)
    found = ev.findings(diffs, headline) | {"corpus": p.corpus}
    with open(snakemake.output.findings, "w") as f:
        json.dump(found, f, indent=2)
    markdown = ev.table1_markdown(table, p.corpus, diffs, found, headline)
    with open(snakemake.output.markdown, "w") as f:
        f.write(markdown)

    by_emotion = ev.breakdown_by_emotion(per_clip)
    by_emotion.to_csv(snakemake.output.by_emotion, index=False)
    by_dim = ev.breakdown_by_dimension(per_clip)
    by_dim.to_csv(snakemake.output.by_dimension, index=False)
    shown = ~by_dim["arch"].isin(["FBF", "BFF"])  # every input: BBF, the causal net, baselines
    ev.plot_per_emotion(by_emotion[~by_emotion["arch"].isin(["FBF", "BFF"])]).savefig(
        snakemake.output.emotions, dpi=110
    )
    ev.plot_per_dimension(by_dim[shown], n_shape).savefig(snakemake.output.dimensions, dpi=110)
    ceiling = table.loc[table["input"] == "ceiling", headline]
    six = table[
        table["input"].isin(["acoustic", "phonetic"]) & table["arch"].isin(ev.PAPER_LAYOUTS)
    ]
    ev.plot_corr_bars(six, headline, ceiling.iloc[0] if len(ceiling) else None).savefig(
        snakemake.output.bars, dpi=110
    )
    clip = test[0]
    series = {"fitted (truth)": codes[clip]}
    first = f"_BBF_s{p.seeds[0]}"
    series.update({n: v[clip] for n, v in predicted.items() if n.endswith(first) and clip in v})
    ev.plot_trajectories(series, p.fps, title=f"test clip {clip}").savefig(
        snakemake.output.trajectories, dpi=110
    )
    log.info("\n%s", markdown)
