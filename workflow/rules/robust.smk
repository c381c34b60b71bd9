# Issue 16: the recording-path-robust features (input robust) of every clip, and of
# seeded augmented renditions of the training clips (other pitches and vocal tracts, levels,
# noise, recording paths; never the validation or test clips), for the exported model's
# networks (train.smk's train_network with input "robust"). One job for all clips, heard in
# sessions of several clips (the running normalisation carried over, as in a long recording).


rule robust_features:
    input:
        frames=frames_of(CLIPS),
        media=corpus_media(),
    output:
        features=expand(f"{RESULTS}/features/robust/{{clip}}.npy", clip=CLIPS),
        augmented=augmented_features(TRAIN_CLIPS),
        renditions=f"{RESULTS}/features/robust_aug/renditions.tsv",
    log:
        f"{LOGS}/robust_features.log",
    benchmark:
        f"{BENCH}/robust_features.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=1500,
        runtime=30,
    params:
        acoustic=lambda wc: acoustic_settings(Namespace(inp="robust")),
        augment=AUGMENT,
        fps=MEDIA["fps"],
        clips=CLIPS,
        train_clips=TRAIN_CLIPS,
        val_clips=VAL_CLIPS,
        test_clips=TEST_CLIPS,
    script:
        "../scripts/robust_features.py"
