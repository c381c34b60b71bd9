"""The 40-dim acoustic features of one job's clips, one row per paired frame (paper 3.1)."""

import numpy as np

from talkinghead.acoustic import acoustic_features
from talkinghead.frames import load_paired
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    p = snakemake.params
    for clip_id, path, out in zip(p.clips, snakemake.input, snakemake.output, strict=True):
        clip = load_paired(path)  # the speech is read from the clip's own files
        features = acoustic_features(
            clip.audio, clip.sr, clip.frame_times, window_s=p.window_s, **p.acoustic
        )
        np.save(out, features)
        voiced = float(np.mean(features[:, -1] > 0))
        log.info("%s: %d frames x %d dims; %.0f %% voiced", clip_id, *features.shape, 100 * voiced)
