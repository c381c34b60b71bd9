"""The video corpus's report: the clips left out (one table), the clips' names, the forced
alignment's outcome, and the parts of the paper that the labels given leave out, each with
the reason (issue 25 item 2)."""

from talkinghead import dataset, videos
from talkinghead.io import write_text_atomic
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    p = snakemake.params
    excluded = [r for r in p.screen if r["reason"]]
    write_text_atomic(
        snakemake.output.excluded, videos.excluded_table_text(excluded), "excluded clips"
    )
    labels = snakemake.input.labels
    alignment = {dataset.clip_of(path): videos.alignment_outcome(path) for path in labels}
    text = videos.report_text(p.screen, p.omissions, snakemake.input[0], alignment)
    write_text_atomic(snakemake.output.report, text, "video corpus report")
    log.info("%d of %d clips left out", len(excluded), len(p.screen))
