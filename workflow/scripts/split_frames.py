"""One clip split into paired audio and image frames at the video rate (paper 2.1)."""

from talkinghead.frames import pair_clip
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    audio = snakemake.input.get("audio") or None
    clip = pair_clip(snakemake.input.video, audio, window_s=snakemake.params.window_s)
    clip.save(snakemake.output[0])
    log.info(
        "%s: %d paired frames at %.2f fps (video %d, audio %d), %d Hz",
        snakemake.wildcards.clip,
        clip.n_frames,
        clip.fps,
        clip.n_video,
        clip.n_audio,
        clip.sr,
    )
