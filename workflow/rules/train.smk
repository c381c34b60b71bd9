# Paper 2.2 and 4.2: FBF, BFF and BBF on each input, whole clips as sequences, masked MSE,
# RMSprop, early stopping on the validation clips; plus the causal network for streaming and
# the phones-only baseline. Every network once per training seed, one job each; the learning
# rate is probed once per feature set (first seed) and shared by every seed and layout.


rule select_lr:
    input:
        unpack(training_data),
    output:
        table=f"{RESULTS}/train/lr_{{inp}}.tsv",
        curves=report(
            f"{RESULTS}/train/lr_{{inp}}.png",
            caption="../report/select_lr.rst",
            category="4. Training",
            subcategory="Learning rate",
        ),
    log:
        f"{LOGS}/select_lr/{{inp}}.log",
    benchmark:
        f"{BENCH}/select_lr/{{inp}}.tsv"
    priority: PRIORITY["select_lr"]
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=3000,
        runtime=60,
        gpu=GPU,
    params:
        train=TRAIN_RECIPE,
        split=SPLIT,
        arch=lambda wc: ARCHS[-1],
        width=lambda wc: TRAIN["widths"][wc.inp][ARCHS[-1]],
    script:
        "../scripts/select_lr.py"


rule train_network:
    input:
        unpack(training_data),
        aam=f"{RESULTS}/aam/model.npz",  # the code's shape/appearance split, for the checkpoint
        lr=lambda wc: (
            f"{RESULTS}/train/lr_{hyper_features(wc.inp)}.tsv"
            if TRAIN["select_lr"]
            else []
        ),
    output:
        model=f"{RESULTS}/train/{{inp}}_{{arch}}_s{{seed}}.pt",
        history=f"{RESULTS}/train/{{inp}}_{{arch}}_s{{seed}}_history.tsv",
        predictions=f"{RESULTS}/predictions/{{inp}}_{{arch}}_s{{seed}}.npz",
        curve=report(
            f"{RESULTS}/train/{{inp}}_{{arch}}_s{{seed}}_loss.png",
            caption="../report/loss.rst",
            category="4. Training",
            subcategory="{inp}",
            labels={"input": "{inp}", "network": "{arch}", "seed": "{seed}"},
        ),
    log:
        f"{LOGS}/train_network/{{inp}}_{{arch}}_s{{seed}}.log",
    benchmark:
        f"{BENCH}/train_network/{{inp}}_{{arch}}_s{{seed}}.tsv"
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
        input_delay=network_input_delay,
        features=lambda wc: input_features(wc.inp),
        hyper=lambda wc: hyper_features(wc.inp),
        acoustic=acoustic_settings,
        drop_emotion=drop_emotion,
    script:
        "../scripts/train_network.py"
