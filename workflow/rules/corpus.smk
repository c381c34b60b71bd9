# Paper 2.1: the corpus (generated for the default speaker, or a SAVEE download), the clip
# manifest with the 108/6/6 split, and each clip split into paired audio and image frames.

if SYNTHETIC:

    rule generate_clip:
        output:
            video=f"{ROOT}/AudioVisualClip/{SPK}/{{clip}}.avi",
            audio=f"{RESULTS}/generated/{{clip}}/audio.wav",
            labels=f"{RESULTS}/generated/{{clip}}/labels.lab",
            truth=f"{ROOT}/GroundTruth/{SPK}/{{clip}}.npz",
            annotations=directory(f"{ROOT}/Landmarks/{SPK}/{{clip}}"),
        log:
            f"{LOGS}/generate_clip/{{clip}}.log",
        benchmark:
            f"{BENCH}/generate_clip/{{clip}}.tsv"
        group:
            "corpus"
        conda:
            ENV
        threads: 1
        resources:
            mem_mb=1500,
            runtime=10,
        params:
            synthetic=config["synthetic"],
            speaker=SPK,
            split=lambda wc: SPLIT[wc.clip],
            all_clips=CLIPS,
        script:
            "../scripts/generate_clip.py"

    # SAVEE names the audio with two-digit numbers (a01.wav) and the video with one (a1.avi);
    # a rule's outputs share one wildcard, so the generator writes the audio and labels beside
    # the clip and this rule hard-links them under their SAVEE names.
    rule savee_audio_names:
        input:
            audio=lambda wc: f"{RESULTS}/generated/{clip_of_stem(wc.stem)}/audio.wav",
            labels=lambda wc: f"{RESULTS}/generated/{clip_of_stem(wc.stem)}/labels.lab",
        output:
            audio=f"{ROOT}/AudioData/{SPK}/{{stem}}.wav",
            labels=f"{ROOT}/{CORPUS['phone_labels']}/{SPK}/{{stem}}.lab",
        log:
            f"{LOGS}/savee_audio_names/{{stem}}.log",
        benchmark:
            f"{BENCH}/savee_audio_names/{{stem}}.tsv"
        group:
            "corpus"
        conda:
            ENV
        threads: 1
        resources:
            mem_mb=100,
            runtime=1,
        script:
            "../scripts/link_files.py"

    rule write_transcripts:
        output:
            f"{ROOT}/transcripts.tsv",
        log:
            f"{LOGS}/write_transcripts.log",
        benchmark:
            f"{BENCH}/write_transcripts.tsv"
        conda:
            ENV
        threads: 1
        resources:
            mem_mb=500,
            runtime=5,
        params:
            synthetic=config["synthetic"],
            speaker=SPK,
        script:
            "../scripts/write_transcripts.py"


rule ingest:
    input:
        corpus_media,
    output:
        manifest=f"{RESULTS}/manifest.tsv",
        split=f"{RESULTS}/split.tsv",
    log:
        f"{LOGS}/ingest.log",
    benchmark:
        f"{BENCH}/ingest.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        root=ROOT,
        speaker=SPK,
        split=config["split"],
    script:
        "../scripts/ingest.py"


rule split_frames:
    input:
        unpack(clip_media),
    output:
        f"{RESULTS}/frames/{{clip}}.npz",
    log:
        f"{LOGS}/split_frames/{{clip}}.log",
    benchmark:
        f"{BENCH}/split_frames/{{clip}}.tsv"
    group:
        "per_clip"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        window_s=config["frames"]["window_s"],
    script:
        "../scripts/split_frames.py"
