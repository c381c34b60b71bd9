# Issue 13: what the default corpus lets speech add. The oracle budget (the drivers' shares of
# the shape-code variance and the best CORR from the label, the phones, both, and everything
# the voice carries), read beside Table 1; the per-emotion voice profiles measured with the
# project's own F0 and energy; issue 27's driver-by-driver account of Table 1's networks.


rule voice_profile:
    input:
        features=expand(f"{RESULTS}/features/acoustic/{{clip}}.npy", clip=CLIPS),
        labels=[label_path(c) for c in CLIPS],
    output:
        per_clip=f"{RESULTS}/oracle/voice_per_clip.tsv",
        profile=report(
            f"{RESULTS}/oracle/voice_profile.tsv",
            caption="../report/voice_profile.rst",
            category="1. Corpus",
        ),
    log:
        f"{LOGS}/voice_profile.log",
    benchmark:
        f"{BENCH}/voice_profile.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        clips=CLIPS,
        silence=config["phonetic"]["silence_phone"],
    script:
        "../scripts/voice_profile.py"


if SYNTHETIC:

    rule oracle_budget:
        input:
            truth=expand(f"{ROOT}/GroundTruth/{SPK}/{{clip}}.npz", clip=CLIPS),
            model=f"{RESULTS}/aam/model.npz",
        output:
            shares=report(
                f"{RESULTS}/oracle/budget.tsv",
                caption="../report/oracle_budget.rst",
                category="5. Evaluation",
            ),
            ceilings=report(
                f"{RESULTS}/oracle/ceilings.tsv",
                caption="../report/oracle_ceilings.rst",
                category="5. Evaluation",
            ),
            figure=report(
                f"{RESULTS}/oracle/budget.png",
                caption="../report/oracle_budget.rst",
                category="5. Evaluation",
            ),
        log:
            f"{LOGS}/oracle_budget.log",
        benchmark:
            f"{BENCH}/oracle_budget.tsv"
        conda:
            ENV
        threads: 1
        resources:
            mem_mb=3000,
            runtime=20,
        params:
            split=SPLIT,
            corpus=CORPUS["name"],
        script:
            "../scripts/oracle_budget.py"

    rule driver_account:
        input:
            truth=expand(f"{ROOT}/GroundTruth/{SPK}/{{clip}}.npz", clip=CLIPS),
            model=f"{RESULTS}/aam/model.npz",
            predictions=expand(f"{RESULTS}/predictions/{{net}}.npz", net=NETWORKS),
        output:
            table=report(
                f"{RESULTS}/oracle/driver_account.tsv",
                caption="../report/driver_account.rst",
                category="5. Evaluation",
            ),
            figure=report(
                f"{RESULTS}/oracle/driver_account.png",
                caption="../report/driver_account.rst",
                category="5. Evaluation",
            ),
        log:
            f"{LOGS}/driver_account.log",
        benchmark:
            f"{BENCH}/driver_account.tsv"
        conda:
            ENV
        threads: 1
        resources:
            mem_mb=3000,
            runtime=20,
        params:
            split=SPLIT,
            networks=NETWORKS,
            oracles=["phones_only", "phones_label", "voice_all"],
            corpus=CORPUS["name"],
        script:
            "../scripts/driver_account.py"
