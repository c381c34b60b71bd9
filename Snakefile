# Speech-driven talking heads with expression and intonation: the whole paper as one DAG.
# Stages live in workflow/rules/, one file each, in the paper's order; helpers in common.smk.
from snakemake.utils import min_version, validate

min_version("9.0")


configfile: f"{workflow.basedir}/config/config.yaml"


validate(config, "config/schema.yaml")


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"


wildcard_constraints:
    clip="|".join(CLIPS),
    arch="[BFU]+",
    inp=networks.input_pattern(),
    seed=r"\d+",
    stem="(sa|su|a|d|f|h|n)[0-9]{2}",
    rho=r"[0-9]+\.[0-9]+",


include: "workflow/rules/corpus.smk"
include: "workflow/rules/landmarks.smk"
include: "workflow/rules/aam.smk"
include: "workflow/rules/render.smk"
include: "workflow/rules/features.smk"
include: "workflow/rules/robust.smk"
include: "workflow/rules/train.smk"
include: "workflow/rules/evaluate.smk"
include: "workflow/rules/oracle.smk"
include: "workflow/rules/sweep.smk"
include: "workflow/rules/robust_table.smk"
include: "workflow/rules/f0_ablation.smk"
include: "workflow/rules/learning_curve.smk"
include: "workflow/rules/stimuli.smk"
include: "workflow/rules/synthesize.smk"


rule all:
    default_target: True
    input:
        all_targets(),
