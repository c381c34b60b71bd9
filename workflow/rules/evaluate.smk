# Paper 4.3: CORR of every network on the test clips, Table 1 beside the paper's, the spread
# over clips (bootstrap) and seeds, the AAM ceiling, and the figures.


rule evaluate:
    input:
        predictions=expand(f"{RESULTS}/predictions/{{net}}.npz", net=NETWORKS),
        networks=expand(f"{RESULTS}/train/{{net}}.pt", net=NETWORKS),
        codes=expand(f"{RESULTS}/codes/{{clip}}.npz", clip=CLIPS),
        ceiling=f"{RESULTS}/aam/true_codes.npz" if SYNTHETIC else [],
    output:
        table=report(
            f"{RESULTS}/evaluate/table1.csv",
            caption="../report/table1.rst",
            category="5. Evaluation",
        ),
        markdown=f"{RESULTS}/evaluate/table1.md",
        per_clip=f"{RESULTS}/evaluate/per_clip.tsv",
        findings=f"{RESULTS}/evaluate/findings.json",
        bars=report(
            f"{RESULTS}/evaluate/corr_bars.png",
            caption="../report/corr_bars.rst",
            category="5. Evaluation",
        ),
        emotions=report(
            f"{RESULTS}/evaluate/corr_per_emotion.png",
            caption="../report/corr_per_emotion.rst",
            category="5. Evaluation",
        ),
        trajectories=report(
            f"{RESULTS}/evaluate/trajectories.png",
            caption="../report/trajectories.rst",
            category="5. Evaluation",
        ),
    log:
        f"{LOGS}/evaluate.log",
    benchmark:
        f"{BENCH}/evaluate.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        split=SPLIT,
        networks=NETWORKS,
        bootstrap=config["evaluate"]["bootstrap"],
        corpus=CORPUS["name"],
        fps=config["synthetic"]["fps"],
        sr=config["synthetic"]["sample_rate"],
    script:
        "../scripts/evaluate.py"


EVAL_TARGETS = [f"{RESULTS}/evaluate/table1.csv"]
