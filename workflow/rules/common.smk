# Helpers shared by the rule files (paths, the clip list, targets).
import sys
from argparse import Namespace
from contextlib import contextmanager
from pathlib import Path

sys.path.insert(0, str(Path(workflow.basedir) / "src"))

from talkinghead import numerics  # noqa: E402

# The numeric code paths of every job (they inherit this process's environment), pinned to the
# AVX2 baseline unless TALKINGHEAD_NUMERIC_PIN=off: see src/talkinghead/numerics.py.
NUMERIC_PIN = numerics.pin_environment()

from talkinghead import networks, savee, videos  # noqa: E402
from talkinghead.configcheck import check_corpus_name, check_removed_keys  # noqa: E402
from talkinghead.simulated.affect import Couplings  # noqa: E402
from talkinghead.simulated.plan import plan_from_config  # noqa: E402


@contextmanager
def one_line_errors(what="config"):
    """Bad input found while the workflow is read (the library's ``InputError``) as
    Snakemake's one-line ``WorkflowError``, prefixed with ``what`` (``config``, ``corpus``).
    """
    try:
        yield
    except savee.InputError as exc:
        raise WorkflowError(f"{what}: {exc}") from None


def checked_corpus(section):
    """The ``corpus`` section, its name checked before any path is made from it (and, first,
    no key of an older config that is no longer read: one line naming what replaced it).
    """
    with one_line_errors():
        check_removed_keys(config)
        check_corpus_name(section["name"])
    return section


def filled_couplings(affect):
    """The ``synthetic.affect`` section with every coupling: a key left out takes its default,
    which ``talkinghead.simulated.affect.Couplings`` alone writes."""
    with one_line_errors():
        return Couplings.from_config(affect).as_config()


CORPUS = checked_corpus(config["corpus"])
config["synthetic"]["affect"] = filled_couplings(config["synthetic"].get("affect"))
RESULTS = f"results/{CORPUS['name']}"
ROOT = CORPUS["root"]
SPK = CORPUS["speaker"]
SYNTHETIC = CORPUS["kind"] == "synthetic"
LOGS = f"{RESULTS}/logs"
ENV = "../../envs/talkinghead.yaml"
BENCH = f"{RESULTS}/benchmarks"
MEDIA = config["media"]
REFERENCE = f"reference/{CORPUS['name']}.json"
SWEEP = config.get("coupling_sweep", {})
SYNTH_IN = config["synthesize"]["inputs"]
GPU = 1 if config["train"]["device"] == "cuda" else 0
#: corpus.kind videos: a folder of one's own videos (talkinghead.videos), read in place.
VIDEOS = CORPUS["kind"] == "videos"


def screened_videos():
    """kind videos: the screen table of the folder's videos (``talkinghead.videos``; cached
    in ``videos/screen.tsv``) with the CSV's labels; one line when too few clips are usable
    for the split, before any job."""
    split = config["split"]
    with one_line_errors("corpus"):
        table = f"{RESULTS}/videos/screen.tsv"
        rows = videos.screen_folder(
            ROOT, table, CORPUS.get("min_clip_s", 1.0), MEDIA["fps"]
        )
        rows = videos.common_rate_reasons(rows)
        usable = videos.check_enough(rows, split["n_val"], split["n_test"], table=table)
        given = CORPUS.get("labels") or ""
        labels = videos.read_labels(given, [r["clip"] for r in rows]) if given else {}
    return rows, {c: labels[c] for c in usable if c in labels}


def user_config():
    """What the user's config files (``--configfile``, but the project's own
    config/config.yaml, which sets every default) and ``--config`` set, merged."""
    from snakemake.common.configfile import load_configfile
    from snakemake.utils import update_config

    default = (Path(workflow.basedir) / "config" / "config.yaml").resolve()
    given = {}
    for path in workflow.config_settings.configfiles:
        if Path(path).resolve() != default:
            update_config(given, load_configfile(path))
    update_config(given, dict(workflow.config_settings.config or {}))
    return given


def checked_videos_config():
    """kind videos: a key it cannot honour (an explicit landmarks.source: manual, or
    corpus.transcripts), one line, before the folder is screened."""
    from talkinghead.configcheck import check_videos_config

    with one_line_errors():
        check_videos_config(config, user_config())


def named_videos(rows, labels):
    """kind videos: the screen, the labels and the parts of the paper they feed
    (``videos.label_parts``); where the CSV gives every usable clip an emotion, the clips
    are named by it (``videos.emotion_names``: ``h1``, ``n2``, as SAVEE's)."""
    usable = [r["clip"] for r in rows if not r["reason"]]
    parts = videos.label_parts(labels, usable)
    if parts.emotions:
        with one_line_errors():
            names = videos.emotion_names(labels, usable)
        rows, labels = videos.rename_clips(rows, labels, names)
    return rows, labels, parts


if VIDEOS:
    checked_videos_config()
    VIDEO_SCREEN, VIDEO_LABELS, VIDEO_PARTS = named_videos(*screened_videos())
    VIDEO_FILES = {r["clip"]: r["file"] for r in VIDEO_SCREEN if not r["reason"]}
    # no hand annotations: automatic landmarks
    config.setdefault("landmarks", {})["source"] = "automatic"
    if VIDEO_PARTS.transcripts:
        # the CSV's transcripts (rule videos_transcripts) for the forced alignment
        CORPUS["transcripts"] = f"{RESULTS}/videos/transcripts.tsv"
    if not VIDEO_PARTS.comparative:
        # without an emotion and a transcript for every clip: the acoustic inputs only
        config["train"]["inputs"] = [
            i
            for i in config["train"]["inputs"]
            if networks.network_input(i).features != "phonetic"
        ]
        config["evaluate"]["realistic"] = False


def corpus_clip_ids():
    """Clip ids of the corpus: planned from the config (synthetic) or found on disk (SAVEE)."""
    if SYNTHETIC:
        plan = plan_from_config(config["synthetic"], config["split"], SPK)
        return [p.clip_id for p in plan]
    if VIDEOS:
        return list(VIDEO_FILES)
    with one_line_errors("corpus"):
        return [c.clip_id for c in savee.discover_clips(ROOT, SPK)]


def checked_split(clips):
    """The fixed-seed split, after the config's cross-field checks (named key on failure)."""
    from talkinghead.configcheck import check_config

    split = config["split"]
    emotion_of = None
    if VIDEOS:  # the CSV's emotions where given, else one group
        emotion_of = lambda c: VIDEO_LABELS.get(c, {}).get("emotion", "")
    with one_line_errors():
        found = savee.split_clips(
            clips, split["seed"], split["n_val"], split["n_test"], emotion_of
        )
        check_config(config, [c for c in clips if found[c] == "train"])
    return found


def clip_groups(clips, size):
    """``clips`` in consecutive groups of at most ``size``, named ``g01``, ``g02``, ...: the
    unit of work of the per-clip stages (one job per group and stage; ``jobs.clips_per_job``).
    """
    n = -(-len(clips) // size)
    digits = max(2, len(str(n)))
    return {f"g{i + 1:0{digits}d}": clips[i * size : (i + 1) * size] for i in range(n)}


CLIPS = corpus_clip_ids()
SPLIT = checked_split(CLIPS)
TRAIN_CLIPS = [c for c in CLIPS if SPLIT[c] == "train"]
VAL_CLIPS = [c for c in CLIPS if SPLIT[c] == "val"]
TEST_CLIPS = [c for c in CLIPS if SPLIT[c] == "test"]
#: The per-clip stages' jobs: group name -> its clips (see ``clip_groups``).
CLIP_GROUPS = clip_groups(CLIPS, config["jobs"]["clips_per_job"])
TRAIN = config["train"]
#: The ``train`` settings the training rules read as ``params.train``: all but the causal
#: network's own section, whose width and input delay reach its job as params of their own, so
#: that a change to the causal network retrains that network only.
TRAIN_RECIPE = {key: value for key, value in TRAIN.items() if key != "causal"}
AAM = config["aam"]
INPUTS = config["train"]["inputs"]
ARCHS = config["train"]["archs"]
SEEDS = config["train"]["seeds"]


def audio_stem(clip):
    if VIDEOS:
        return clip
    return savee.parse_clip_id(clip).audio_stem


_SAVEE_FOUND = {}


def _savee_files(clip):
    if not _SAVEE_FOUND:
        _SAVEE_FOUND.update({c.clip_id: c for c in savee.discover_clips(ROOT, SPK)})
    return _SAVEE_FOUND[clip]


def video_path(clip):
    """The clip's audio-visual file."""
    if SYNTHETIC:
        return f"{ROOT}/AudioVisualClip/{SPK}/{clip}.avi"
    if VIDEOS:
        return VIDEO_FILES[clip]
    return str(_savee_files(clip).video)


def audio_path(clip):
    """The clip's separate wav where the corpus has one (SAVEE AudioData), else None."""
    if SYNTHETIC:
        return f"{ROOT}/AudioData/{SPK}/{audio_stem(clip)}.wav"
    if VIDEOS:
        return None  # the clip's own sound track
    audio = _savee_files(clip).audio
    return None if audio is None else str(audio)


def clip_media(wildcards):
    """Inputs of a per-clip rule that reads the raw clip."""
    audio = audio_path(wildcards.clip)
    return {"video": video_path(wildcards.clip), **({"audio": audio} if audio else {})}


def corpus_media(wildcards=None):
    """Every clip's media files, as inputs of the ingest rule."""
    return videos_of(CLIPS) + audios_of(CLIPS)


def frames_of(clips):
    """The clips' paired-frame records (``frames.load_paired``): frame times, audio windows,
    where the clip's video and audio are; images are decoded from the video when read.
    """
    return expand(f"{RESULTS}/frames/{{clip}}.npz", clip=clips)


def audios_of(clips):
    """The clips' separate wavs, where the corpus has them (see ``audio_path``)."""
    return [a for a in map(audio_path, clips) if a]


def videos_of(clips):
    """The clips' videos, which the rules that read frames decode (``frames.iter_images``)."""
    return [video_path(c) for c in clips]


def synthetic_settings():
    """The ``synthetic`` section with the media format in it (``fps``, ``sample_rate``): what
    the corpus generator's jobs read, its keys in the order those jobs have always recorded.
    """
    syn = config["synthetic"]
    first = {k: syn[k] for k in ("seed", "n_per_emotion", "n_neutral") if k in syn}
    size = {k: syn[k] for k in ("width", "height") if k in syn}
    rest = {k: v for k, v in syn.items() if k not in first and k not in size}
    return (
        first
        | {"fps": MEDIA["fps"]}
        | size
        | {"sample_rate": MEDIA["sample_rate"]}
        | rest
    )


def corpus_targets():
    """The manifest, the corpus summary, every clip's paired frames (corpus.smk)."""
    return [
        f"{RESULTS}/manifest.tsv",
        f"{RESULTS}/corpus_summary.tsv",
        *frames_of(CLIPS),
    ]


def aam_targets():
    """The AAM, its codes and accuracy (aam.smk); on a generated corpus, the annotations'
    accuracy against its true landmarks (landmarks.smk)."""
    targets = [f"{RESULTS}/aam/failures.tsv"]
    if SYNTHETIC:
        targets.append(f"{RESULTS}/landmarks/accuracy.tsv")
    return targets


def render_targets():
    """The renderer's quality check (render.smk)."""
    return [f"{RESULTS}/render/quality.tsv"]


def feature_targets():
    """Every input's features and statistics, the phone alignment check (features.smk)."""
    targets = expand(f"{RESULTS}/features/{{inp}}/{{clip}}.npy", inp=INPUTS, clip=CLIPS)
    targets += expand(f"{RESULTS}/features/{{inp}}_stats.npz", inp=INPUTS)
    if SYNTHETIC:
        targets.append(f"{RESULTS}/features/alignment_check.tsv")
    return targets


def train_targets():
    """Every evaluated network (train.smk)."""
    return expand(f"{RESULTS}/train/{{net}}.pt", net=NETWORKS)


def eval_targets():
    """Table 1 and the comparison with the reference run (evaluate.smk)."""
    return [f"{RESULTS}/evaluate/table1.csv", f"{RESULTS}/reference/comparison.md"]


def oracle_targets():
    """The voice profile, and the oracle budget and the driver-by-driver account of the
    synthetic corpus (oracle.smk)."""
    targets = [f"{RESULTS}/oracle/voice_profile.tsv"]
    if SYNTHETIC:
        targets += [
            f"{RESULTS}/oracle/budget.tsv",
            f"{RESULTS}/oracle/driver_account.tsv",
        ]
    return targets


def stimuli_targets():
    """The objective measures, Fig. 4, the questionnaire's results (stimuli.smk)."""
    return [
        f"{RESULTS}/questionnaire/objective.tsv",
        f"{RESULTS}/stimuli/fig4_every20.png",
        f"{RESULTS}/questionnaire/results.json",
    ]


def synth_targets():
    """The exported model, the demo, a video of every wav in the inputs folder
    (synthesize.smk)."""
    names = sorted(p.stem for p in Path(SYNTH_IN).glob("*.wav"))
    return [
        f"{RESULTS}/model/model.json",
        f"{RESULTS}/synthesized/demo_arctic_a0007.mp4",
        *expand(f"{RESULTS}/synthesized/{{name}}.mp4", name=names),
    ]


def videos_targets():
    """kind videos: what the CSV's labels allow (``videos.LabelParts``): without labels, up
    to the exported model and its demo, and the corpus report (its clips left out, the
    parts of the paper left out); with transcripts, the forced alignment of every clip (the
    phone set gathers it); with emotions too, the evaluation, the voice profiles and the
    stimuli, as for SAVEE.
    """
    targets = (
        corpus_targets()
        + [f"{RESULTS}/videos/report.md"]
        + aam_targets()
        + render_targets()
        + feature_targets()
        + train_targets()
        + synth_targets()
    )
    if VIDEO_PARTS.transcripts:
        targets.append(f"{RESULTS}/features/phones.txt")
    if VIDEO_PARTS.comparative:
        targets += eval_targets() + oracle_targets() + stimuli_targets()
    return targets


def all_targets():
    """What `snakemake` builds by default: everything up to the report's inputs, stage by
    stage in the paper's order (the report gathers every output marked report())."""
    if VIDEOS:
        return videos_targets()
    return (
        corpus_targets()
        + aam_targets()
        + render_targets()
        + feature_targets()
        + train_targets()
        + eval_targets()
        + oracle_targets()
        + stimuli_targets()
        + synth_targets()
    )


LANDMARKS = config.get("landmarks", {})
# (forced for kind videos, in screened_videos' caller)
AUTOMATIC_LANDMARKS = LANDMARKS.get("source", "manual") == "automatic"
AUTO_LANDMARKS = f"{RESULTS}/landmarks/automatic"


def annotation_folder():
    """Where ingest_landmarks reads the annotations: the corpus's hand annotations, or
    annotate_landmarks' folder (landmarks.source: automatic)."""
    return AUTO_LANDMARKS if AUTOMATIC_LANDMARKS else f"{ROOT}/Landmarks"


def manual_annotation_inputs(wildcards):
    """The hand annotations that win over the automatic ones (landmarks.keep_manual)."""
    if VIDEOS or not LANDMARKS.get("keep_manual", True):
        return []
    if SYNTHETIC:
        return expand(f"{ROOT}/Landmarks/{SPK}/{{clip}}", clip=CLIPS)
    return [f"{ROOT}/Landmarks"] if Path(f"{ROOT}/Landmarks").is_dir() else []


def annotation_inputs(wildcards):
    if AUTOMATIC_LANDMARKS:
        return [AUTO_LANDMARKS]
    if SYNTHETIC:
        return expand(f"{ROOT}/Landmarks/{SPK}/{{clip}}", clip=CLIPS)
    return [f"{ROOT}/Landmarks"]


def truth_inputs(wildcards):
    if not SYNTHETIC:
        return {}
    clips = TEST_CLIPS if AAM["true_code_clips"] == "test" else CLIPS
    return {
        "truth": expand(f"{ROOT}/GroundTruth/{SPK}/{{clip}}.npz", clip=CLIPS),
        "truth_frames": frames_of(clips),
        "truth_videos": videos_of(clips),
    }


def label_path(clip):
    """The clip's phone labels: the corpus's own (HTK .lab or TextGrid), else forced alignment."""
    stem = audio_stem(clip)
    base = Path(ROOT) / CORPUS["phone_labels"] / SPK
    if SYNTHETIC:
        return str(base / f"{stem}.lab")
    for ext in (".lab", ".TextGrid"):
        if (base / f"{stem}{ext}").is_file():
            return str(base / f"{stem}{ext}")
    return f"{RESULTS}/labels/{clip}.lab"


AUGMENT = config["augment"]

#: Scheduling priorities (higher runs first among ready jobs; the default is 0). On a few
#: cores the single AAM build job holds up every encoding job, so the corpus and the AAM's
#: inputs come first and the features are computed beside the build; the learning-rate
#: probes gate all training; training jobs start longest first so that the last one to
#: finish is short. Priorities change the order of jobs only, never their outputs.
PRIORITY = {"corpus": 30, "aam_inputs": 20, "build_aam": 30, "select_lr": 15}


def training_priority(wildcards):
    """A training job's priority: its input's (``networks.INPUTS``)."""
    return networks.network_input(wildcards.inp).priority


def input_features(inp):
    """The feature set (folder under features/) a network input reads."""
    return networks.network_input(inp).features


def hyper_features(inp):
    """The feature set whose widths and learning rate a network input's networks take."""
    return networks.network_input(inp).hyper_features


def drop_emotion(wildcards):
    """Whether a network's input leaves out the emotion one-hot (``networks.INPUTS``)."""
    return networks.network_input(wildcards.inp).drop_emotion


def augmented_features(clips):
    """Robust features of the augmented renditions of ``clips`` (training clips only), in
    ``talkinghead.renditions.rendition_keys``' order, which the script labels them by.
    """
    from talkinghead.renditions import rendition_keys

    return [
        f"{RESULTS}/features/robust_aug/{k}/{clip}.npy"
        for k, clip in rendition_keys(AUGMENT["copies"], clips)
    ]


def feature_settings(inp):
    """The acoustic feature settings of a network input's features: the config's, with the
    input's variant (``networks.feature_settings``)."""
    return networks.feature_settings(inp, config["acoustic"])


def acoustic_settings(wildcards):
    """Acoustic feature settings a network's checkpoint records (what synthesis computes):
    its input's (``feature_settings``), at the frame window."""
    return feature_settings(wildcards.inp) | {"window_s": config["frames"]["window_s"]}


def training_data(wildcards):
    clips = TRAIN_CLIPS + VAL_CLIPS + TEST_CLIPS
    features = input_features(wildcards.inp)
    paths = expand(f"{RESULTS}/features/{features}/{{clip}}.npy", clip=clips)
    if features == "robust":  # the originals and the augmented training renditions
        paths = augmented_features(TRAIN_CLIPS) + paths
    return {
        "features": paths,
        "codes": expand(f"{RESULTS}/codes/{{clip}}.npz", clip=clips),
        "stats": f"{RESULTS}/features/{features}_stats.npz",
        "manifest": f"{RESULTS}/manifest.tsv",  # the corpus's sample rate, for the checkpoint
    }


#: Every network the workflow trains (``talkinghead.networks``): name -> input, layout, seed,
#: whether it is causal, evaluated (Table 1), exported (the model bundle's).
NETWORK_TABLE = networks.plan_networks(TRAIN, config["synthesize"])
#: The feature variant of the exported model's network input (``synthesize.input``).
EXPORTED_VARIANT = networks.network_input(config["synthesize"]["input"]).variant
#: The evaluated networks, ``{input}_{layout}_s{seed}``: the paper's six per seed, the
#: phones-only baseline's layouts, the causal network.
NETWORKS = [n for n, net in NETWORK_TABLE.items() if net.evaluated]


def network_of(wildcards):
    """The table's entry of a training job's network (one asked for by hand: by its layout)."""
    name = networks.network_name(wildcards.inp, wildcards.arch, wildcards.seed)
    return networks.lookup(NETWORK_TABLE, name, TRAIN["causal"]["arch"])


def transcripts_path():
    """The corpus's transcripts (the synthetic corpus writes its own), else None."""
    if CORPUS["transcripts"]:
        return CORPUS["transcripts"]
    return f"{ROOT}/transcripts.tsv" if SYNTHETIC else None


def realistic_baseline():
    """Whether the realistic phoneme-based baseline (aligned phones) can run."""
    return (
        bool(config["evaluate"]["realistic"])
        and "phonetic" in INPUTS
        and bool(transcripts_path())
    )


def reference_stages(wildcards=None):
    """Each stage's outputs a reference run records, in the DAG's order."""
    stages = {"corpus_audio": [a for a in map(audio_path, CLIPS) if a]}
    stages["corpus_landmarks"] = annotation_inputs(wildcards)
    for features in dict.fromkeys(input_features(i) for i in INPUTS):
        stages[f"features_{features}"] = expand(
            f"{RESULTS}/features/{features}/{{clip}}.npy", clip=CLIPS
        )
    stages["codes"] = expand(f"{RESULTS}/codes/{{clip}}.npz", clip=CLIPS)
    stages["predictions"] = expand(f"{RESULTS}/predictions/{{net}}.npz", net=NETWORKS)
    return stages


def answer_files(wildcards):
    """Answer files present now: adding one makes the analysis rerun."""
    return sorted(
        str(p) for p in Path(config["questionnaire"]["answers"]).glob("*.json")
    )


def network_width(wildcards):
    """Units per layer of a network: the paper's table, or the causal network's width."""
    if network_of(wildcards).causal:
        return TRAIN["causal"]["width"]
    return TRAIN["widths"][hyper_features(wildcards.inp)][wildcards.arch]


def network_input_delay(wildcards):
    """Frames a network reads its input late: the causal network's setting, else 0."""
    return TRAIN["causal"]["input_delay"] if network_of(wildcards).causal else 0


def sweep_training_data(wildcards):
    """Inputs of one sweep network: the corpus's features and stats, the coupling's codes
    (``{rho}``: the coupling as its paths write it), the learning rate chosen for the feature
    set (shared with the paper's networks)."""
    features = input_features(wildcards.inp)
    out = {
        "features": expand(f"{RESULTS}/features/{features}/{{clip}}.npy", clip=CLIPS),
        "stats": f"{RESULTS}/features/{features}_stats.npz",
        "codes": f"{RESULTS}/sweep/rho{wildcards.rho}/codes",
    }
    if TRAIN["select_lr"]:
        out["lr"] = f"{RESULTS}/train/lr_{features}.tsv"
    return out


def sweep_results(wildcards=None):
    """Every sweep network's predictions (in ``talkinghead.sweep.sweep_runs``' order, which the
    script labels them by) and every coupling's codes and oracle ceilings (in the grid's).
    """
    from talkinghead import sweep

    grid, arch = SWEEP["coupling"], SWEEP["arch"]
    folder = f"{RESULTS}/sweep/rho{{}}"
    return {
        "predictions": [
            f"{folder.format(sweep.coupling_name(c))}/{inp}_{arch}_s{seed}.npz"
            for c, inp, seed in sweep.sweep_runs(grid, SWEEP["seeds"])
        ],
        "codes": [f"{folder.format(sweep.coupling_name(c))}/codes" for c in grid],
        "ceilings": [
            f"{folder.format(sweep.coupling_name(c))}/ceilings.tsv" for c in grid
        ],
    }


#: ``(networks the export chooses from, its causal network (at most one))``: the Table 1
#: acoustic networks and the first causal one, or the robust pair (``synthesize.input``).
EXPORTED_NETS, EXPORTED_CAUSAL = networks.exported(NETWORK_TABLE)


def method_codes():
    """Codes each stimulus method shows, ``{clip}`` left in: the fitted ones (original) and the
    predictions of ``stimuli.network`` on both inputs (first seed)."""
    net = config["stimuli"]["network"]
    return {
        "original": f"{RESULTS}/codes/{{clip}}.npz",
        "proposed": f"{RESULTS}/predictions/acoustic_{net}_s{SEEDS[0]}.npz",
        "phoneme": f"{RESULTS}/predictions/phonetic_{net}_s{SEEDS[0]}.npz",
    }


LEARNING_CURVE = config.get("learning_curve", {})
_LEARNING_CURVE_DESIGN = []


def learning_curve_design():
    """The learning curve's grid, its training clips and its new clips' jobs
    (``talkinghead.learning_curve.design``), made once, when a learning-curve job is asked
    for; a bad ``learning_curve`` section is one line naming the key."""
    from talkinghead import learning_curve

    if not _LEARNING_CURVE_DESIGN:
        with one_line_errors():
            made = learning_curve.design(
                synthetic_settings(),
                config["split"],
                SPK,
                LEARNING_CURVE,
                config["jobs"]["clips_per_job"],
            )
        _LEARNING_CURVE_DESIGN.append(made)
    return _LEARNING_CURVE_DESIGN[0]


def learning_curve_clip_plans(wildcards):
    """The plans of one job's new clips (``{part}``: ``b<k>g<j>``)."""
    parts = learning_curve_design().parts
    if wildcards.part not in parts:
        raise WorkflowError(
            f"learning curve: no job {wildcards.part!r} (has {sorted(parts)})"
        )
    return parts[wildcards.part]


def learning_curve_split(wildcards):
    """``{clip: train|val|test}`` of one learning-curve network (``{n}`` training clips, the
    corpus's validation and test clips)."""
    design = learning_curve_design()
    n = int(wildcards.n)
    if n not in design.train_clips:
        raise WorkflowError(f"learning curve: N={n} is not in learning_curve.grid")
    return {c: "train" for c in design.train_clips[n]} | {
        c: SPLIT[c] for c in VAL_CLIPS + TEST_CLIPS
    }


def learning_curve_training_data(wildcards):
    """Inputs of one learning-curve network: the corpus's features and true codes of its clips,
    the new clips' jobs it needs, the corpus's feature statistics and chosen learning rate.
    """
    design = learning_curve_design()
    features = input_features(wildcards.inp)
    split = learning_curve_split(wildcards)
    own = [c for c in split if c not in design.part_of]
    parts = sorted({design.part_of[c] for c in split if c in design.part_of})
    out = {
        "features": expand(f"{RESULTS}/features/{features}/{{clip}}.npy", clip=own),
        "codes": f"{RESULTS}/learning_curve/codes",
        "clips": expand(f"{RESULTS}/learning_curve/clips/{{part}}", part=parts),
        "stats": f"{RESULTS}/features/{features}_stats.npz",
    }
    if TRAIN["select_lr"]:
        out["lr"] = f"{RESULTS}/train/lr_{features}.tsv"
    return out


def learning_curve_results(wildcards=None):
    """Every learning-curve network's predictions, in the design's run order (which the
    script labels them by), the corpus's true codes and the oracle budget's ceilings."""
    arch = LEARNING_CURVE.get("arch", "BBF")
    runs = learning_curve_design().runs
    return {
        "predictions": [
            f"{RESULTS}/learning_curve/n{n}/{inp}_{arch}_s{seed}.npz"
            for n, inp, seed in runs
        ],
        "codes": f"{RESULTS}/learning_curve/codes",
        "ceilings": f"{RESULTS}/oracle/ceilings.tsv",
    }
