"""Voice-transfer benchmark (issue 16): the corpus's held-out sentences and emotional prosody
spoken by Festival voices the networks never heard, through the model before and after the
robust-feature work, against the training voice.

Voices (:data:`talkinghead.voice_transfer.VOICES`): ``kal`` (the training voice; its renditions
are the corpus's own wavs), ``ked`` (US male diphone, ``festvox-kdlpc16k``) and ``slt`` (US
female HMM voice, ``festvox-us-slt-hts``); a voice that is not installed is skipped with a
message. Sentences, emotions, stressed words, prosody and affect: the plans of the corpus's
held-out clips (default the validation and test clips: 12 clips, every emotion; no training
clip), rendered by :func:`talkinghead.voice_transfer.speak`.

Models, with the corpus's AAM: ``paper`` (before: the paper-feature acoustic network the
export picks with ``synthesize.input: acoustic``, best per-frame CORR on the validation clips),
``paper-matched`` (the paper-feature network of the robust one's layout and seed,
``train/acoustic_FBF_s0.pt``) and ``robust`` (after: the exported bundle ``model/``, robust
features). Offline bidirectional networks.

Per voice and model: ``emotion_accuracy`` (the ``objective`` stand-in: the shrinkage LDA
trained on the training clips' true codes, as ``workflow/scripts/objective.py`` trains it,
scored on the predicted codes), ``emotion_posterior`` (its probability of the clip's emotion,
mean over clips; the LDA is nearly always sure, so it tracks the accuracy), ``lag_ms`` (mouth
opening against the loudness envelope, the paper features' log energy per frame: peak of the
clip-averaged cross-correlation, positive: the mouth is late), ``mouth_loudness_corr``
(their correlation at lag 0, mean over clips) and ``recognised`` (the clips classified
right). The row ``true`` scores the corpus's own true codes of the same clips (kal's voice)
for reference. Machine measures, not human judgements. Seeded by the corpus plan; deterministic.

Arousal contrast (issue 27 item 4, the measure fixed before any result was seen): each
held-out clip's plan is planned again at the shared affect levels
:data:`talkinghead.voice_transfer.AROUSAL_LEVELS` (-1 and +1: one standard deviation below and
above the emotion's typical intensity; :func:`talkinghead.voice_transfer.plan_at_affect`, the
generator's own draws with only the affect changed), spoken by each voice and run through each
model. The face's change is the clip-mean decoded shape at +1 minus that at -1 (the frame counts
differ: more affect is faster speech in most emotions), its size the root mean square over the
68 points, in inter-ocular distances of the AAM's mean shape
(:func:`~talkinghead.voice_transfer.arousal_change`). The true change is the same measure on
the generator's true landmarks of the same two plans (kal's voice, through
:func:`talkinghead.simulated.generate_clip_truth`), projected on the same AAM shape model and
decoded the same way, so that both live in the space the model can express. Per voice and
model: the median over the sentence pairs of the model's change, of the true change, of their
``ratio`` (target: at least 0.5) and of the ``gain`` (the signed projection of the model's
change on the true one, 1: the true change), each with a 95 % bootstrap interval over the
pairs. ``--extra`` adds checkpoints (e.g. the F0 ablation's ``train/f0log_BBF_s0.pt``,
offline inputs the bundle cannot carry: their features are made here as the workflow makes
them). ``--prefix CLIP`` has each voice speak that training clip before every clip and drops
its frames (context for the robust features' running normalisation, which otherwise starts
afresh on each 3 s clip).

Run: ``.venv/bin/python benchmarks/bench_voice_transfer.py --results results/synthetic
--out voice_transfer.tsv --contrast-out arousal_contrast.tsv --pairs-out arousal_pairs.tsv``
(six to nine minutes on one core of a loaded machine; ``--no-contrast``: the voice-transfer
table alone, a minute and a half).
"""

from __future__ import annotations

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import csv  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from functools import partial  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import torch  # noqa: E402
import yaml  # noqa: E402

from talkinghead import aam, acoustic, dataset, objective, savee  # noqa: E402
from talkinghead import evaluation as ev  # noqa: E402
from talkinghead import voice_transfer as vt  # noqa: E402
from talkinghead.aam.encoding import shape_code_from_landmarks  # noqa: E402
from talkinghead.blockwise import blockwise_features  # noqa: E402
from talkinghead.bundle import export_bundle, feature_settings, load_bundle  # noqa: E402
from talkinghead.f0_ablation import f0_input_features  # noqa: E402
from talkinghead.frames import frame_count, frame_times  # noqa: E402
from talkinghead.landmarks import interocular_distance  # noqa: E402
from talkinghead.simulated import generate_clip_truth, plan_from_config  # noqa: E402
from talkinghead.synthesize import speech_codes  # noqa: E402
from talkinghead.training import fit_stats, load_checkpoint, predict_codes  # noqa: E402

COLUMNS = ["voice", "model", "network", "n_clips", "emotion_accuracy", "emotion_posterior",
           "lag_ms", "mouth_loudness_corr", "recognised"]  # fmt: skip
CONTRAST = ("change_iod", "true_change_iod", "ratio", "gain")
CONTRAST_COLUMNS = ["voice", "model", "network", "n_pairs"] + [
    f"{m}{end}" for m in CONTRAST for end in ("", "_lo", "_hi")
]


def read_split(path: Path) -> dict[str, str]:
    with open(path, newline="") as fh:
        return {row["clip"]: row["split"] for row in csv.DictReader(fh, delimiter="\t")}


def best_paper_network(results: Path, split: dict[str, str]) -> Path:
    """The paper-feature acoustic checkpoint ``synthesize.input: acoustic`` exports: best
    per-frame CORR on the validation clips (as ``workflow/scripts/export_model.py`` chooses)."""
    codes = {c: dataset.load_codes(results / "codes" / f"{c}.npz") for c in split}
    stats = fit_stats([y for c, y in codes.items() if split[c] == "train"])
    val = sorted(c for c in codes if split[c] == "val")
    scores = {}
    for path in sorted((results / "train").glob("acoustic_*.pt")):
        with np.load(results / "predictions" / f"{path.stem}.npz") as data:
            predicted = {c: data[c] for c in val}
        scores[path] = ev.score_clips(predicted, codes, val, stats.mean, stats.std)[
            "corr_frame"
        ].mean()
    return max(scores, key=lambda k: scores[k] if np.isfinite(scores[k]) else -2.0)


def loudness(signal: np.ndarray, sr: int, n_frames: int, fps: float) -> np.ndarray:
    """The paper features' log energy per frame ``(n_frames,)`` (what evaluate.smk uses)."""
    times = frame_times(n_frames, fps)
    rows = acoustic.acoustic_features(signal, sr, times, include_f0=False)
    return rows[:, acoustic.FEATURE_NAMES.index("e")].astype(np.float64)


def checkpoint_codes(path: Path, sr: int, fps: float):
    """``codes(audio)`` of an F0-ablation checkpoint (``f0log``, ``f0norm``: 41 inputs the bundle
    cannot carry): the paper rows at its settings, then its F0 column set
    (:func:`talkinghead.f0_ablation.f0_input_features`), through the network."""
    model, meta = load_checkpoint(path)
    settings = feature_settings(meta)

    def codes(audio: np.ndarray) -> np.ndarray:
        n = max(1, frame_count(audio.size, sr, fps, rounding="ceil"))
        rows = blockwise_features(np.asarray(audio, np.float32), sr, n, fps, settings)
        rows = f0_input_features(rows, meta["input"])
        (out,) = predict_codes(model, [rows], meta["input_stats"], meta["code_stats"])
        return out.astype(np.float32)

    return codes


def with_prefix(codes_of, lead: np.ndarray, sr: int, fps: float):
    """``codes_of`` run on ``lead`` (whole frames of audio) followed by the clip, the lead's
    frames dropped."""
    n_lead = lead.size * fps / sr
    if abs(n_lead - round(n_lead)) > 1e-6:
        raise ValueError(f"the prefix is {n_lead} frames, not whole frames")
    return lambda audio: codes_of(np.concatenate([lead, audio]))[int(round(n_lead)) :]


def true_level_landmarks(plans, face_model, root: Path, fps: float, sr: int):
    """The generator's true faces of ``plans`` (the ``(low, high)`` plans of each clip),
    projected on ``face_model``'s shape model and decoded at its mean placement:
    ``{clip: (low (F1, 68, 2), high (F2, 68, 2))}``."""
    out = {}
    for clip, pair in plans.items():
        marks = []
        for k, plan in enumerate(pair):
            folder = root / f"level{k}"
            generate_clip_truth(folder, plan, fps=fps, sr=sr)
            with np.load(folder / "GroundTruth" / plan.speaker / f"{clip}.npz") as truth:
                shape = shape_code_from_landmarks(face_model, truth["landmarks"])
            codes = np.zeros((len(shape), face_model.n_code))
            codes[:, : face_model.n_shape] = shape
            marks.append(aam.decode_landmarks(face_model, codes))
        out[clip] = (marks[0], marks[1])
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--results", type=Path, default=Path("results/synthetic"))
    parser.add_argument("--config", type=Path, default=Path("config/config.yaml"))
    parser.add_argument(
        "--matched",
        default="train/acoustic_FBF_s0.pt",
        help="paper-feature checkpoint of the robust one's layout and seed",
    )
    parser.add_argument("--after", default="model", help="robust bundle, relative to --results")
    parser.add_argument("--voices", default=",".join(vt.VOICES))
    parser.add_argument("--splits", default="val,test")
    parser.add_argument("--out", type=Path, default=None, help="TSV of the table")
    parser.add_argument(
        "--extra",
        default="",
        help="more checkpoints, relative to --results, comma-separated (e.g. the F0 ablation's)",
    )
    parser.add_argument("--no-contrast", action="store_true", help="skip the arousal contrast")
    parser.add_argument(
        "--prefix",
        default="",
        help="a training clip each voice speaks before every clip, its frames dropped (context "
        "for the robust features' running normalisation, as in training's sessions)",
    )
    parser.add_argument("--contrast-out", type=Path, default=None, help="TSV of the contrast")
    parser.add_argument("--pairs-out", type=Path, default=None, help="TSV of every pair")
    args = parser.parse_args(argv)
    unknown = sorted(set(args.voices.split(",")) - set(vt.VOICES))
    if unknown:
        parser.error(f"unknown voices {', '.join(unknown)} (known: {', '.join(vt.VOICES)})")
    torch.set_num_threads(1)
    warnings.filterwarnings("ignore", category=UserWarning)
    started = time.perf_counter()

    cfg = yaml.safe_load(args.config.read_text())
    split = read_split(args.results / "split.tsv")
    splits = set(args.splits.split(","))
    every = {p.clip_id: p for p in plan_from_config(cfg["synthetic"], cfg["split"])}
    plans = [p for p in every.values() if p.split in splits]
    if args.prefix and split.get(args.prefix) != "train":
        parser.error(f"--prefix {args.prefix}: not a training clip of {args.results}")
    for p in plans:
        if split.get(p.clip_id) != p.split:
            sys.exit(f"{p.clip_id}: the config's split differs from {args.results}/split.tsv")
    emotions = {p.clip_id: p.emotion_code for p in plans}
    codes_dir = args.results / "codes"
    train = {
        c: dataset.load_codes(codes_dir / f"{c}.npz") for c, s in split.items() if s == "train"
    }
    classifier = objective.train_emotion_classifier(
        train, {c: savee.parse_clip_id(c).emotion for c in train}
    )

    after = load_bundle(args.results / args.after)
    tmp = tempfile.TemporaryDirectory()
    models = {}
    paper = {"paper": best_paper_network(args.results, split),
             "paper-matched": args.results / args.matched}  # fmt: skip
    for label, network in paper.items():
        export_bundle(Path(tmp.name) / label, network, args.results / "aam" / "model.npz",
                      sample_rate=after.sample_rate, fps=after.fps,
                      network_name=Path(network).stem)  # fmt: skip
        models[label] = load_bundle(Path(tmp.name) / label)
    models["robust"] = after
    fps, sr = after.fps, after.sample_rate
    # label -> (network name, codes(audio), the AAM its codes decode with)
    predictors = {
        label: (b.manifest["network_name"], partial(speech_codes, b, sr=sr), b.aam)
        for label, b in models.items()
    }
    for label, b in models.items():
        print(f"model {label}: {b.manifest['network_name']} "
              f"(features {b.features.get('variant', 'paper')})")  # fmt: skip
    for extra in filter(None, args.extra.split(",")):
        path = args.results / extra
        predictors[path.stem] = (path.stem, checkpoint_codes(path, sr, fps), after.aam)
        print(f"model {path.stem}: {extra}")

    levels = {}
    if not args.no_contrast:
        seed = int(cfg["synthetic"]["seed"])
        levels = {p.clip_id: tuple(vt.plan_at_affect(p, a, seed) for a in vt.AROUSAL_LEVELS)
                  for p in plans}  # fmt: skip
        true_levels = true_level_landmarks(levels, after.aam, Path(tmp.name) / "truth", fps, sr)
        iod = float(
            interocular_distance(aam.decode_landmarks(after.aam, np.zeros(after.aam.n_code)))[0]
        )
        print(
            f"arousal contrast: affect {vt.AROUSAL_LEVELS}, {len(levels)} sentence pairs, "
            f"mean-shape IOD {iod:.2f} px ({time.perf_counter() - started:.0f} s)",
            flush=True,
        )

    rows, contrast, per_pair = [], [], []
    voices = args.voices.split(",")
    for voice in voices:
        why = vt.voice_missing(voice)
        if why is not None:
            print(f"SKIP {voice}: {why}")
            continue
        audio = {p.clip_id: vt.speak(p, voice, fps=fps, sr=sr) for p in plans}
        n = {c: max(1, frame_count(a.size, sr, fps, rounding="ceil")) for c, a in audio.items()}
        loud = {c: loudness(a, sr, n[c], fps) for c, a in audio.items()}
        if voice == vt.TRAINING_VOICE:
            true = {c: dataset.load_codes(codes_dir / f"{c}.npz")[: n[c]] for c in audio}
            marks = {c: aam.decode_landmarks(after.aam, y) for c, y in true.items()}
            short = {c: loud[c][: len(y)] for c, y in true.items()}
            score = vt.transfer_scores(true, marks, short, emotions, classifier, fps)
            rows.append({"voice": voice, "model": "true", "network": "corpus codes"} | score)
        spoken = {c: [vt.speak(q, voice, fps=fps, sr=sr) for q in pair]
                  for c, pair in levels.items()}  # fmt: skip
        if args.prefix:
            lead = vt.speak(every[args.prefix], voice, fps=fps, sr=sr)
            print(f"prefix {args.prefix}: {lead.size / sr:.2f} s of {voice}", flush=True)
        for label, (name, plain, face_model) in predictors.items():
            codes_of = with_prefix(plain, lead, sr, fps) if args.prefix else plain
            pred = {c: codes_of(a) for c, a in audio.items()}
            marks = {c: aam.decode_landmarks(face_model, y) for c, y in pred.items()}
            score = vt.transfer_scores(pred, marks, loud, emotions, classifier, fps)
            rows.append({"voice": voice, "model": label, "network": name} | score)
            if spoken:
                pairs = {c: tuple(aam.decode_landmarks(face_model, codes_of(a)) for a in pair)
                         for c, pair in spoken.items()}  # fmt: skip
                result = vt.arousal_contrast(pairs, true_levels, iod)
                contrast.append({"voice": voice, "model": label, "network": name} | result)
                each = pd.DataFrame(vt.pair_changes(pairs, true_levels, iod))
                per_pair.append(each.assign(voice=voice, model=label, network=name))
        print(f"voice {voice}: done ({time.perf_counter() - started:.0f} s)", flush=True)
    table = pd.DataFrame(rows, columns=COLUMNS)
    print(
        f"\n{len(plans)} held-out clips ({args.splits}); objective stand-ins, not human results\n"
    )
    print(table.to_markdown(index=False, floatfmt=".3f"))
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        table.to_csv(args.out, sep="\t", index=False, float_format="%.4f")
    if contrast:
        frame = pd.DataFrame(contrast, columns=CONTRAST_COLUMNS)
        print(f"\nArousal contrast, affect {vt.AROUSAL_LEVELS[0]:+g} against "
              f"{vt.AROUSAL_LEVELS[1]:+g}: median over {len(levels)} sentence pairs "
              "[95 % bootstrap interval]; changes in IOD; target ratio >= 0.5\n")  # fmt: skip
        print(contrast_markdown(frame))
        if args.contrast_out is not None:
            args.contrast_out.parent.mkdir(parents=True, exist_ok=True)
            frame.to_csv(args.contrast_out, sep="\t", index=False, float_format="%.5f")
        if args.pairs_out is not None:
            args.pairs_out.parent.mkdir(parents=True, exist_ok=True)
            every_pair = pd.concat(per_pair)
            every_pair["split"] = every_pair["clip"].map(split)
            first = ["voice", "model", "network", "clip", "split"]
            every_pair = every_pair[first + [c for c in every_pair if c not in first]]
            every_pair.to_csv(args.pairs_out, sep="\t", index=False, float_format="%.6f")
    print(f"\n{time.perf_counter() - started:.0f} s")
    tmp.cleanup()
    return 0


def contrast_markdown(frame: pd.DataFrame) -> str:
    """The contrast table with each median and its interval in one cell."""
    shown = frame[["voice", "model", "network", "n_pairs"]].copy()
    for m in CONTRAST:
        digits = 4 if m.endswith("iod") else 2
        shown[m] = [f"{r[m]:.{digits}f} [{r[m + '_lo']:.{digits}f}, {r[m + '_hi']:.{digits}f}]"
                    for _, r in frame.iterrows()]  # fmt: skip
    return shown.to_markdown(index=False)


if __name__ == "__main__":
    raise SystemExit(main())
