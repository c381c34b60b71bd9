"""One network of the learning curve: N training clips (wildcard ``n``), Table 1's validation
and test clips, codes from the true landmarks; its test clips predicted."""

from pathlib import Path

from talkinghead import dataset, training
from talkinghead.errors import InputError
from talkinghead.io import write_npz
from talkinghead.runlog import rule_log
from talkinghead.sweep import train_and_predict

with rule_log(snakemake) as log:
    wc, p, inputs = snakemake.wildcards, snakemake.params, snakemake.input
    features = {dataset.clip_of(f): f for f in inputs.features}
    codes = {c: str(Path(inputs.codes) / f"{c}.npz") for c in features}
    for folder in map(Path, inputs.get("clips", [])):  # the new clips this network trains on
        for f in sorted((folder / p.features).glob("*.npy")):
            if dataset.clip_of(f) in p.split:
                features[dataset.clip_of(f)] = str(f)
                codes[dataset.clip_of(f)] = str(folder / "codes" / f"{dataset.clip_of(f)}.npz")
    missing = sorted(set(p.split) - set(features))
    if missing:
        raise InputError(f"learning curve N={wc.n}: no inputs for clips {missing[:5]}")
    clips = list(p.split)
    data = dataset.load_split_data([features[c] for c in clips], [codes[c] for c in clips],
                                   p.split)  # fmt: skip
    x_stats = dataset.load_stats(inputs.stats)
    lr = training.chosen_learning_rate(p.train, p.features, inputs.get("lr"))
    predicted, best = train_and_predict(
        data, x_stats, p.train, wc.arch, p.width, int(wc.seed), lr, snakemake.threads,
        log.info, inp=p.features,
    )  # fmt: skip
    write_npz(snakemake.output[0], predicted)
    log.info("N=%s (%d training clips) %s %s seed %s: lr %g, best epoch %d", wc.n,
             len(data["train"].clips), wc.inp, wc.arch, wc.seed, lr, best)  # fmt: skip
