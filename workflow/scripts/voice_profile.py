"""Per-emotion voice profiles from the acoustic features and phone labels (issue 13)."""

import numpy as np

from talkinghead.phonetic import read_labels
from talkinghead.runlog import rule_log
from talkinghead.savee import EMOTIONS, parse_clip_id
from talkinghead.voice_profile import corpus_profile

with rule_log(snakemake) as log:
    clips = snakemake.params.clips
    features = {c: np.load(p) for c, p in zip(clips, snakemake.input.features, strict=True)}
    labels = {c: read_labels(p) for c, p in zip(clips, snakemake.input.labels, strict=True)}
    emotions = {c: EMOTIONS[parse_clip_id(c).emotion] for c in clips}
    per_clip, profile = corpus_profile(features, labels, emotions, snakemake.params.silence)
    per_clip.to_csv(snakemake.output.per_clip, sep="\t", index=False, float_format="%.4f")
    profile.to_csv(snakemake.output.profile, sep="\t", index=False, float_format="%.4f")
    log.info("\n%s", profile.to_string(index=False))
