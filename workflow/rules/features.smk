# Paper 3.1 and 4.1.2: the two inputs of the networks, one row per video frame. Acoustic:
# (c; e; dc; de; d2c; d2e; z), 40 dims. Phonetic: triphone + position + emotion, 3I+3+J dims.


for group, clips in CLIP_GROUPS.items():

    rule:
        name:
            f"acoustic_features_{group}"
        input:
            frames_of(clips),
        output:
            expand(f"{RESULTS}/features/acoustic/{{clip}}.npy", clip=clips),
        log:
            f"{LOGS}/acoustic_features/{group}.log",
        benchmark:
            f"{BENCH}/acoustic_features/{group}.tsv"
        conda:
            ENV
        threads: 1
        resources:
            mem_mb=1000,
            runtime=5,
        params:
            clips=clips,
            acoustic=feature_settings("acoustic"),
            window_s=config["frames"]["window_s"],
        script:
            "../scripts/acoustic_features.py"


rule align_phones:
    input:
        unpack(clip_media),
        transcripts=CORPUS["transcripts"] or [],
    output:
        f"{RESULTS}/labels/{{clip}}.lab",
    log:
        f"{LOGS}/align_phones/{{clip}}.log",
    benchmark:
        f"{BENCH}/align_phones/{{clip}}.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    script:
        "../scripts/align_phones.py"


rule align_realistic:
    input:
        unpack(clip_media),
        transcripts=transcripts_path() or [],
    output:
        f"{RESULTS}/realistic/labels/{{clip}}.lab",
    log:
        f"{LOGS}/align_realistic/{{clip}}.log",
    benchmark:
        f"{BENCH}/align_realistic/{{clip}}.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    script:
        "../scripts/align_phones.py"


rule phone_set:
    input:
        labels=[label_path(c) for c in CLIPS],
    output:
        report(
            f"{RESULTS}/features/phones.txt",
            caption="../report/phones.rst",
            category="3. Input features",
        ),
    log:
        f"{LOGS}/phone_set.log",
    benchmark:
        f"{BENCH}/phone_set.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    script:
        "../scripts/phone_set.py"


for group, clips in CLIP_GROUPS.items():

    rule:
        name:
            f"phonetic_features_{group}"
        input:
            frames=frames_of(clips),
            labels=[label_path(c) for c in clips],
            phones=f"{RESULTS}/features/phones.txt",
        output:
            expand(f"{RESULTS}/features/phonetic/{{clip}}.npy", clip=clips),
        log:
            f"{LOGS}/phonetic_features/{group}.log",
        benchmark:
            f"{BENCH}/phonetic_features/{group}.tsv"
        conda:
            ENV
        threads: 1
        resources:
            mem_mb=500,
            runtime=5,
        params:
            clips=clips,
            edge_phone=config["phonetic"]["silence_phone"],
        script:
            "../scripts/phonetic_features.py"


rule feature_stats:
    input:
        expand(f"{RESULTS}/features/{{{{inp}}}}/{{clip}}.npy", clip=TRAIN_CLIPS),
    output:
        f"{RESULTS}/features/{{inp}}_stats.npz",
    log:
        f"{LOGS}/feature_stats/{{inp}}.log",
    benchmark:
        f"{BENCH}/feature_stats/{{inp}}.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    script:
        "../scripts/feature_stats.py"


rule alignment_check:
    input:
        audio=[
            audio_path(c) or video_path(c)
            for c in sorted(CLIPS)[: config["phonetic"]["alignment_check_clips"]]
        ],
        transcripts=f"{ROOT}/transcripts.tsv",
    output:
        report(
            f"{RESULTS}/features/alignment_check.tsv",
            caption="../report/alignment_check.rst",
            category="3. Input features",
        ),
    log:
        f"{LOGS}/alignment_check.log",
    benchmark:
        f"{BENCH}/alignment_check.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=30,
    params:
        labels=f"{ROOT}/{CORPUS['phone_labels']}/{SPK}",
    script:
        "../scripts/alignment_check.py"
