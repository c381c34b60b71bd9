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

Run: ``.venv/bin/python benchmarks/bench_voice_transfer.py --results results/synthetic
--out voice_transfer.tsv`` (about a minute and a half on one core).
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
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import torch  # noqa: E402
import yaml  # noqa: E402

from talkinghead import aam, acoustic, dataset, objective, savee  # noqa: E402
from talkinghead import evaluation as ev  # noqa: E402
from talkinghead import voice_transfer as vt  # noqa: E402
from talkinghead.bundle import export_bundle, load_bundle  # noqa: E402
from talkinghead.frames import frame_count, frame_times  # noqa: E402
from talkinghead.simulated import plan_from_config  # noqa: E402
from talkinghead.synthesize import speech_codes  # noqa: E402
from talkinghead.training import fit_stats  # noqa: E402

COLUMNS = ["voice", "model", "network", "n_clips", "emotion_accuracy", "emotion_posterior",
           "lag_ms", "mouth_loudness_corr", "recognised"]  # fmt: skip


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
    plans = [p for p in plan_from_config(cfg["synthetic"], cfg["split"]) if p.split in splits]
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
    for label, b in models.items():
        print(f"model {label}: {b.manifest['network_name']} "
              f"(features {b.features.get('variant', 'paper')})")  # fmt: skip
    fps, sr = after.fps, after.sample_rate

    rows = []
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
        for label, bundle in models.items():
            pred = {c: speech_codes(bundle, a, sr) for c, a in audio.items()}
            marks = {c: aam.decode_landmarks(bundle.aam, y) for c, y in pred.items()}
            score = vt.transfer_scores(pred, marks, loud, emotions, classifier, fps)
            name = bundle.manifest["network_name"]
            rows.append({"voice": voice, "model": label, "network": name} | score)
        print(f"voice {voice}: done ({time.perf_counter() - started:.0f} s)", flush=True)
    table = pd.DataFrame(rows, columns=COLUMNS)
    print(
        f"\n{len(plans)} held-out clips ({args.splits}); objective stand-ins, not human results\n"
    )
    print(table.to_markdown(index=False, floatfmt=".3f"))
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        table.to_csv(args.out, sep="\t", index=False, float_format="%.4f")
    print(f"\n{time.perf_counter() - started:.0f} s")
    tmp.cleanup()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
