# Paper 4.3: CORR of every network on the test clips, Table 1 beside the paper's (mean, SD and
# interval over seeds and clips, both readings of CORR, paired differences and verdicts), the
# baselines (label only, phones only, realistic phoneme-based), the AAM ceiling, breakdowns per
# emotion and code dimension, and the comparison with the committed reference run.


rule realistic_inputs:
    input:
        labels=expand(f"{RESULTS}/realistic/labels/{{clip}}.lab", clip=TEST_CLIPS),
        frames=frames_of(TEST_CLIPS),
        phones=f"{RESULTS}/features/phones.txt",
        acoustic=expand(
            f"{RESULTS}/features/acoustic/{{clip}}.npy", clip=TRAIN_CLIPS + TEST_CLIPS
        ),
    output:
        inputs=f"{RESULTS}/evaluate/realistic_inputs.npz",
        table=report(
            f"{RESULTS}/evaluate/realistic_inputs.tsv",
            caption="../report/realistic_inputs.rst",
            category="5. Evaluation",
        ),
    log:
        f"{LOGS}/realistic_inputs.log",
    benchmark:
        f"{BENCH}/realistic_inputs.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        split=SPLIT,
        edge_phone=config["phonetic"]["silence_phone"],
    script:
        "../scripts/realistic_inputs.py"


rule evaluate:
    input:
        predictions=expand(f"{RESULTS}/predictions/{{net}}.npz", net=NETWORKS),
        networks=expand(f"{RESULTS}/train/{{net}}.pt", net=NETWORKS),
        codes=expand(f"{RESULTS}/codes/{{clip}}.npz", clip=CLIPS),
        ceiling=f"{RESULTS}/aam/true_codes.npz" if SYNTHETIC else [],
        realistic=(
            f"{RESULTS}/evaluate/realistic_inputs.npz" if realistic_baseline() else []
        ),
    output:
        table=report(
            f"{RESULTS}/evaluate/table1.csv",
            caption="../report/table1.rst",
            category="5. Evaluation",
        ),
        markdown=report(
            f"{RESULTS}/evaluate/table1.md",
            caption="../report/table1_md.rst",
            category="5. Evaluation",
        ),
        differences=report(
            f"{RESULTS}/evaluate/differences.csv",
            caption="../report/differences.rst",
            category="5. Evaluation",
        ),
        per_clip=f"{RESULTS}/evaluate/per_clip.tsv",
        findings=f"{RESULTS}/evaluate/findings.json",
        by_emotion=report(
            f"{RESULTS}/evaluate/corr_per_emotion.csv",
            caption="../report/corr_per_emotion.rst",
            category="5. Evaluation",
        ),
        by_dimension=report(
            f"{RESULTS}/evaluate/corr_per_dimension.csv",
            caption="../report/corr_per_dimension.rst",
            category="5. Evaluation",
        ),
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
        dimensions=report(
            f"{RESULTS}/evaluate/corr_per_dimension.png",
            caption="../report/corr_per_dimension.rst",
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
        seeds=SEEDS,
        bootstrap=config["evaluate"]["bootstrap"],
        headline=config["evaluate"]["headline"],
        corpus=CORPUS["name"],
        fps=MEDIA["fps"],
        sr=MEDIA["sample_rate"],
    script:
        "../scripts/evaluate.py"


rule compare_reference:
    input:
        unpack(reference_stages),
        checkpoints=expand(f"{RESULTS}/train/{{net}}.pt", net=NETWORKS),
        per_clip=f"{RESULTS}/evaluate/per_clip.tsv",
        table=f"{RESULTS}/evaluate/table1.csv",
    output:
        snapshot=f"{RESULTS}/reference/snapshot.json",
        comparison=f"{RESULTS}/reference/comparison.json",
        markdown=report(
            f"{RESULTS}/reference/comparison.md",
            caption="../report/reference.rst",
            category="5. Evaluation",
        ),
    log:
        f"{LOGS}/compare_reference.log",
    benchmark:
        f"{BENCH}/compare_reference.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        stages=list(reference_stages()),
        reference=REFERENCE,
        corpus=CORPUS["name"],
    script:
        "../scripts/compare_reference.py"


rule reference_snapshot:
    input:
        snapshot=f"{RESULTS}/reference/snapshot.json",
    output:
        REFERENCE,
    log:
        f"{LOGS}/reference_snapshot.log",
    benchmark:
        f"{BENCH}/reference_snapshot.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    script:
        "../scripts/reference_snapshot.py"
