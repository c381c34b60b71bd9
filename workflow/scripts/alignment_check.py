"""The forced aligner checked on the default corpus, whose true phone times are known."""

from pathlib import Path

import pandas as pd

from talkinghead import alignment, phonetic, savee
from talkinghead.audio import load_audio
from talkinghead.runlog import rule_log


def clips(texts):
    """``(clip, signal, sr, text, true labels)`` of each clip's audio."""
    for wav in snakemake.input.audio:
        clip = savee.parse_clip_id(Path(wav).name).clip_id
        lab = Path(snakemake.params.labels) / Path(wav).with_suffix(".lab").name
        yield (clip, *load_audio(wav), texts[clip], phonetic.read_lab(lab))


with rule_log(snakemake) as log:
    texts = alignment.read_transcripts(snakemake.input.transcripts)
    summary, failed = alignment.check_alignment(clips(texts))
    for clip, reason in failed:
        log.warning("%s: %s", clip, reason)
    pd.DataFrame([summary]).to_csv(snakemake.output[0], sep="\t", index=False)
    log.info(
        "boundary error: median %.1f ms, p95 %.1f ms over %d boundaries of %d clips",
        summary["median_ms"],
        summary["p95_ms"],
        summary["n"],
        summary["clips"],
    )
