"""One talking head decoded through the AAM, with the clip's speech and silent (paper 4.4)."""

import numpy as np

from talkinghead import aam
from talkinghead.frames import load_paired
from talkinghead.runlog import rule_log
from talkinghead.video import write_video

with rule_log(snakemake) as log:
    clip, method = snakemake.wildcards.clip, snakemake.wildcards.method
    model = aam.load_model(snakemake.input.model)
    with np.load(snakemake.input.codes) as data:
        codes = data["codes"] if method == "original" else data[clip]
    paired = load_paired(snakemake.input.frames)  # the speech is read from the clip
    audio, sr, fps = paired.audio, paired.sr, paired.fps
    frames = aam.decode(model, codes)
    write_video(snakemake.output.voice, frames, fps, audio=(audio, sr))
    write_video(snakemake.output.silent, frames, fps)
    log.info("%s %s: %d frames at %g fps", clip, method, len(frames), fps)
