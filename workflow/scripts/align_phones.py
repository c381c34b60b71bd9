"""Phone labels of one SAVEE clip by forced alignment of its transcript (pocketsphinx).

A clip with no transcript, or whose alignment fails, gets an empty label file whose comment
line says why; the phonetic stage excludes it by name. Nothing is filled in.
"""

from pathlib import Path

from talkinghead import alignment, phonetic
from talkinghead.audio import load_audio
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    clip = snakemake.wildcards.clip
    out = Path(snakemake.output[0])
    path = snakemake.input.transcripts
    texts = alignment.read_transcripts(path) if path else None
    labels, reason = alignment.align_clip(
        clip, texts, lambda: load_audio(snakemake.input.get("audio") or snakemake.input.video)
    )
    if labels:
        phonetic.write_lab(out, labels)
        log.info("%s: aligned", clip)
    else:
        out.write_text(f"# excluded: {reason}\n")
        log.warning("%s: excluded from the phonetic input: %s", clip, reason)
