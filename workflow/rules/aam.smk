# Paper 3.2: the active appearance model (menpofit HolisticAAM, aam.n_shape shape +
# aam.n_appearance appearance components, 8 + 8 by default) built on the annotated training
# frames, streamed from the clips' videos in batches; every frame encoded to a code of
# n_shape + n_appearance dims, read from its video as it is fitted.


rule build_aam:
    input:
        annotations=f"{RESULTS}/landmarks/annotations.npz",
        frames=frames_of(TRAIN_CLIPS),
        videos=videos_of(TRAIN_CLIPS),
    output:
        model=f"{RESULTS}/aam/model.npz",
        variance=report(
            f"{RESULTS}/aam/variance.tsv",
            caption="../report/aam_variance.rst",
            category="2. Facial codes (AAM)",
        ),
        modes=report(
            f"{RESULTS}/aam/modes.png",
            caption="../report/aam_modes.rst",
            category="2. Facial codes (AAM)",
        ),
    log:
        f"{LOGS}/build_aam.log",
    benchmark:
        f"{BENCH}/build_aam.tsv"
    priority: PRIORITY["build_aam"]
    conda:
        ENV
    # one thread: the features run beside it on the other core. (threads: 2 overlaps frame
    # decoding and the PCA updates with the warping, byte-identical model: 141 s wall against
    # 188 s on the 5,400 frames of the default corpus, but 282 core-seconds against 188, more
    # than the other core's idle time here.) Measured peak: 1.01 GB (1.19 GB with 2 threads)
    threads: 1
    resources:
        mem_mb=1500,
        runtime=30,
    params:
        aam=AAM,
    script:
        "../scripts/build_aam.py"


for group, clips in CLIP_GROUPS.items():

    rule:
        name:
            f"encode_clips_{group}"
        input:
            frames=frames_of(clips),
            video=videos_of(clips),
            model=f"{RESULTS}/aam/model.npz",
        output:
            expand(f"{RESULTS}/codes/{{clip}}.npz", clip=clips),
        log:
            f"{LOGS}/encode_clips/{group}.log",
        benchmark:
            f"{BENCH}/encode_clips/{group}.tsv"
        conda:
            ENV
        threads: 1
        # measured on the default corpus: at most 358 MB, 4.3 CPU-s a clip on average
        resources:
            mem_mb=1000,
            runtime=5 + len(clips),
        params:
            clips=clips,
            aam=AAM,
        script:
            "../scripts/encode_clips.py"


rule aam_summary:
    input:
        unpack(truth_inputs),
        model=f"{RESULTS}/aam/model.npz",
        codes=expand(f"{RESULTS}/codes/{{clip}}.npz", clip=CLIPS),
        example=frames_of(TEST_CLIPS[:1]),
        example_video=videos_of(TEST_CLIPS[:1]),
    output:
        failures=report(
            f"{RESULTS}/aam/failures.tsv",
            caption="../report/aam_failures.rst",
            category="2. Facial codes (AAM)",
        ),
        accuracy=report(
            f"{RESULTS}/aam/accuracy.tsv",
            caption="../report/aam_accuracy.rst",
            category="2. Facial codes (AAM)",
        ),
        reconstruction=report(
            f"{RESULTS}/aam/reconstruction.png",
            caption="../report/aam_reconstruction.rst",
            category="2. Facial codes (AAM)",
        ),
        true_codes=f"{RESULTS}/aam/true_codes.npz" if SYNTHETIC else [],
    log:
        f"{LOGS}/aam_summary.log",
    benchmark:
        f"{BENCH}/aam_summary.tsv"
    conda:
        ENV
    threads: 1
    # measured on the default corpus: 1,616 MB peak
    resources:
        mem_mb=2500,
        runtime=30,
    script:
        "../scripts/aam_summary.py"
