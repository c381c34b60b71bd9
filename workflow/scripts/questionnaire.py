"""The blinded study folder (page, design, videos), its key kept apart, and a screenshot."""

from pathlib import Path

from talkinghead import savee
from talkinghead import study as q
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    clips = snakemake.params.clips
    emotions = {c: savee.parse_clip_id(c).emotion for c in clips}
    design, key = q.make_study_design(clips, emotions, seed=snakemake.params.seed)
    videos = {}
    for path in snakemake.input.videos:
        clip, method, track = Path(path).stem.split("_")
        videos[(clip, method, track == "voice")] = path
    paths = q.write_study(snakemake.output.study, design, key, snakemake.output.key, videos)
    first_pair = sum(item["kind"] == "emotion" for item in design["items"])
    q.screenshot_page(paths["index"], snakemake.output.screenshot, item_index=first_pair)
    log.info(
        "study %s: %d items; key at %s",
        design["design_id"],
        len(design["items"]),
        snakemake.output.key,
    )
