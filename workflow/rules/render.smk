# The decoder's whole frame: the fitted codes of the test clips decoded by the earlier renderer
# (face on the mean background) and the plate renderer, compared with the real frames.


rule render_quality:
    input:
        model=f"{RESULTS}/aam/model.npz",
        codes=expand(f"{RESULTS}/codes/{{clip}}.npz", clip=TEST_CLIPS),
        frames=frames_of(TEST_CLIPS),
        videos=videos_of(TEST_CLIPS),
    output:
        table=report(
            f"{RESULTS}/render/quality.tsv",
            caption="../report/render_quality.rst",
            category="2. Facial codes (AAM)",
        ),
        figure=report(
            f"{RESULTS}/render/side_by_side.png",
            caption="../report/render_side_by_side.rst",
            category="2. Facial codes (AAM)",
        ),
    log:
        f"{LOGS}/render_quality.log",
    benchmark:
        f"{BENCH}/render_quality.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    script:
        "../scripts/render_quality.py"
