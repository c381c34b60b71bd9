# Paper 2.1: the corpus (generated for the default speaker, or a SAVEE download), the clip
# manifest with the 108/6/6 split, and each clip split into paired audio and image frames
# (recorded as frame times and audio windows; the images stay in the clip's video).

if SYNTHETIC:

    # The generator writes each clip straight into the corpus root under SAVEE's names, a
    # group of clips per job (jobs.clips_per_job; a job's imports and start-up cost more than a
    # short clip's work). The job runs in a shadow folder, so a killed job leaves nothing
    # half-written in the corpus.
    for group, clips in CLIP_GROUPS.items():

        rule:
            name:
                f"generate_clips_{group}"
            output:
                video=videos_of(clips),
                audio=[audio_path(c) for c in clips],
                labels=[label_path(c) for c in clips],
                truth=expand(f"{ROOT}/GroundTruth/{SPK}/{{clip}}.npz", clip=clips),
                annotations=[directory(f"{ROOT}/Landmarks/{SPK}/{c}") for c in clips],
            log:
                f"{LOGS}/generate_clips/{group}.log",
            benchmark:
                f"{BENCH}/generate_clips/{group}.tsv"
            priority: PRIORITY["corpus"]
            shadow:
                "minimal"
            conda:
                ENV
            threads: 1
            resources:
                mem_mb=1500,
                runtime=5 + 2 * len(clips),
            params:
                clips=clips,
                synthetic=synthetic_settings(),
                split=config["split"],
                speaker=SPK,
            script:
                "../scripts/generate_clips.py"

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


if VIDEOS:

    # kind videos (talkinghead.videos): the usable clips of the screen, read in place, in
    # place of rule ingest (which stays as it is, so that its runs on other corpora stay up
    # to date); the screen's table of the clips left out and the parts of the paper left
    # out, in a report.
    ruleorder: ingest_videos > ingest

    rule ingest_videos:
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
            screen=VIDEO_SCREEN,
            split_of=SPLIT,
            labels=VIDEO_LABELS,
            speaker=SPK,
            seed=config["split"]["seed"],
        script:
            "../scripts/ingest_videos.py"

    rule videos_report:
        input:
            f"{RESULTS}/manifest.tsv",
            # with transcripts: the forced alignment's outcome of every clip
            labels=[label_path(c) for c in CLIPS] if VIDEO_PARTS.transcripts else [],
        output:
            excluded=f"{RESULTS}/videos/excluded.tsv",
            report=f"{RESULTS}/videos/report.md",
        log:
            f"{LOGS}/videos_report.log",
        benchmark:
            f"{BENCH}/videos_report.tsv"
        conda:
            ENV
        threads: 1
        resources:
            mem_mb=500,
            runtime=5,
        params:
            screen=VIDEO_SCREEN,
            omissions=videos.omissions(VIDEO_LABELS, CLIPS),
        script:
            "../scripts/videos_report.py"

    if VIDEO_PARTS.transcripts:

        # the CSV's transcripts, under the clips' names, as the aligner (rule align_phones,
        # corpus.transcripts) reads them
        rule videos_transcripts:
            output:
                f"{RESULTS}/videos/transcripts.tsv",
            log:
                f"{LOGS}/videos_transcripts.log",
            benchmark:
                f"{BENCH}/videos_transcripts.tsv"
            conda:
                ENV
            threads: 1
            resources:
                mem_mb=500,
                runtime=5,
            params:
                text=videos.transcripts_text(VIDEO_LABELS, CLIPS),
            script:
                "../scripts/videos_transcripts.py"


for group, clips in CLIP_GROUPS.items():

    rule:
        name:
            f"split_frames_{group}"
        input:
            video=videos_of(clips),
            audio=audios_of(clips),
        output:
            frames_of(clips),
        log:
            f"{LOGS}/split_frames/{group}.log",
        benchmark:
            f"{BENCH}/split_frames/{group}.tsv"
        priority: PRIORITY["aam_inputs"]
        conda:
            ENV
        threads: 1
        # measured on the default corpus: at most 132 MB, 0.7 CPU-s a clip (no frame is decoded)
        resources:
            mem_mb=500,
            runtime=5,
        params:
            clips=clips,
            audio=[audio_path(c) for c in clips],  # None: the clip's video carries its audio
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
