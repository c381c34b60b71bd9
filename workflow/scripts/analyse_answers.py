"""The paper's questionnaire results (Figs. 6-8, the 77 % preference) from answer files."""

import json
from pathlib import Path

import pandas as pd

from talkinghead import study as q
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    design = json.loads((Path(snakemake.input.study) / "design.json").read_text())
    key = json.loads(Path(snakemake.input.key).read_text())
    answers, problems = q.load_answers(snakemake.params.answers, design, key)
    pd.DataFrame(problems, columns=["file", "reason"]).to_csv(
        snakemake.output.problems, sep="\t", index=False
    )
    for name, reason in problems:
        log.warning("left out %s: %s", name, reason)
    results = q.analyse(answers, key)
    Path(snakemake.output.results).write_text(json.dumps(results, indent=1, default=str))
    q.plot_fig6(results, snakemake.output.fig6)
    q.plot_fig7(results, snakemake.output.fig7)
    q.plot_fig8(results, snakemake.output.fig8)
    log.info("answers in %s: %s", snakemake.params.answers, results["status"])
