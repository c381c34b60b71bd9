"""Robust acoustic features of every clip and of seeded augmented renditions of the training
clips (issue 16); each rendition's drawn parameters a row of renditions.tsv."""

import zlib
from pathlib import Path

import numpy as np

from talkinghead.acoustic import acoustic_features
from talkinghead.augment import augment_clip
from talkinghead.frames import load_paired
from talkinghead.io import write_text_atomic
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    settings, aug = snakemake.params.acoustic, dict(snakemake.params.augment)
    seed = aug.pop("seed")
    aug.pop("copies")
    wanted = {}  # clip -> [(copy, output path)], from features/robust_aug/<copy>/<clip>.npy
    for path in snakemake.output.augmented:
        wanted.setdefault(Path(path).stem, []).append((int(Path(path).parent.name), path))
    rows = ["clip\tcopy\tsemitones\talpha\tvia_sr\tsnr_db\tpeak_db"]
    for clip_id, frames_path, out in zip(
        snakemake.params.clips, snakemake.input.frames, snakemake.output.features, strict=True
    ):
        clip = load_paired(frames_path)
        np.save(out, acoustic_features(clip.audio, clip.sr, clip.frame_times, **settings))
        for k, path in sorted(wanted.get(clip_id, [])):
            # seeded by the config's seed, the copy and the clip's name (order-independent)
            seq = [seed, k, zlib.crc32(clip_id.encode())]
            signal, drawn = augment_clip(clip.audio, clip.sr, seq, aug)
            np.save(path, acoustic_features(signal, clip.sr, clip.frame_times, **settings))
            rows.append("\t".join([clip_id, str(k), *(str(v) for v in drawn.values())]))
    write_text_atomic(snakemake.output.renditions, "\n".join(rows) + "\n")
    log.info("%d clips, %d augmented renditions", len(snakemake.params.clips), len(rows) - 1)
