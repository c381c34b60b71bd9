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
        folder=annotation_folder(),
        speaker=SPK,
    script:
        "../scripts/ingest_landmarks.py"


# The annotations the AAM is built from (hand or automatic) against the generated corpus's true
# landmarks of the same frames: issue 25's accuracy of the automatic route, in the report.
rule annotation_accuracy:
    input:
        annotations=f"{RESULTS}/landmarks/annotations.npz",
        truth=expand(f"{ROOT}/GroundTruth/{SPK}/{{clip}}.npz", clip=CLIPS),
    output:
        table=report(
            f"{RESULTS}/landmarks/accuracy.tsv",
            caption="../report/annotation_accuracy.rst",
            category="2. Facial codes (AAM)",
        ),
    log:
        f"{LOGS}/annotation_accuracy.log",
    benchmark:
        f"{BENCH}/annotation_accuracy.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        source=LANDMARKS.get("source", "manual"),
    script:
        "../scripts/annotation_accuracy.py"


# Issue 25 item 1: the 68 points placed automatically (landmarks.source: automatic) on the frames
# export_annotation_frames chooses, by the face mesh of the optional environment .venv-annotate
# (make annotate-env); hand annotations, where the corpus has them, win (landmarks.keep_manual).
rule annotate_landmarks:
    input:
        images=f"{RESULTS}/to_annotate/images",
        listing=f"{RESULTS}/to_annotate/frames.tsv",
        manual=manual_annotation_inputs,
    output:
        annotations=directory(AUTO_LANDMARKS),
        summary=f"{RESULTS}/landmarks/automatic.json",
    log:
        f"{LOGS}/annotate_landmarks.log",
    benchmark:
        f"{BENCH}/annotate_landmarks.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=60,
    params:
        speaker=SPK,
        manual_folder=f"{ROOT}/Landmarks",
        keep_manual=LANDMARKS.get("keep_manual", True),
        face=LANDMARKS.get("face", 1),
        min_iod_px=LANDMARKS.get("min_iod_px", 20.0),
    script:
        "../scripts/annotate_landmarks.py"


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
