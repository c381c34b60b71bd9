"""Robust acoustic features (issue 16) of every clip and of seeded augmented renditions of the
training clips. Clips are heard in sessions (acoustic.session_features: the running
normalisation carried from clip to clip, as over the sentences of one long recording): the
training clips in a seeded order, ``session_clips`` a session, each augmented copy of a session
one drawn voice and recording path (renditions.tsv; the seeding: talkinghead.renditions); the
validation and the test clips one session each, never augmented."""

import numpy as np

from talkinghead import renditions
from talkinghead.acoustic import session_features
from talkinghead.frames import load_paired
from talkinghead.io import write_text_atomic
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    p = snakemake.params
    settings, aug = p.acoustic, dict(p.augment)
    seed, size, n_copies = aug.pop("seed"), aug.pop("session_clips"), aug.pop("copies")
    frames = dict(zip(p.clips, snakemake.input.frames, strict=True))
    outputs = dict(zip(p.clips, snakemake.output.features, strict=True))
    # (copy, clip) -> output path: the rule's augmented outputs, in rendition_keys' order
    keys = renditions.rendition_keys(n_copies, p.train_clips)
    copies = dict(zip(keys, snakemake.output.augmented, strict=True))
    sessions = renditions.robust_sessions(p.train_clips, p.val_clips, p.test_clips, seed, size)
    rows = [renditions.table_header()]
    n_aug = 0
    for j, session in enumerate(sessions):
        paired = [load_paired(frames[c]) for c in session]
        clips = [(c.audio, c.sr, c.frame_times) for c in paired]
        for clip, rows_of in zip(session, session_features(clips, p.fps, **settings), strict=True):
            np.save(outputs[clip], rows_of)
        for k in sorted({k for k, c in copies if c in session}):
            drawn = renditions.draw_session(aug, seed, k, j)
            heard = renditions.render_session(clips, drawn, seed, k, j)
            for clip, rows_of in zip(
                session, session_features(heard, p.fps, **settings), strict=True
            ):
                np.save(copies[k, clip], rows_of)
                n_aug += 1
            rows.append(renditions.table_row(j, k, session, drawn))
    write_text_atomic(snakemake.output.renditions, "\n".join(rows) + "\n")
    log.info("%d sessions, %d clips, %d augmented renditions", len(sessions), len(outputs), n_aug)
