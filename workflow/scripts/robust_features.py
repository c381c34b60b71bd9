"""Robust acoustic features (issue 16) of every clip and of seeded augmented renditions of the
training clips. Clips are heard in sessions (acoustic.session_features: the running
normalisation carried from clip to clip, as over the sentences of one long recording): the
training clips in a seeded order, ``session_clips`` a session, each augmented copy of a session
one drawn voice and recording path (renditions.tsv); the validation and the test clips one
session each, never augmented."""

from pathlib import Path

import numpy as np

from talkinghead import experiment as ex
from talkinghead.acoustic import session_features
from talkinghead.augment import apply_rendition, draw_rendition
from talkinghead.frames import load_paired
from talkinghead.io import write_text_atomic
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    settings, aug = snakemake.params.acoustic, dict(snakemake.params.augment)
    seed, size = aug.pop("seed"), aug.pop("session_clips")
    aug.pop("copies")
    fps = snakemake.params.fps
    frames = dict(zip(snakemake.params.clips, snakemake.input.frames, strict=True))
    outputs = dict(zip(snakemake.params.clips, snakemake.output.features, strict=True))
    copies = {}  # (copy, clip) -> output path, from features/robust_aug/<copy>/<clip>.npy
    for path in snakemake.output.augmented:
        copies[int(Path(path).parent.name), Path(path).stem] = path
    p = snakemake.params
    sessions = ex.robust_sessions(p.train_clips, p.val_clips, p.test_clips, seed, size)
    rows = ["session\tcopy\tclips\t" + "\t".join(draw_rendition(np.random.default_rng(0)))]
    n_aug = 0
    for j, session in enumerate(sessions):
        paired = [load_paired(frames[c]) for c in session]
        clips = [(p.audio, p.sr, p.frame_times) for p in paired]
        for clip, rows_of in zip(session, session_features(clips, fps, **settings), strict=True):
            np.save(outputs[clip], rows_of)
        for k in sorted({k for k, c in copies if c in session}):
            drawn = draw_rendition(np.random.default_rng([seed, k, j]), aug)
            heard = [
                (apply_rendition(a, sr, drawn, np.random.default_rng([seed, k, j, i])), sr, t)
                for i, (a, sr, t) in enumerate(clips)
            ]
            for clip, rows_of in zip(
                session, session_features(heard, fps, **settings), strict=True
            ):
                np.save(copies[k, clip], rows_of)
                n_aug += 1
            rows.append("\t".join([str(j), str(k), ",".join(session), *map(str, drawn.values())]))
    write_text_atomic(snakemake.output.renditions, "\n".join(rows) + "\n")
    log.info("%d sessions, %d clips, %d augmented renditions", len(sessions), len(outputs), n_aug)
