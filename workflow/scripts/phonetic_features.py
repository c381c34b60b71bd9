"""Triphone + position + emotion input of one job's clips (paper 4.1.2, the comparative method)."""

import numpy as np

from talkinghead import phonetic, savee
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    p, inp = snakemake.params, snakemake.input
    phones = phonetic.read_phone_set(inp.phones)
    edge = p.edge_phone if p.edge_phone in phones else None
    for clip_id, frames, label_file, out in zip(
        p.clips, inp.frames, inp.labels, snakemake.output, strict=True
    ):
        with np.load(frames) as clip:
            times = clip["frame_times"]
        labels = phonetic.read_labels(label_file)
        if not labels:  # excluded by the aligner, with its reason in the label file and log
            features = np.zeros((0, phonetic.phonetic_dim(len(phones))), np.float32)
            log.warning(
                "%s: no phone labels; the clip is excluded from the phonetic input", clip_id
            )
        else:
            features = phonetic.phonetic_features(
                labels, times, phones, savee.clip_emotion_index(clip_id), edge_phone=edge
            )
        np.save(out, features)
        log.info("%s: %d frames x %d dims (I = %d)", clip_id, *features.shape, len(phones))
