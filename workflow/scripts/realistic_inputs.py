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
    frames = {dataset.clip_of(p): p for p in snakemake.input.frames}
    inputs, rows = {}, []
    for path in snakemake.input.labels:
        clip = dataset.clip_of(path)
        labels = phonetic.read_labels(path)
        row = {"clip": clip, "emotion": emotions[clip], "predicted_emotion": predicted[clip]}
        if not labels:
            log.warning("%s: the aligner gave no labels; left out of the realistic rows", clip)
            rows.append(row | {"n_phones": 0, "unmatched_phones": "", "included": False})
            continue
        with np.load(frames[clip]) as data:
            times = data["frame_times"]
        inputs[clip], unmatched = phonetic.realistic_phonetic_inputs(
            labels, times, phones, predicted[clip], snakemake.params.edge_phone
        )
        rows.append(
            row
            | {"n_phones": len(labels), "unmatched_phones": " ".join(unmatched), "included": True}
        )
    np.savez(snakemake.output.inputs, **inputs)
    table = pd.DataFrame(rows)
    table.to_csv(snakemake.output.table, sep="\t", index=False)
    accuracy = float((table["emotion"] == table["predicted_emotion"]).mean())
    log.info("audio emotion classifier: %.2f of %d test clips right\n%s", accuracy, len(table),
             table.to_string())  # fmt: skip
