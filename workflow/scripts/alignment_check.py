"""The forced aligner checked on the default corpus, whose true phone times are known."""

from pathlib import Path

import numpy as np
import pandas as pd

from talkinghead import alignment, phonetic, savee
from talkinghead.audio import load_audio
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    texts = alignment.read_transcripts(snakemake.input.transcripts)
    errors, failed = [], []
    for wav in snakemake.input.audio:
        clip = savee.parse_clip_id(Path(wav).name).clip_id
        truth = phonetic.read_lab(
            Path(snakemake.params.labels) / Path(wav).with_suffix(".lab").name
        )
        signal, sr = load_audio(wav)
        try:
            errors.append(
                alignment.boundary_errors(truth, alignment.align(signal, sr, texts[clip]))
            )
        except alignment.AlignmentError as exc:
            failed.append(clip)
            log.warning("%s: %s", clip, exc)
    summary = alignment.alignment_report(np.concatenate(errors) if errors else np.zeros(0))
    summary.update(clips=len(errors), failed=len(failed), target_median_ms=20.0)
    pd.DataFrame([summary]).to_csv(snakemake.output[0], sep="\t", index=False)
    log.info(
        "boundary error: median %.1f ms, p95 %.1f ms over %d boundaries of %d clips",
        summary["median_ms"],
        summary["p95_ms"],
        summary["n"],
        len(errors),
    )
