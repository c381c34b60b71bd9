"""Invariance benchmark (issue 16): the same speech through common recording paths, through the
exported model, against the original.

Source: two clips of the corpus (default ``h01`` and ``sa01`` of the synthetic corpus) at
22.05 kHz mono 16-bit (a band-limited source, as many downloads are), with digital silence
(1 s before, 2 s between, 1 s after). Paths, each written to a file and read back as the
command line reads it (:func:`talkinghead.synthesize.load_speech`):

``16k``, ``44.1k``, ``48k`` (scipy polyphase resampling, 16-bit), ``44.1k-ffmpeg-stereo``
(ffmpeg's resampler, 2 channels), ``stereo`` (22.05 kHz, 2 channels), ``48k-stereo-24bit``,
``float`` (32-bit float WAV), ``dither`` (+-1 LSB triangular dither, 16-bit), ``-20dB`` and
``0dB`` (peak level, dithered to 16-bit), ``lowpass-8k`` (through 16 kHz and back).

Per path and model (``--model LABEL=FOLDER``, several): the correlation over time of the
codes with the original's (per code dimension, then the mean over the 16; the issue's target
>= 0.98 on every path), their RMS difference in the original's code standard deviations, and
the face in the digital silence: the largest landmark displacement from the original's face
over the frames at least 0.3 s inside the silences, in inter-ocular distances (target <=
0.005). Offline bidirectional network (``--causal`` for the causal one).

Run: ``.venv/bin/python benchmarks/bench_invariance.py --model paper=/path/to/model
--model robust=results/synthetic/model [--corpus results/synthetic/corpus/AudioData/SYN]``
"""

from __future__ import annotations

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import soundfile as sf  # noqa: E402
import torch  # noqa: E402

warnings.simplefilter("ignore")
torch.set_num_threads(1)

from talkinghead import aam, augment  # noqa: E402
from talkinghead.audio import ffmpeg_exe, load_audio, resample  # noqa: E402
from talkinghead.bundle import load_bundle  # noqa: E402
from talkinghead.frames import frame_times  # noqa: E402
from talkinghead.landmarks import interocular_distance  # noqa: E402
from talkinghead.synthesize import load_speech, speech_codes  # noqa: E402

SOURCE_SR = 22050
GAPS_S = (1.0, 2.0, 1.0)  # digital silence before, between and after the two clips
EDGE_S = 0.3  # silence frames this far from speech count as "in digital silence"


def source_signal(paths: list[Path]) -> tuple[np.ndarray, list[tuple[float, float]]]:
    """The two clips at 22.05 kHz, 16-bit, with the silences; and the silent stretches (s)."""
    clips = []
    for path in paths:
        signal, sr = load_audio(path)
        clips.append(resample(signal, sr, SOURCE_SR))
    gaps = [np.zeros(int(g * SOURCE_SR), np.float32) for g in GAPS_S]
    parts = [gaps[0], clips[0], gaps[1], clips[1], gaps[2]]
    signal = np.concatenate(parts)
    signal = np.round(signal / np.abs(signal).max() * 0.5 * 32767) / 32768.0  # -6 dB peak
    edges = np.cumsum([0] + [p.size for p in parts]) / SOURCE_SR
    silences = [(edges[0], edges[1]), (edges[2], edges[3]), (edges[4], edges[5])]
    return signal.astype(np.float32), silences


def write_paths(signal: np.ndarray, folder: Path) -> dict[str, Path]:
    """Each recording path's file (see the module docstring)."""
    rng = np.random.default_rng(0)
    out: dict[str, Path] = {}

    def save(name, x, sr, subtype="PCM_16", channels=1):
        path = folder / f"{name}.wav"
        x = np.clip(x, -1.0, 1.0 - 2.0**-15)
        sf.write(str(path), np.stack([x] * channels, axis=1) if channels > 1 else x, sr, subtype)
        out[name] = path

    save("original", signal, SOURCE_SR)
    for sr in (16000, 44100, 48000):
        save(f"{sr / 1000:g}k", resample(signal, SOURCE_SR, sr), sr)
    ff = folder / "44.1k-ffmpeg-stereo.wav"
    subprocess.run(
        [ffmpeg_exe(), "-v", "error", "-y", "-i", str(out["original"]), "-ar", "44100", "-ac",
         "2", "-c:a", "pcm_s16le", str(ff)],
        check=True,
    )  # fmt: skip
    out["44.1k-ffmpeg-stereo"] = ff
    save("stereo", signal, SOURCE_SR, channels=2)
    save("48k-stereo-24bit", resample(signal, SOURCE_SR, 48000), 48000, "PCM_24", 2)
    save("float", signal, SOURCE_SR, "FLOAT")
    save("dither", augment.dither(signal, rng), SOURCE_SR)
    peak = float(np.abs(signal).max())
    save("-20dB", augment.dither(augment.gain(signal / peak, -20.0), rng), SOURCE_SR)
    save("0dB", augment.dither(signal / peak * (1 - 2.0**-15), rng), SOURCE_SR)
    save("lowpass-8k", augment.resample_path(signal, SOURCE_SR, 16000), SOURCE_SR)
    return out


def silent_frames(n: int, fps: float, silences) -> np.ndarray:
    t = frame_times(n, fps)
    keep = np.zeros(n, bool)
    for a, b in silences:
        keep |= (t >= a + EDGE_S) & (t <= b - EDGE_S)
    return keep


def compare(bundle, files: dict[str, Path], silences, causal: bool) -> dict[str, tuple]:
    """Per path: (mean correlation, min correlation, RMS difference / std, silence motion)."""
    codes = {}
    for name, path in files.items():
        signal = load_speech(path, bundle.sample_rate)
        codes[name] = speech_codes(bundle, signal, bundle.sample_rate, causal=causal)
    ref = codes["original"]
    n = min(len(c) for c in codes.values())
    quiet = silent_frames(n, bundle.fps, silences)
    marks = {k: aam.decode_landmarks(bundle.aam, c[:n]) for k, c in codes.items()}
    iod = float(interocular_distance(marks["original"][quiet].mean(axis=0)))
    std = ref[:n].std(axis=0)
    rows = {}
    for name, c in codes.items():
        if name == "original":
            continue
        a, b = ref[:n], c[:n]
        corr = np.array([np.corrcoef(a[:, d], b[:, d])[0, 1] for d in range(a.shape[1])])
        rms = float(np.sqrt(np.mean(((a - b) / std) ** 2)))
        moved = np.linalg.norm(marks[name][quiet] - marks["original"][quiet], axis=-1)
        rows[name] = (float(corr.mean()), float(corr.min()), rms, float(moved.max()) / iod)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", action="append", required=True, help="LABEL=BUNDLE_FOLDER")
    ap.add_argument("--corpus", default="results/synthetic/corpus/AudioData/SYN")
    ap.add_argument("--clips", nargs=2, default=["h01", "sa01"])
    ap.add_argument("--causal", action="store_true", help="the causal network instead")
    args = ap.parse_args()
    models = dict(m.split("=", 1) for m in args.model)
    paths = [Path(args.corpus) / f"{c}.wav" for c in args.clips]
    for path in paths:
        if not path.is_file():
            raise SystemExit(f"{path}: not found (give --corpus, a folder of the clips)")
    signal, silences = source_signal(paths)
    print(
        f"source: {', '.join(args.clips)} at {SOURCE_SR} Hz, 16-bit, {signal.size / SOURCE_SR:.1f}"
        f" s with {sum(GAPS_S):g} s of digital silence; "
        f"{'causal' if args.causal else 'bidirectional'} network"
    )
    with tempfile.TemporaryDirectory() as tmp:
        files = write_paths(signal, Path(tmp))
        results = {}
        for label, folder in models.items():
            bundle = load_bundle(folder)
            name = bundle.manifest.get("network_name")
            variant = bundle.features.get("variant", "paper")
            print(f"model {label}: {folder} ({name}, features {variant})")
            results[label] = compare(bundle, files, silences, args.causal)
    labels = list(results)
    head = f"{'path':<22}" + "".join(
        f"| {lab[:10]:>10} corr (min)  rms  silence " for lab in labels
    )
    print(head)
    for path in next(iter(results.values())):
        line = f"{path:<22}"
        for lab in labels:
            mean, low, rms, moved = results[lab][path]
            line += f"| {mean:15.4f} ({low:5.3f}) {rms:5.3f} {moved:7.4f} "
        print(line)
    for lab in labels:
        vals = np.array(list(results[lab].values()))
        print(
            f"{lab}: worst path correlation {vals[:, 0].min():.4f} (target >= 0.98), worst "
            f"silence motion {vals[:, 3].max():.4f} IOD (target <= 0.005)"
        )


if __name__ == "__main__":
    main()
