# Issue 27 item 3: the F0 input, a fixed ablation, its own target (`snakemake --cores 2
# f0_ablation`), not in `all`. BBF in every seed of train.seeds on three F0 column sets
# (talkinghead.f0_ablation): (a) the paper's, Table 1's own acoustic networks; (b) log F0
# interpolated plus a voicing flag, and (c) (b) relative to the clip's mean, both made from the
# paper's feature rows and trained by train.smk's train_network (inputs f0log and f0norm) with the
# acoustic networks' widths, learning rate and patience; scored as Table 1, compared in pairs.

#: The ablation's networks: BBF on each F0 input, every seed of train.
F0_ABLATION_NETS = [
    networks.network_name(inp, "BBF", seed)
    for inp in networks.F0_ABLATION_INPUTS
    for seed in SEEDS
]


rule f0_input_features:
    input:
        expand(f"{RESULTS}/features/acoustic/{{clip}}.npy", clip=CLIPS),
    output:
        f0log=expand(f"{RESULTS}/features/f0log/{{clip}}.npy", clip=CLIPS),
        f0norm=expand(f"{RESULTS}/features/f0norm/{{clip}}.npy", clip=CLIPS),
    log:
        f"{LOGS}/f0_input_features.log",
    benchmark:
        f"{BENCH}/f0_input_features.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        f0_min=config["acoustic"]["f0_min"],
    script:
        "../scripts/f0_input_features.py"


rule f0_ablation:
    input:
        predictions=expand(f"{RESULTS}/predictions/{{net}}.npz", net=F0_ABLATION_NETS),
        networks=expand(f"{RESULTS}/train/{{net}}.pt", net=F0_ABLATION_NETS),
        codes=expand(f"{RESULTS}/codes/{{clip}}.npz", clip=CLIPS),
        features=[
            f"{RESULTS}/features/{inp}/{CLIPS[0]}.npy"
            for inp in networks.F0_ABLATION_INPUTS
        ],
    output:
        table=report(
            f"{RESULTS}/f0_ablation/table.csv",
            caption="../report/f0_ablation.rst",
            category="5. Evaluation",
            subcategory="F0 ablation",
        ),
        differences=report(
            f"{RESULTS}/f0_ablation/differences.csv",
            caption="../report/f0_ablation.rst",
            category="5. Evaluation",
            subcategory="F0 ablation",
        ),
        markdown=report(
            f"{RESULTS}/f0_ablation/f0_ablation.md",
            caption="../report/f0_ablation.rst",
            category="5. Evaluation",
            subcategory="F0 ablation",
        ),
        per_clip=f"{RESULTS}/f0_ablation/per_clip.tsv",
    log:
        f"{LOGS}/f0_ablation.log",
    benchmark:
        f"{BENCH}/f0_ablation.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        split=SPLIT,
        networks=F0_ABLATION_NETS,
        bootstrap=config["evaluate"]["bootstrap"],
        headline=config["evaluate"]["headline"],
        corpus=CORPUS["name"],
        sr=MEDIA["sample_rate"],
    script:
        "../scripts/f0_ablation.py"
