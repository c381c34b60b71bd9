# Issue 27 item 2: the learning curve, fixed in advance, its own target (`snakemake --cores 2
# learning_curve`), not in `all`. BBF on both inputs trained on N clips for each N and seed of
# learning_curve.grid (talkinghead.learning_curve), with the default run's chosen learning rates
# and patience, on codes from the true landmarks (the AAM's shape codes, no fitting), validated
# and tested on Table 1's clips. The clips beyond the corpus's own are new clips of the same
# generator (new corpus seeds), written without video; scored as Table 1, beside the oracle
# budget's lines, with the emotion stand-in on the predictions.
if SYNTHETIC and LEARNING_CURVE:

    rule learning_curve_clips:
        input:
            model=f"{RESULTS}/aam/model.npz",
            phones=f"{RESULTS}/features/phones.txt",
        output:
            directory(f"{RESULTS}/learning_curve/clips/{{part}}"),
        log:
            f"{LOGS}/learning_curve_clips/{{part}}.log",
        benchmark:
            f"{BENCH}/learning_curve_clips/{{part}}.tsv"
        wildcard_constraints:
            part=r"b[0-9]+g[0-9]+",
        conda:
            ENV
        threads: 1
        resources:
            mem_mb=2000,
            runtime=30,
        params:
            plans=learning_curve_clip_plans,
            synthetic=synthetic_settings(),
            acoustic=feature_settings("acoustic"),
            window_s=config["frames"]["window_s"],
            edge_phone=config["phonetic"]["silence_phone"],
        script:
            "../scripts/learning_curve_clips.py"

    rule learning_curve_codes:
        input:
            truth=expand(f"{ROOT}/GroundTruth/{SPK}/{{clip}}.npz", clip=CLIPS),
            model=f"{RESULTS}/aam/model.npz",
        output:
            directory(f"{RESULTS}/learning_curve/codes"),
        log:
            f"{LOGS}/learning_curve_codes.log",
        benchmark:
            f"{BENCH}/learning_curve_codes.tsv"
        conda:
            ENV
        threads: 1
        resources:
            mem_mb=2000,
            runtime=10,
        script:
            "../scripts/learning_curve_codes.py"

    rule learning_curve_train:
        input:
            unpack(learning_curve_training_data),
        output:
            f"{RESULTS}/learning_curve/n{{n}}/{{inp}}_{{arch}}_s{{seed}}.npz",
        log:
            f"{LOGS}/learning_curve_train/n{{n}}_{{inp}}_{{arch}}_s{{seed}}.log",
        benchmark:
            f"{BENCH}/learning_curve_train/n{{n}}_{{inp}}_{{arch}}_s{{seed}}.tsv"
        wildcard_constraints:
            n=r"[0-9]+",
        priority: training_priority
        conda:
            ENV
        threads: 1
        resources:
            mem_mb=4000,
            runtime=120,
            gpu=GPU,
        params:
            train=TRAIN_RECIPE,
            split=learning_curve_split,
            width=lambda wc: TRAIN["widths"][hyper_features(wc.inp)][wc.arch],
            features=lambda wc: input_features(wc.inp),
        script:
            "../scripts/learning_curve_train.py"

    rule learning_curve:
        input:
            unpack(learning_curve_results),
        output:
            table=report(
                f"{RESULTS}/learning_curve/table.tsv",
                caption="../report/learning_curve.rst",
                category="7. Learning curve",
            ),
            figure=report(
                f"{RESULTS}/learning_curve/learning_curve.png",
                caption="../report/learning_curve.rst",
                category="7. Learning curve",
            ),
            markdown=report(
                f"{RESULTS}/learning_curve/learning_curve.md",
                caption="../report/learning_curve.rst",
                category="7. Learning curve",
            ),
            differences=f"{RESULTS}/learning_curve/differences.tsv",
            trend=f"{RESULTS}/learning_curve/trend.tsv",
            per_clip=f"{RESULTS}/learning_curve/per_clip.tsv",
        log:
            f"{LOGS}/learning_curve.log",
        benchmark:
            f"{BENCH}/learning_curve.tsv"
        conda:
            ENV
        threads: 1
        resources:
            mem_mb=2000,
            runtime=10,
        params:
            runs=lambda wc: learning_curve_design().runs,
            arch=LEARNING_CURVE.get("arch", "BBF"),
            split=SPLIT,
            bootstrap=config["evaluate"]["bootstrap"],
            headline=config["evaluate"]["headline"],
            corpus=CORPUS["name"],
        script:
            "../scripts/learning_curve.py"
