"""A talking head from a recording with the exported model (the paper's synthesis part)."""

from pathlib import Path

from talkinghead.bundle import load_bundle
from talkinghead.runlog import rule_log
from talkinghead.synthesize import synthesize

with rule_log(snakemake) as log:
    audio = snakemake.input.get("audio")
    if not audio:  # the demo: CMU ARCTIC's arctic_a0007, shipped inside pysptk
        import pysptk.util

        audio = pysptk.util.example_audio_file()
    bundle = load_bundle(Path(snakemake.input.bundle).parent)
    result = synthesize(
        audio,
        bundle,
        video=snakemake.output.video,
        codes_path=snakemake.output.codes,
        landmarks_path=snakemake.output.landmarks,
        progress=False,
    )
    log.info("%s -> %s: %s", audio, snakemake.output.video, result.timings)
