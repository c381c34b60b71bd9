"""The realistic comparative method's test inputs: aligner phones + an audio emotion classifier.

The classifier (linear discriminant analysis on each clip's mean and SD of the acoustic
features, deterministic) is trained on the training clips only; the phones come from the
forced aligner run on the test clips' transcripts.
"""

import numpy as np
import pandas as pd

from talkinghead import dataset, objective, phonetic, savee
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    split = snakemake.params.split
    acoustic = {dataset.clip_of(p): np.load(p) for p in snakemake.input.acoustic}
    emotions = {c: savee.parse_clip_id(c).emotion for c in acoustic}
    train = {c: x for c, x in acoustic.items() if split[c] == "train"}
    classifier = objective.train_emotion_classifier(train, emotions)
    test = {c: x for c, x in acoustic.items() if split[c] == "test"}
    predicted = objective.predict_emotions(classifier, test)
    phones = phonetic.read_phone_set(snakemake.input.phones)
    labels = {dataset.clip_of(p): phonetic.read_labels(p) for p in snakemake.input.labels}
    times = {}
    for path in snakemake.input.frames:
        with np.load(path) as data:
            times[dataset.clip_of(path)] = data["frame_times"]
    inputs, rows = phonetic.realistic_test_inputs(
        labels, times, phones, predicted, snakemake.params.edge_phone
    )
    for row in rows:
        if not row["included"]:
            log.warning(
                "%s: the aligner gave no labels; left out of the realistic rows", row["clip"]
            )
    np.savez(snakemake.output.inputs, **inputs)
    table = pd.DataFrame(rows)
    table.to_csv(snakemake.output.table, sep="\t", index=False)
    accuracy = float((table["emotion"] == table["predicted_emotion"]).mean())
    log.info("audio emotion classifier: %.2f of %d test clips right\n%s", accuracy, len(table),
             table.to_string())  # fmt: skip
