# Paper 2.1: the corpus (generated for the default speaker, or a SAVEE download), the clip
# manifest with the 108/6/6 split, and each clip split into paired audio and image frames
# (recorded as frame times and audio windows; the images stay in the clip's video).

if SYNTHETIC:

    # The generator writes each clip as a SAVEE tree of its own under STAGE/<clip>; the two
    # rules below hard-link its files into the corpus root under SAVEE's names. (A rule's
    # outputs share one wildcard, and SAVEE names the video a1.avi but the audio a01.wav.)
    rule generate_clip:
        output:
            directory(f"{STAGE}/{{clip}}"),
        log:
            f"{LOGS}/generate_clip/{{clip}}.log",
        benchmark:
            f"{BENCH}/generate_clip/{{clip}}.tsv"
        priority: PRIORITY["corpus"]
        conda:
            ENV
        threads: 1
        resources:
            mem_mb=1500,
            runtime=10,
        params:
            synthetic=synthetic_settings(),
            split=config["split"],
            speaker=SPK,
        script:
            "../scripts/generate_clip.py"

    rule place_clip:
        input:
            f"{STAGE}/{{clip}}",
        output:
            video=f"{ROOT}/AudioVisualClip/{SPK}/{{clip}}.avi",
            truth=f"{ROOT}/GroundTruth/{SPK}/{{clip}}.npz",
            annotations=directory(f"{ROOT}/Landmarks/{SPK}/{{clip}}"),
        log:
            f"{LOGS}/place_clip/{{clip}}.log",
        benchmark:
            f"{BENCH}/place_clip/{{clip}}.tsv"
        priority: PRIORITY["corpus"]
        conda:
            ENV
        threads: 1
        resources:
            mem_mb=100,
            runtime=1,
        params:
            sources=lambda wc: [
                f"AudioVisualClip/{SPK}/{wc.clip}.avi",
                f"GroundTruth/{SPK}/{wc.clip}.npz",
                f"Landmarks/{SPK}/{wc.clip}",
            ],
        script:
            "../scripts/link_files.py"

    rule place_audio:
        input:
            lambda wc: f"{STAGE}/{clip_of_stem(wc.stem)}",
        output:
            audio=f"{ROOT}/AudioData/{SPK}/{{stem}}.wav",
            labels=f"{ROOT}/{CORPUS['phone_labels']}/{SPK}/{{stem}}.lab",
        log:
            f"{LOGS}/place_audio/{{stem}}.log",
        benchmark:
            f"{BENCH}/place_audio/{{stem}}.tsv"
        priority: PRIORITY["corpus"]
        conda:
            ENV
        threads: 1
        resources:
            mem_mb=100,
            runtime=1,
        params:
            sources=lambda wc: [
                f"AudioData/{SPK}/{wc.stem}.wav",
                f"PhoneLabels/{SPK}/{wc.stem}.lab",
            ],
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
            synthetic=synthetic_settings(),
            split=config["split"],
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
    priority: PRIORITY["corpus"]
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
    priority: PRIORITY["aam_inputs"]
    conda:
        ENV
    threads: 1
    # measured on the default corpus: at most 132 MB, 0.7 CPU-s a clip (no frame is decoded)
    resources:
        mem_mb=500,
        runtime=5,
    params:
        window_s=config["frames"]["window_s"],
    script:
        "../scripts/split_frames.py"


rule corpus_summary:
    input:
        f"{RESULTS}/manifest.tsv",
    output:
        report(
            f"{RESULTS}/corpus_summary.tsv",
            caption="../report/corpus.rst",
            category="1. Corpus",
        ),
    log:
        f"{LOGS}/corpus_summary.log",
    benchmark:
        f"{BENCH}/corpus_summary.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    script:
        "../scripts/corpus_summary.py"
