# A tiny reproduction for the tests: 9 short clips of the synthetic speaker, small networks,
# a few epochs. Same DAG, same code; numbers from it mean nothing. Use with
#   snakemake --cores 2 --configfile config/tiny.yaml
corpus:
  name: tiny
  kind: synthetic
  root: results/tiny/corpus
  speaker: SYN
  transcripts: ""
  phone_labels: PhoneLabels
synthetic:
  seed: 0
  n_per_emotion: 1
  n_neutral: 3
  width: 320
  height: 256
  annotated_frames_per_clip: 12
  annotator_noise_px: 0.7
  sentences: short
jobs:
  clips_per_job: 4
split:
  seed: 0
  n_val: 1
  n_test: 2
phonetic:
  silence_phone: pau
  alignment_check_clips: 2
aam:
  n_shape: 8
  n_appearance: 8
  scales: [0.5, 1.0]
  max_iters: [20, 12]
  fail_threshold: null
  true_code_clips: test
  max_training_frames: 60
  batch_size: 20
  working_components: 30
  export_frames: 10
  seed: 0
train:
  inputs: [acoustic, phonetic]
  archs: [FBF, BFF, BBF]
  widths:
    acoustic: {FBF: 16, BFF: 16, BBF: 16}
    phonetic: {FBF: 16, BFF: 16, BBF: 16}
  dropout: 0.5
  learning_rate:
    acoustic: 0.1
    phonetic: 0.001
  lr_candidates: [0.01, 0.001]
  select_lr: true
  lr_probe_epochs: 2
  batch_size: 4
  max_epochs: 3
  patience: 2
  seeds: [0]
  phones_only: [BBF]
  device: cpu
  causal:
    enabled: true
    arch: UUF
    width: 16
    # frames the causal network reads its input late (it learns to anticipate the face):
    # streaming look-ahead 83 ms - 16.7 ms each (low-latency mode, 60 fps)
    input_delay: 2
evaluate:
  bootstrap: 50
  headline: corr_time
  realistic: true
  n_strip_clips: 1

augment:
  copies: 1
