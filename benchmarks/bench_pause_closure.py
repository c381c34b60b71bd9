"""Pause closure benchmark (issue 26 item 5): does the mouth close in the pauses of real speech
as well as in the training voice's?

Measure: the mouth opening of the decoded landmarks (inner-lip gap,
:func:`talkinghead.landmarks.mouth_opening`, in inter-ocular distances of the clip's mean
face) averaged over the pause frames, over its average over the speech frames: the
pause/speech opening ratio. A face that closes its mouth in every pause has a low ratio; one
that keeps it open in pauses, a ratio near 1.

Pauses, from the audio alone, by a rule fixed before any result was looked at: each frame's
level is the RMS (dBFS) of the 33.3 ms window at its centre (at the model's rate,
:func:`talkinghead.controls.frame_levels_db`); the recording's speech level is the mean power
(in dB) of the frames within 30 dB of its loudest frame; a frame is *quiet* when it lies more
than :data:`PAUSE_BELOW_DB` (25) dB below the speech level, a *pause* frame when it lies in a run
of quiet frames at least :data:`PAUSE_MIN_S` (150 ms) long, a *speech* frame when it is not
quiet. Short quiet runs (stop closures) count as neither. Also printed: the opening over the pause
before the first word (``lead``: pause frames before the first 50 ms of speech) and over the
later pauses. The start of a recording is kept (no
frames are excluded): a live stream starts there, and the running normalisation's start is one
of the suspects.

Voices: the training voice (the corpus's test clips, from its ``manifest.tsv``, each a
recording of its own, pooled over the clips) and real recorded speech: CMU ARCTIC
``arctic_a0007`` (16 kHz, shipped in pysptk), its 8 kHz telephone version (300-3400 Hz band,
8 kHz, 16-bit, made here from the 16 kHz file), and Debian's ``/usr/share/sounds/alsa`` voice
prompts (48 kHz, 8 files of about 1.4 s, heard one after another as one recording; no other
recorded speech is installed here). ``--wav`` adds any other file.

Networks, through the library's own paths: ``offline`` (the bundle's bidirectional network,
:func:`talkinghead.synthesize.speech_codes`), ``causal`` (the causal network offline, the same
function with ``causal=True``; equal to the streaming exact mode), ``exact`` and ``low`` (the
causal network through :class:`talkinghead.streaming.Streamer`, exact and low-latency mode,
10 ms chunks, as ``talkinghead stream`` / ``serve`` run it).

Run: ``.venv/bin/python benchmarks/bench_pause_closure.py --model results/synthetic/model
--corpus results/synthetic [--modes offline causal low] [--out pause.tsv]``
"""

from __future__ import annotations

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import csv  # noqa: E402
import glob  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from scipy.signal import butter, sosfiltfilt  # noqa: E402

warnings.simplefilter("ignore")

#: A frame is quiet this many dB below the recording's speech level.
PAUSE_BELOW_DB = 25.0
#: A pause is a run of quiet frames at least this long, s.
PAUSE_MIN_S = 0.150
#: The speech level: mean power of the frames within this many dB of the loudest.
SPEECH_RANGE_DB = 30.0
#: The telephone band of the 8 kHz version, Hz.
TELEPHONE_BAND_HZ = (300.0, 3400.0)
MODES = ("offline", "causal", "exact", "low")
CHUNK_S = 0.010


def frame_classes(levels_db: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """Pause and speech frames of per-frame levels ``(F,)`` dBFS (module docstring):
    two ``(F,)`` bool arrays."""
    levels = np.asarray(levels_db, dtype=np.float64)
    if levels.size == 0:
        return np.zeros(0, bool), np.zeros(0, bool)
    power = 10.0 ** (levels / 10.0)
    loud = levels >= levels.max() - SPEECH_RANGE_DB
    speech_level = 10.0 * np.log10(power[loud].mean())
    quiet = levels < speech_level - PAUSE_BELOW_DB
    pause = np.zeros_like(quiet)
    min_run = int(np.ceil(PAUSE_MIN_S * fps - 1e-9))
    i = 0
    while i < quiet.size:
        if not quiet[i]:
            i += 1
            continue
        j = i
        while j < quiet.size and quiet[j]:
            j += 1
        if j - i >= min_run:
            pause[i:j] = True
        i = j
    return pause, ~quiet


def first_word(speech: np.ndarray, min_s: float = 0.05, fps: float = 60.0) -> int:
    """Index of the first frame of the first run of speech frames at least ``min_s`` long
    (the number of frames when there is none)."""
    run = max(1, int(round(min_s * fps)))
    for i in range(len(speech) - run + 1):
        if speech[i : i + run].all():
            return i
    return len(speech)


def opening_ratio(opening: np.ndarray, pause: np.ndarray, speech: np.ndarray) -> dict:
    """Mean opening over pause and speech frames and their ratio (NaN without pauses)."""
    opening = np.asarray(opening, dtype=np.float64)
    p = float(opening[pause].mean()) if pause.any() else float("nan")
    s = float(opening[speech].mean()) if speech.any() else float("nan")
    return {"pause": p, "speech": s, "ratio": p / s if s > 0 else float("nan")}


def telephone(signal: np.ndarray, sr: int) -> tuple[np.ndarray, int]:
    """The 8 kHz telephone version: 300-3400 Hz band, 8 kHz, 16-bit rounding."""
    from talkinghead.audio import resample

    sos = butter(4, TELEPHONE_BAND_HZ, btype="bandpass", fs=sr, output="sos")
    narrow = resample(sosfiltfilt(sos, signal), sr, 8000)
    return (np.round(np.clip(narrow, -1, 1) * 32767) / 32768).astype(np.float32), 8000


def recordings(corpus: Path | None, extra: list[str]) -> dict[str, list[tuple[np.ndarray, int]]]:
    """Name -> recordings ``(signal, sr)`` (the training voice: one per test clip)."""
    import pysptk

    from talkinghead.audio import load_audio

    out: dict[str, list[tuple[np.ndarray, int]]] = {}
    if corpus is not None:
        with open(corpus / "manifest.tsv", newline="") as fh:
            test = [r for r in csv.DictReader(fh, delimiter="\t") if r["split"] == "test"]
        wavs = []
        for r in test:
            path = corpus / "corpus" / "AudioData" / r["speaker"] / Path(r["audio"]).name
            if not path.is_file():
                raise SystemExit(f"{path}: the test clip {r['clip']}'s audio is missing")
            wavs.append(load_audio(path))
        out["training voice"] = wavs
    arctic = load_audio(pysptk.util.example_audio_file())
    out["arctic 16k"] = [arctic]
    out["arctic 8k tel"] = [telephone(*arctic)]
    prompts = [p for p in sorted(glob.glob("/usr/share/sounds/alsa/*.wav")) if "Noise" not in p]
    if prompts:
        parts = [load_audio(p) for p in prompts]
        sr = parts[0][1]
        out["alsa 48k"] = [(np.concatenate([x for x, _ in parts]), sr)]
    for path in extra:
        out[Path(path).name] = [load_audio(path)]
    return out


def codes_of(bundle, signal: np.ndarray, mode: str) -> np.ndarray:
    """The codes of mono ``signal`` at the bundle's rate through one network mode."""
    from talkinghead.streaming import Streamer, stream_signal
    from talkinghead.synthesize import speech_codes

    if mode in ("offline", "causal"):
        return speech_codes(bundle, signal, bundle.sample_rate, causal=mode == "causal")
    streamer = Streamer(bundle, render=False, low_latency=mode == "low")
    chunk = int(round(CHUNK_S * bundle.sample_rate))
    return np.stack([f.code for f in stream_signal(streamer, signal, chunk)])


def measure(bundle, voices: dict, modes) -> list[dict]:
    """One row per voice and mode: pause and speech opening (IOD), their ratio, frame counts."""
    from talkinghead import aam
    from talkinghead.audio import resample
    from talkinghead.controls import frame_levels_db
    from talkinghead.landmarks import interocular_distance, mouth_opening

    rows = []
    for name, recs in voices.items():
        signals = [resample(x, sr, bundle.sample_rate) for x, sr in recs]
        for mode in modes:
            opening, pauses, speech, leads = [], [], [], []
            for signal in signals:
                codes = codes_of(bundle, signal, mode)
                marks = aam.decode_landmarks(bundle.aam, codes)
                iod = float(interocular_distance(marks.mean(axis=0)))
                opening.append(mouth_opening(marks) / iod)
                levels = frame_levels_db(
                    signal, bundle.sample_rate, len(codes), bundle.fps, bundle.settings.window_s
                )
                p, s = frame_classes(levels, bundle.fps)
                pauses.append(p)
                speech.append(s)
                leads.append(p & (np.arange(p.size) < first_word(s)))
            pause, talk, lead = (np.concatenate(v) for v in (pauses, speech, leads))
            opening = np.concatenate(opening)
            r = opening_ratio(opening, pause, talk)
            rows.append(
                {"voice": name, "mode": mode, **r,
                 "lead_pause": float(opening[lead].mean()) if lead.any() else float("nan"),
                 "later_pause": float(opening[pause & ~lead].mean()),
                 "pause_frames": int(pause.sum()), "lead_frames": int(lead.sum()),
                 "speech_frames": int(talk.sum())}
            )  # fmt: skip
    return rows


def main() -> None:
    import torch

    from talkinghead.bundle import load_bundle

    torch.set_num_threads(1)
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", default="results/synthetic/model", help="bundle folder")
    ap.add_argument("--corpus", default="results/synthetic", help="results folder of the corpus")
    ap.add_argument("--no-corpus", action="store_true", help="real recordings only")
    ap.add_argument("--modes", nargs="+", choices=MODES, default=list(MODES))
    ap.add_argument("--wav", action="append", default=[], help="another recording")
    ap.add_argument("--out", help="write the table as TSV too")
    args = ap.parse_args()
    bundle = load_bundle(args.model)
    voices = recordings(None if args.no_corpus else Path(args.corpus), args.wav)
    rows = measure(bundle, voices, args.modes)
    print(
        f"model {args.model} ({bundle.manifest.get('network_name')}); pauses: > "
        f"{PAUSE_BELOW_DB:g} dB below the speech level for >= {PAUSE_MIN_S * 1000:g} ms"
    )
    print(
        f"{'voice':<16} {'mode':<8} {'pause':>7} {'speech':>7} {'ratio':>6}   {'lead':>7} "
        f"{'later':>7}   frames pause (lead) / speech"
    )
    for r in rows:
        print(
            f"{r['voice']:<16} {r['mode']:<8} {r['pause']:7.4f} {r['speech']:7.4f} "
            f"{r['ratio']:6.3f}   {r['lead_pause']:7.4f} {r['later_pause']:7.4f}   "
            f"{r['pause_frames']} ({r['lead_frames']}) / {r['speech_frames']}"
        )
    train = {r["mode"]: r["ratio"] for r in rows if r["voice"] == "training voice"}
    if train:
        for mode, ref in train.items():
            real = [r for r in rows if r["mode"] == mode and r["voice"] != "training voice"]
            gaps = [r["ratio"] - ref for r in real]
            if gaps:
                print(
                    f"{mode}: training voice {ref:.3f}; largest gap of a real recording "
                    f"{max(gaps, key=abs):+.3f} (target within 0.05)"
                )
    if args.out:
        from talkinghead.io import atomic_output

        with atomic_output(args.out, "pause table") as tmp, open(tmp, "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(rows[0]), delimiter="\t")
            writer.writeheader()
            writer.writerows(rows)


if __name__ == "__main__":
    main()
