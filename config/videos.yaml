# A talking head of yourself (issue 25 item 2; docs/own-videos.md): a folder of your own videos,
# one frontal speaker, read in place. Only what differs from config/config.yaml, which Snakemake
# reads first and this file is merged over:
#   snakemake --cores 2 --configfile config/videos.yaml
# Set corpus.root to your folder (in a copy of this file) and media to your recordings' frame
# rate: clips at another frame rate are left out, not resampled. Landmarks are placed
# automatically (the optional environment: make annotate-env; landmarks.source: manual is
# refused, a video folder has no hand annotations). Keys: config/README.md.
corpus:
  name: own
  kind: videos
  root: /path/to/my/videos
  speaker: ME
  # optional CSV with the columns clip, emotion, transcript ("" = none). Transcripts for
  # every clip add the forced alignment; emotions too, the comparative method and Table 1
  # (docs/own-videos.md, "What the labels add")
  labels: ""
  # clips shorter than this (seconds) are left out
  min_clip_s: 1.0
media:
  fps: 30
  sample_rate: 48000
split:
  seed: 0
  n_val: 6
  n_test: 6
aam:
  # frames the face mesh annotates for the AAM (the paper's 5,400 by hand; automatic here)
  export_frames: 2000
  max_training_frames: 2000
