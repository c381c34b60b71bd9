"""Triphone + position + emotion input of one clip (paper 4.1.2, the comparative method)."""

import numpy as np

from talkinghead import phonetic, savee
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    clip_id = snakemake.wildcards.clip
    with np.load(snakemake.input.frames) as clip:
        times = clip["frame_times"]
    phones = phonetic.read_phone_set(snakemake.input.phones)
    labels = phonetic.read_labels(snakemake.input.labels)
    if not labels:  # excluded by the aligner, with its reason in the label file and log
        features = np.zeros((0, phonetic.phonetic_dim(len(phones))), np.float32)
        log.warning("%s: no phone labels; the clip is excluded from the phonetic input", clip_id)
    else:
        edge = snakemake.params.edge_phone if snakemake.params.edge_phone in phones else None
        features = phonetic.phonetic_features(
            labels, times, phones, savee.clip_emotion_index(clip_id), edge_phone=edge
        )
    np.save(snakemake.output[0], features)
    log.info("%s: %d frames x %d dims (I = %d)", clip_id, *features.shape, len(phones))
