# The open issue's Table 1 under both feature sets, its own target (`snakemake --cores 2
# robust_table1`), not in `all`: the robust input (robust.smk's features, train.smk's
# train_network) trained in every Table 1 layout and seed, scored on Table 1's test clips with
# its metrics and bootstrap beside the paper's acoustic networks, and robust minus paper per
# layout. Table 1 itself keeps the paper's features; robust_FBF_s0 is shared with the default run.

#: The networks of the robust Table 1: both feature sets, every layout and seed of train.
ROBUST_TABLE_NETS = [
    networks.network_name(inp, arch, seed)
    for inp in ("acoustic", "robust")
    for arch in ARCHS
    for seed in SEEDS
]


rule robust_table1:
    input:
        predictions=expand(f"{RESULTS}/predictions/{{net}}.npz", net=ROBUST_TABLE_NETS),
        networks=expand(f"{RESULTS}/train/{{net}}.pt", net=ROBUST_TABLE_NETS),
        codes=expand(f"{RESULTS}/codes/{{clip}}.npz", clip=CLIPS),
    output:
        table=report(
            f"{RESULTS}/robust/table1_robust.csv",
            caption="../report/robust_table1.rst",
            category="5. Evaluation",
        ),
        differences=report(
            f"{RESULTS}/robust/differences_robust.csv",
            caption="../report/robust_table1_differences.rst",
            category="5. Evaluation",
        ),
        markdown=report(
            f"{RESULTS}/robust/table1_robust.md",
            caption="../report/robust_table1_md.rst",
            category="5. Evaluation",
        ),
        per_clip=f"{RESULTS}/robust/per_clip.tsv",
    log:
        f"{LOGS}/robust_table1.log",
    benchmark:
        f"{BENCH}/robust_table1.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        split=SPLIT,
        networks=ROBUST_TABLE_NETS,
        bootstrap=config["evaluate"]["bootstrap"],
        headline=config["evaluate"]["headline"],
        corpus=CORPUS["name"],
        sr=MEDIA["sample_rate"],
        exported=EXPORTED_VARIANT,
    script:
        "../scripts/robust_table1.py"
