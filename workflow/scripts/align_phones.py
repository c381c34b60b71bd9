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
    if not snakemake.input.transcripts:
        reason = "no transcripts file configured (corpus.transcripts)"
    else:
        texts = alignment.read_transcripts(snakemake.input.transcripts)
        reason = None if clip in texts else "no transcript for this clip"
    if reason is None:
        signal, sr = load_audio(snakemake.input.get("audio") or snakemake.input.video)
        try:
            phonetic.write_lab(out, alignment.align(signal, sr, texts[clip]))
            log.info("%s: aligned", clip)
        except alignment.AlignmentError as exc:
            reason = f"alignment failed: {exc}"
    if reason is not None:
        out.write_text(f"# excluded: {reason}\n")
        log.warning("%s: excluded from the phonetic input: %s", clip, reason)
