"""Objective stand-ins for the user study (clearly not human results), per method."""

import numpy as np

from talkinghead import aam, dataset, objective, savee
from talkinghead.acoustic import FEATURE_NAMES
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    split = snakemake.params.split
    model = aam.load_model(snakemake.input.model)
    fitted = {dataset.clip_of(p): dataset.load_codes(p) for p in snakemake.input.codes}
    emotions = {c: savee.parse_clip_id(c).emotion for c in fitted}
    train = {c: y for c, y in fitted.items() if split[c] == "train"}
    test = sorted(c for c in fitted if split[c] == "test")
    codes = {"original": {c: fitted[c] for c in test}}
    for method in ("proposed", "phoneme"):
        with np.load(snakemake.input[method]) as data:
            codes[method] = {c: data[c] for c in test}
    landmarks = {
        m: {c: aam.decode_landmarks(model, y) for c, y in v.items()} for m, v in codes.items()
    }
    energy_col = FEATURE_NAMES.index("e")
    energy = {dataset.clip_of(p): np.load(p)[:, energy_col] for p in snakemake.input.features}
    classifier = objective.train_emotion_classifier(train, emotions)
    table = objective.objective_table(
        codes, landmarks, energy, emotions, classifier=classifier, fps=snakemake.params.fps
    )
    table.to_csv(snakemake.output[0], sep="\t")
    log.info("%s\n%s", table.attrs.get("note", ""), table.to_string())
