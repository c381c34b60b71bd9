"""The transcripts of a video corpus's CSV (corpus.labels), as the forced aligner reads them
(issue 25 item 2)."""

from talkinghead.io import write_text_atomic
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    text = snakemake.params.text
    write_text_atomic(snakemake.output[0], text, "video transcripts")
    log.info("%d transcripts", text.count("\n") - 1)
