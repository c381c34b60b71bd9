"""One job's clips split into paired audio and image frames at the video rate (paper 2.1)."""

from talkinghead.frames import pair_clip
from talkinghead.runlog import rule_log

with rule_log(snakemake) as log:
    p = snakemake.params
    for clip_id, video, audio, out in zip(
        p.clips, snakemake.input.video, p.audio, snakemake.output, strict=True
    ):
        clip = pair_clip(video, audio, window_s=p.window_s)
        clip.save(out)
        log.info(
            "%s: %d paired frames at %.2f fps (video %d, audio %d), %d Hz",
            clip_id,
            clip.n_frames,
            clip.fps,
            clip.n_video,
            clip.n_audio,
            clip.sr,
        )
