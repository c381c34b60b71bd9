"""The video corpus's report: the clips left out (one table) and the parts of the paper that
a corpus without labels leaves out, each with the reason (issue 25 item 2)."""

from talkinghead import videos
from talkinghead.io import write_text_atomic
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    p = snakemake.params
    excluded = [r for r in p.screen if r["reason"]]
    write_text_atomic(
        snakemake.output.excluded, videos.excluded_table_text(excluded), "excluded clips"
    )
    text = videos.report_text(p.screen, p.omissions, snakemake.input[0])
    write_text_atomic(snakemake.output.report, text, "video corpus report")
    log.info("%d of %d clips left out", len(excluded), len(p.screen))
