# Issue 13's coupling sweep, its own target (`snakemake --cores 2 coupling_sweep`), not in `all`:
# the default corpus's faces rebuilt at each coupling of the fixed grid (coupling_sweep.coupling;
# the paths write it as rho<coupling>) from the stored ground truth
# (same voices), coded from the true landmarks (the AAM's shape codes, no fitting), BBF trained
# on both inputs for every seed; CORR(proposed) - CORR(phoneme-based) beside the oracle headroom.
if SYNTHETIC and SWEEP:

    rule sweep_codes:
        input:
            truth=expand(f"{ROOT}/GroundTruth/{SPK}/{{clip}}.npz", clip=CLIPS),
            model=f"{RESULTS}/aam/model.npz",
        output:
            codes=directory(f"{RESULTS}/sweep/rho{{rho}}/codes"),
            shares=f"{RESULTS}/sweep/rho{{rho}}/budget.tsv",
            ceilings=f"{RESULTS}/sweep/rho{{rho}}/ceilings.tsv",
        log:
            f"{LOGS}/sweep_codes/rho{{rho}}.log",
        benchmark:
            f"{BENCH}/sweep_codes/rho{{rho}}.tsv"
        conda:
            ENV
        threads: 1
        resources:
            mem_mb=3000,
            runtime=20,
        params:
            synthetic=synthetic_settings(),
            split=config["split"],
            speaker=SPK,
            clip_split=SPLIT,
        script:
            "../scripts/sweep_codes.py"

    rule sweep_train:
        input:
            unpack(sweep_training_data),
        output:
            f"{RESULTS}/sweep/rho{{rho}}/{{inp}}_{{arch}}_s{{seed}}.npz",
        log:
            f"{LOGS}/sweep_train/rho{{rho}}_{{inp}}_{{arch}}_s{{seed}}.log",
        benchmark:
            f"{BENCH}/sweep_train/rho{{rho}}_{{inp}}_{{arch}}_s{{seed}}.tsv"
        priority: training_priority
        conda:
            ENV
        threads: 1
        resources:
            mem_mb=3000,
            runtime=120,
            gpu=GPU,
        params:
            train=TRAIN_RECIPE,
            split=SPLIT,
            width=network_width,
            features=lambda wc: input_features(wc.inp),
        script:
            "../scripts/sweep_train.py"

    rule coupling_sweep:
        input:
            unpack(sweep_results),
        output:
            table=report(
                f"{RESULTS}/sweep/coupling_sweep.tsv",
                caption="../report/coupling_sweep.rst",
                category="6. Coupling sweep",
            ),
            figure=report(
                f"{RESULTS}/sweep/coupling_sweep.png",
                caption="../report/coupling_sweep.rst",
                category="6. Coupling sweep",
            ),
            per_clip=f"{RESULTS}/sweep/per_clip.tsv",
        log:
            f"{LOGS}/coupling_sweep.log",
        benchmark:
            f"{BENCH}/coupling_sweep.tsv"
        conda:
            ENV
        threads: 1
        resources:
            mem_mb=2000,
            runtime=10,
        params:
            grid=SWEEP["coupling"],
            seeds=SWEEP["seeds"],
            arch=SWEEP["arch"],
            split=SPLIT,
            bootstrap=config["evaluate"]["bootstrap"],
        script:
            "../scripts/coupling_sweep.py"
