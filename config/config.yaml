# The default reproduction: the embedded synthetic speaker "SYN", generated offline in SAVEE's
# layout (120 clips, 7 emotions). Numbers computed from it describe this simulated speaker,
# not SAVEE speaker DC; the paper's numbers come from SAVEE. Every key: config/README.md.
corpus:
  name: synthetic
  kind: synthetic
  root: results/synthetic/corpus
  speaker: SYN
  transcripts: ""
  phone_labels: PhoneLabels

# the video and audio format every stage assumes, whatever the corpus (SAVEE's: 60 fps,
# 44.1 kHz); the synthetic corpus is generated at it
media:
  fps: 60
  sample_rate: 44100

synthetic:
  seed: 0
  n_per_emotion: 15
  n_neutral: 30
  width: 320
  height: 256
  annotated_frames_per_clip: 50
  annotator_noise_px: 0.7
  sentences: full
  # affect: one affect per utterance drives voice and face; its keys (coupling, head_prosody,
  # prosodic_events, loudness_jaw, blinks_in_pauses) take their defaults, fixed in advance
  # (issue 13), from talkinghead.simulated.affect.Couplings unless set here (config/README.md)

# where the 68-point annotations come from (issue 25 item 1): manual = the corpus's Landmarks
# folder, as annotated by hand; automatic = rule annotate_landmarks, the face mesh of the
# optional environment (make annotate-env) on the frames export_annotation_frames chooses
landmarks:
  source: manual
  keep_manual: true
  face: 1
  min_iod_px: 20.0

# clips per job of the per-clip stages (corpus, frames, features, encoding): a job's start-up
# (interpreter, imports, the AAM's fitting tables) costs as much as a few clips' work
jobs:
  clips_per_job: 12

split:
  seed: 0
  n_val: 6
  n_test: 6

frames:
  window_s: 0.0333333

acoustic:
  preemphasis: 0.97
  n_filters: 20
  n_ceps: 12
  lifter: 22
  delta_window: 2
  f0_method: swipe
  f0_min: 60.0
  f0_max: 400.0
  f0_mode: raw

phonetic:
  silence_phone: pau
  alignment_check_clips: 20

aam:
  n_shape: 8
  n_appearance: 8
  scales: [0.5, 1.0]
  max_iters: [20, 12]
  fail_threshold: null
  true_code_clips: test
  max_training_frames: 5400
  batch_size: 100
  working_components: 100
  export_frames: 5400
  seed: 0

train:
  inputs: [acoustic, phonetic]
  archs: [FBF, BFF, BBF]
  widths:
    acoustic: {FBF: 312, BFF: 418, BBF: 262}
    phonetic: {FBF: 624, BFF: 806, BBF: 516}
  dropout: 0.5
  learning_rate:
    acoustic: 0.1
    phonetic: 0.001
  lr_candidates: [0.1, 0.01, 0.001]
  select_lr: true
  lr_probe_epochs: 8
  batch_size: 12
  max_epochs: 60
  # early-stopping patience per feature set, decided before the run it is reported from (issue
  # 14, "fewer wasted epochs"): the phoneme-based networks stop improving within a few epochs
  # (best epoch 2-27); replaying the validation curves of 24 of them (two full runs) with
  # patience 6 keeps the same best epoch in 20 and a validation loss at most 4.9 % higher in
  # the other 4. The acoustic-input ones keep 10 (with 6, 16 of 24 stop at an earlier plateau,
  # up to 19 % worse)
  patience: {acoustic: 10, phonetic: 6}
  seeds: [0, 1, 2]
  phones_only: [BBF]
  device: cpu
  causal:
    enabled: true
    arch: UUF
    width: 262
    # frames the causal network reads its input late (it learns to anticipate the face):
    # streaming look-ahead 83 ms - 16.7 ms each (low-latency mode, 60 fps)
    input_delay: 2
    # one seed: the causal network is the streaming model, not one of the paper's networks
    # whose ranking needs a seed spread; two more seeds cost about 2 minutes of the 30
    seeds: [0]

# issue 13's coupling sweep (its own target: snakemake --cores 2 coupling_sweep); the grid is
# fixed in advance by the issue
coupling_sweep:
  coupling: [0.0, 0.25, 0.5, 0.75, 1.0]
  seeds: [0, 1, 2]
  arch: BBF

# issue 27's learning curve (its own target: snakemake --cores 2 learning_curve), fixed in
# advance: BBF on both inputs trained on N clips, codes from the true landmarks, Table 1's
# validation and test clips; the clips beyond the corpus's own are new ones of the same
# generator, from whole corpora planned with corpus_seeds (their training split's clips)
learning_curve:
  grid:
    - {n_train: 54, seeds: [0, 1, 2]}
    - {n_train: 108, seeds: [0, 1, 2]}
    - {n_train: 216, seeds: [0, 1, 2]}
    - {n_train: 432, seeds: [0, 1]}
  corpus_seeds: [1, 2, 3]
  order_seed: 0
  arch: BBF

evaluate:
  bootstrap: 1000
  headline: corr_time
  realistic: true
  n_strip_clips: 1

stimuli:
  network: BBF
  seed: 0

questionnaire:
  answers: answers

synthesize:
  inputs: inputs
  # the exported model's network input: robust (trained on robust, augmented features) or
  # acoustic (the Table 1 acoustic networks, the paper's features)
  input: robust
  robust_arch: FBF

# augmentation of the training clips for the robust networks (src/talkinghead/augment.py);
# one augmented copy of each training clip: without it the exported network of the run
# before augmentation moved the face in digital silence by 0.0090 of the inter-ocular distance
# between recording paths (target <= 0.005), with it 0.0015 (docs/robust-features.md)
augment:
  copies: 1
  seed: 0
  session_clips: 10
  pitch_semitones: 4.0
  warp: 0.12
  gain_db: [-30.0, 0.0]
  via_rates: [8000, 16000, 22050, 48000]
  snr_db: [15.0, 45.0]
