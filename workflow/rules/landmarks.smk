# Paper 3.2 and 4.1.1: 68-point iBUG annotations of frames chosen at random from the training
# clips. The default corpus ships them as an annotator would; for SAVEE they come from a person.


rule ingest_landmarks:
    input:
        manifest=f"{RESULTS}/manifest.tsv",
        annotations=annotation_inputs,
    output:
        annotations=f"{RESULTS}/landmarks/annotations.npz",
        summary=report(
            f"{RESULTS}/landmarks/summary.tsv",
            caption="../report/landmarks.rst",
            category="2. Facial codes (AAM)",
        ),
    log:
        f"{LOGS}/ingest_landmarks.log",
    benchmark:
        f"{BENCH}/ingest_landmarks.tsv"
    priority: PRIORITY["aam_inputs"]
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        folder=f"{ROOT}/Landmarks",
        speaker=SPK,
    script:
        "../scripts/ingest_landmarks.py"


rule export_annotation_frames:
    input:
        manifest=f"{RESULTS}/manifest.tsv",
        frames=frames_of(TRAIN_CLIPS),
        videos=videos_of(TRAIN_CLIPS),
    output:
        images=directory(f"{RESULTS}/to_annotate/images"),
        listing=f"{RESULTS}/to_annotate/frames.tsv",
    log:
        f"{LOGS}/export_annotation_frames.log",
    benchmark:
        f"{BENCH}/export_annotation_frames.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=3000,
        runtime=30,
    params:
        n=config["aam"]["export_frames"],
        seed=config["aam"]["seed"],
    script:
        "../scripts/export_annotation_frames.py"
