$schema: "https://json-schema.org/draft/2020-12/schema"
description: >-
  Configuration of the talking-head reproduction. Each key is explained in config/README.md.
type: object
additionalProperties: false
properties:
  corpus:
    type: object
    additionalProperties: false
    properties:
      name:
        type: string
        pattern: "^[A-Za-z0-9_.-]+$"
        description: Outputs go to results/<name>/; keeps corpora apart.
      kind:
        type: string
        enum: [synthetic, savee, videos]
        description: >-
          synthetic = generate the embedded default speaker; savee = a SAVEE download;
          videos = a folder of one's own videos of one frontal speaker (docs/own-videos.md).
      root:
        type: string
        description: >-
          SAVEE-layout root (for synthetic, where it is generated; for videos, the folder
          of video files).
      speaker:
        type: string
        pattern: "^[A-Za-z0-9]+$"
        description: Speaker id (SAVEE DC, JE, JK, KL; synthetic SYN).
      transcripts:
        type: string
        default: ""
        description: TSV (clip<TAB>text) for forced alignment when the corpus has no phone labels.
      phone_labels:
        type: string
        default: PhoneLabels
        description: Folder under root holding <spk>/<emo><nn>.lab (or .TextGrid) phone labels.
      labels:
        type: string
        description: >-
          kind videos only: optional CSV with the columns clip, emotion, transcript (either
          label column may be empty or missing); "" or absent = no labels. A column filled
          for every usable clip feeds the parts that need it: transcripts the forced
          alignment; emotions and transcripts together the comparative method, Table 1 and
          the per-emotion tables (talkinghead.videos.LabelParts; docs/own-videos.md).
      min_clip_s:
        type: number
        minimum: 0
        description: >-
          kind videos only: clips shorter than this (seconds; 1.0 when absent) are left out.
      av_tolerance_frames:
        type: integer
        minimum: 0
        default: 1
        description: >-
          Video frames by which a clip's audio and video durations may differ at ingest
          (more is taken for a truncated or mismatched file).
    required: [name, kind, root, speaker]
  media:
    type: object
    additionalProperties: false
    description: >-
      The video and audio format of the corpus, whatever its kind (the synthetic corpus is
      generated at it): frame times, the plotted time axes, the streaming look-ahead.
    properties:
      fps: {type: number, exclusiveMinimum: 0, default: 60}
      sample_rate: {type: integer, minimum: 8000, maximum: 192000, default: 44100}
  synthetic:
    type: object
    additionalProperties: false
    properties:
      seed: {type: integer, minimum: 0, default: 0}
      n_per_emotion: {type: integer, minimum: 1, maximum: 99, default: 15}
      n_neutral: {type: integer, minimum: 1, maximum: 99, default: 30}
      width: {type: integer, minimum: 64, default: 320}
      height: {type: integer, minimum: 64, default: 256}
      annotated_frames_per_clip: {type: integer, minimum: 0, default: 50}
      annotator_noise_px: {type: number, minimum: 0, default: 0.7}
      sentences:
        type: string
        enum: [full, short]
        default: full
        description: "full: SAVEE-like sentences of 2-4 s; short: clips of about a second (tests)."
      affect:
        type: object
        additionalProperties: false
        description: >-
          One affect state per utterance drives voice and face (talkinghead.simulated.affect);
          how the face follows the voice beyond the phones and the label. A key left out takes
          its default from talkinghead.simulated.affect.Couplings, the one place it is written.
        properties:
          coupling:
            type: number
            minimum: 0
            maximum: 1
            description: >-
              The coupling (rho in formulas and the sweep's paths): face affect = coupling *
              shared + sqrt(1 - coupling^2) * independent (0: the face's affect is independent
              of the voice's; 1: identical). Fixed in advance.
          head_prosody:
            type: number
            minimum: 0
            maximum: 1
            description: Correlation of head pitch and yaw with the F0 and energy contours.
          prosodic_events:
            type: boolean
            description: Brow raises on F0 rises and nods on pitch accents (false - at random times).
          loudness_jaw:
            type: boolean
            description: Louder speech opens the jaw and lips wider.
          blinks_in_pauses:
            type: boolean
            description: Blinks fall preferentially in pauses (false - uniformly).
  coupling_sweep:
    type: object
    additionalProperties: false
    description: "The coupling sweep of issue 13 (target coupling_sweep; default corpus only)."
    properties:
      coupling:
        type: array
        minItems: 1
        items: {type: number, minimum: 0, maximum: 1}
        description: >-
          Values of synthetic.affect.coupling at which the faces are rebuilt (the issue fixes 0,
          0.25, 0.5, 0.75, 1); the sweep's paths write each as rho<value>.
      rho: {$ref: "#/$defs/removed"}
      seeds:
        type: array
        minItems: 1
        items: {type: integer, minimum: 0}
      arch:
        type: string
        enum: [FBF, BFF, BBF]
        default: BBF
    required: [coupling, seeds]
  learning_curve:
    type: object
    additionalProperties: false
    description: "The learning curve of issue 27 (target learning_curve; synthetic corpora only)."
    properties:
      grid:
        type: array
        minItems: 2
        description: Each training-set size N and the training seeds at it.
        items:
          type: object
          additionalProperties: false
          properties:
            n_train: {type: integer, minimum: 1}
            seeds:
              type: array
              minItems: 1
              items: {type: integer, minimum: 0}
          required: [n_train, seeds]
      corpus_seeds:
        type: array
        minItems: 1
        items: {type: integer, minimum: 0}
        description: >-
          Seeds of the corpora planned for the new clips (one batch each; their training split's
          clips); distinct, and never the corpus's synthetic.seed.
      order_seed:
        type: integer
        minimum: 0
        default: 0
        description: Seed of the stratified order whose first N clips are the N training clips.
      arch:
        type: string
        enum: [FBF, BFF, BBF]
        default: BBF
    required: [grid, corpus_seeds]
  jobs:
    type: object
    additionalProperties: false
    description: How the per-clip stages are cut into jobs.
    properties:
      clips_per_job:
        type: integer
        minimum: 1
        default: 12
        description: >-
          Clips per job of the per-clip stages (corpus generation, paired frames, features,
          encoding); each job's start-up (interpreter, imports) is paid once per group.
  split:
    type: object
    additionalProperties: false
    properties:
      seed: {type: integer, minimum: 0, default: 0}
      n_val: {type: integer, minimum: 1, default: 6}
      n_test: {type: integer, minimum: 1, default: 6}
  frames:
    type: object
    additionalProperties: false
    properties:
      window_s: {type: number, exclusiveMinimum: 0, maximum: 0.2, default: 0.0333333}
  acoustic:
    type: object
    additionalProperties: false
    properties:
      preemphasis: {type: number, minimum: 0, maximum: 1, default: 0.97}
      n_filters: {type: integer, minimum: 2, default: 20}
      n_ceps: {type: integer, minimum: 1, default: 12}
      lifter: {type: number, minimum: 0, default: 22}
      delta_window: {type: integer, minimum: 1, default: 2}
      f0_method: {type: string, enum: [swipe, rapt], default: swipe}
      f0_min: {type: number, exclusiveMinimum: 0, default: 60.0}
      f0_max: {type: number, exclusiveMinimum: 0, default: 400.0}
      f0_mode: {type: string, enum: [raw, log_interp], default: raw}
      variant: {$ref: "#/$defs/removed"}
  phonetic:
    type: object
    additionalProperties: false
    properties:
      silence_phone: {type: string, default: pau}
      alignment_check_clips:
        type: integer
        minimum: 1
        default: 20
        description: "Default corpus only: clips on which the forced aligner is checked."
  landmarks:
    type: object
    additionalProperties: false
    properties:
      source:
        type: string
        enum: [manual, automatic]
        default: manual
        description: manual = the corpus's hand annotations; automatic = rule annotate_landmarks.
      keep_manual:
        type: boolean
        default: true
        description: With source automatic, hand annotations (where the corpus has them) win.
      face:
        type: integer
        minimum: 1
        default: 1
        description: With several faces in a frame, the N-th largest is annotated.
      min_iod_px:
        type: number
        minimum: 0
        default: 20.0
        description: Smallest face annotated, pixels between the outer eye corners.
  aam:
    type: object
    additionalProperties: false
    properties:
      n_shape: {type: integer, minimum: 1, default: 8}
      n_appearance: {type: integer, minimum: 1, default: 8}
      scales:
        type: array
        items: {type: number, exclusiveMinimum: 0, maximum: 1}
        minItems: 1
        default: [0.5, 1.0]
        description: Pyramid scales of the AAM, ascending, ending with 1.0.
      max_iters:
        type: array
        items: {type: integer, minimum: 1}
        minItems: 1
        default: [20, 12]
        description: Lucas-Kanade iterations per scale.
      fail_threshold:
        type: [number, "null"]
        default: null
        description: Fit error above which a frame is lost; null = the threshold learned at build.
      true_code_clips:
        type: string
        enum: [test, all]
        default: test
        description: Default corpus only, clips whose codes are also computed from true landmarks.
      max_training_frames: {type: integer, minimum: 2, default: 5400}
      batch_size:
        type: integer
        minimum: 2
        default: 100
        description: Faces per incremental step of the AAM build (memory grows with it).
      working_components:
        type: integer
        minimum: 1
        default: 100
        description: Appearance components the incremental build keeps between its steps.
      export_frames: {type: integer, minimum: 0, default: 5400}
      seed: {type: integer, minimum: 0, default: 0}
  train:
    type: object
    additionalProperties: false
    properties:
      inputs:
        type: array
        items: {type: string, enum: [acoustic, phonetic]}
        minItems: 1
      archs:
        type: array
        items: {type: string, enum: [FBF, BFF, BBF]}
        minItems: 1
      widths:
        type: object
        additionalProperties: false
        properties:
          acoustic: {$ref: "#/$defs/widths"}
          phonetic: {$ref: "#/$defs/widths"}
      dropout: {type: number, minimum: 0, maximum: 0.95, default: 0.5}
      learning_rate:
        type: object
        additionalProperties: false
        properties:
          acoustic: {type: number, exclusiveMinimum: 0, default: 0.1}
          phonetic: {type: number, exclusiveMinimum: 0, default: 0.001}
      lr_candidates:
        type: array
        items: {type: number, exclusiveMinimum: 0}
        minItems: 1
      select_lr: {type: boolean, default: true}
      lr_probe_epochs: {type: integer, minimum: 1, default: 8}
      batch_size: {type: integer, minimum: 1, default: 12}
      max_epochs: {type: integer, minimum: 1, default: 60}
      patience:
        description: >-
          Early-stopping patience in epochs: one number for every network, or one per feature
          set (acoustic, phonetic; the robust and causal networks take acoustic's, the
          phones-only baseline phonetic's).
        oneOf:
          - {type: integer, minimum: 1}
          - type: object
            additionalProperties: false
            required: [acoustic, phonetic]
            properties:
              acoustic: {type: integer, minimum: 1}
              phonetic: {type: integer, minimum: 1}
        default: {acoustic: 10, phonetic: 6}
      seeds:
        type: array
        items: {type: integer, minimum: 0}
        minItems: 1
        uniqueItems: true
      phones_only:
        type: array
        items: {type: string, enum: [FBF, BFF, BBF]}
        default: [BBF]
        description: "Layouts of the phones-only baseline (phoneme input without the emotion one-hot)."
      device: {type: string, enum: [cpu, cuda, auto], default: cpu}
      causal:
        type: object
        additionalProperties: false
        properties:
          enabled: {type: boolean, default: true}
          arch: {type: string, pattern: "^[UF]*F$", default: UUF}
          width: {type: integer, minimum: 2, default: 262}
          input_delay: {type: integer, minimum: 0, maximum: 4, default: 2}
          seeds:
            type: array
            items: {type: integer, minimum: 0}
            minItems: 1
            uniqueItems: true
            description: "Training seeds of the causal network (default: train.seeds)."
  evaluate:
    type: object
    additionalProperties: false
    properties:
      bootstrap: {type: integer, minimum: 10, default: 1000}
      headline:
        type: string
        enum: [corr_time, corr_frame]
        default: corr_time
        description: "Reading of CORR that Table 1's headline, bars and verdicts use first."
      realistic:
        type: boolean
        default: true
        description: "Score the phoneme networks on aligner phones + a classified emotion (needs transcripts)."
      n_strip_clips: {type: integer, minimum: 1, default: 1}
  stimuli:
    type: object
    additionalProperties: false
    properties:
      network:
        type: string
        enum: [FBF, BFF, BBF]
        default: BBF
        description: "Layout whose predictions are rendered (the paper: the best, BBF)."
      seed: {type: integer, minimum: 0, default: 0}
  questionnaire:
    type: object
    additionalProperties: false
    properties:
      answers:
        type: string
        default: answers
        description: Folder of answer files (JSON) saved by respondents; may be empty.
  synthesize:
    type: object
    additionalProperties: false
    properties:
      inputs:
        type: string
        default: inputs
        description: Folder where NAME.wav placed by a user becomes results/<name>/synthesized/NAME.mp4.
      input:
        type: string
        enum: [acoustic, robust]
        default: robust
        description: "Network input of the exported model (the input decides the features): acoustic (the Table 1 acoustic network best on validation, and the first causal one; the paper's features) or robust (networks trained on robust, augmented features)."
      features: {$ref: "#/$defs/removed"}
      robust_arch:
        type: string
        pattern: "^[BF]+$"
        default: FBF
        description: "Layout of the bidirectional robust network (trained once, seed 0, width of train.widths.acoustic or train.causal.width); the causal one is train.causal.arch."
  augment:
    type: object
    additionalProperties: false
    properties:
      copies:
        type: integer
        minimum: 0
        maximum: 8
        default: 1
        description: "Augmented renditions of each training clip, next to the original (validation and test clips are never augmented)."
      seed: {type: integer, minimum: 0, default: 0}
      session_clips:
        type: integer
        minimum: 1
        default: 10
        description: "Training clips heard one after the other as one session (one voice and path per augmented session; the running normalisation carried from clip to clip)."
      pitch_semitones: {type: number, minimum: 0, maximum: 12, default: 4.0}
      warp: {type: number, minimum: 0, maximum: 0.3, default: 0.12}
      gain_db:
        type: array
        items: {type: number, maximum: 0}
        minItems: 2
        maxItems: 2
        default: [-30.0, 0.0]
      via_rates:
        type: array
        items: {type: integer, minimum: 8000, maximum: 192000}
        default: [8000, 16000, 22050, 48000]
      snr_db:
        type: array
        items: {type: number}
        minItems: 2
        maxItems: 2
        default: [15.0, 45.0]
required: [corpus, media, synthetic, split, frames, acoustic, phonetic, aam, train, evaluate, stimuli]
$defs:
  widths:
    type: object
    additionalProperties: false
    properties:
      FBF: {type: integer, minimum: 2}
      BFF: {type: integer, minimum: 2}
      BBF: {type: integer, minimum: 2}
  removed:
    description: >-
      A key of an older configuration that is no longer read. It is let through here so that
      the workflow's start (talkinghead.configcheck.check_removed_keys) stops with one line
      naming the key and what replaced it.
