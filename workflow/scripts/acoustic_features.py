"""The 40-dim acoustic features of one clip, one row per paired frame (paper 3.1)."""

import numpy as np

from talkinghead.acoustic import acoustic_features
from talkinghead.frames import load_paired
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    clip = load_paired(snakemake.input[0])  # the speech is read from the clip's own files
    audio, sr, times = clip.audio, clip.sr, clip.frame_times
    features = acoustic_features(
        audio, sr, times, window_s=snakemake.params.window_s, **snakemake.params.acoustic
    )
    np.save(snakemake.output[0], features)
    voiced = float(np.mean(features[:, -1] > 0))
    log.info("%d frames x %d dims; %.0f %% voiced", *features.shape, 100 * voiced)
