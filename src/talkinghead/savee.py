"""The SAVEE database layout: clip names, emotions, discovery, manifest, split (paper 2.1, 4.1.1).

SAVEE (Surrey Audio-Visual Expressed Emotion) holds, per speaker, 120 clips:
15 for each of six emotions and 30 neutral. Video clips are named with one-digit
numbers (``AudioVisualClip/DC/a1.avi``), the separate audio with two digits
(``AudioData/DC/a01.wav``). Some downloads unpack one folder deeper
(``AudioVisualClip/AudioVisualClip/DC``); both are found. The embedded default
corpus is written in exactly this layout, so everything after ingest is shared.

A clip id is the video name without extension (``a1``, ``sa15``, ``n30``).
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from talkinghead.errors import InputError

EMOTION_CODES: tuple[str, ...] = ("a", "d", "f", "h", "n", "sa", "su")
EMOTIONS: dict[str, str] = {
    "a": "anger",
    "d": "disgust",
    "f": "fear",
    "h": "happiness",
    "n": "neutral",
    "sa": "sadness",
    "su": "surprise",
}
CLIPS_PER_EMOTION: dict[str, int] = {code: (30 if code == "n" else 15) for code in EMOTION_CODES}

_CLIP_RE = re.compile(r"^(sa|su|a|d|f|h|n)(\d{1,2})$")


@dataclass(frozen=True)
class ClipName:
    """A parsed clip id: emotion code and sentence number (1-based)."""

    emotion: str
    number: int

    @property
    def clip_id(self) -> str:
        """The video name without extension, e.g. ``sa3``."""
        return f"{self.emotion}{self.number}"

    @property
    def audio_stem(self) -> str:
        """The audio (and label) name without extension, e.g. ``sa03``."""
        return f"{self.emotion}{self.number:02d}"


def parse_clip_id(name: str) -> ClipName:
    """Parse ``a1``, ``a01``, ``sa15`` (with or without extension) into a :class:`ClipName`."""
    stem = Path(name).stem
    match = _CLIP_RE.match(stem)
    if not match:
        raise InputError(
            f"{name}: not a SAVEE clip name (expected an emotion code "
            f"{'/'.join(EMOTION_CODES)} followed by a number, e.g. a1 or sa15)"
        )
    return ClipName(match.group(1), int(match.group(2)))


def emotion_name_of(clip_id: str) -> str:
    """The emotion's name of a SAVEE-named clip (``sa3`` -> ``sadness``); ``""`` for a clip of
    another corpus (``corpus.kind: videos``), whose name carries no emotion."""
    try:
        return EMOTIONS[parse_clip_id(clip_id).emotion]
    except InputError:
        return ""


def clip_emotion_index(clip_id: str) -> int:
    """Index of the clip's emotion in :data:`EMOTION_CODES` (0..6)."""
    return EMOTION_CODES.index(parse_clip_id(clip_id).emotion)


def split_clips(
    clip_ids: list[str], seed: int, n_val: int, n_test: int, emotion_of=None
) -> dict[str, str]:
    """Assign each clip to ``train``, ``val`` or ``test`` with a fixed seed (paper: 108/6/6).

    The assignment is stratified by emotion where the counts allow it: validation
    and test clips are drawn round-robin over the emotions (in a seeded order), so
    that six test clips cover six different emotions, as a study of expressive
    speech needs. The result depends only on the sorted clip ids and the seed.
    ``emotion_of(clip_id)``: the clip's emotion (default: from its SAVEE name); a corpus
    without emotions (one group) is split by a seeded permutation alone.
    """
    emotion_of = emotion_of or (lambda cid: parse_clip_id(cid).emotion)
    ids = sorted(set(clip_ids))
    if n_val < 0 or n_test < 0 or n_val + n_test >= len(ids):
        raise InputError(
            f"split: {n_val} validation + {n_test} test clips leave no training clip "
            f"out of {len(ids)}"
        )
    rng = np.random.default_rng(seed)
    by_emotion: dict[str, list[str]] = {}
    for cid in ids:
        by_emotion.setdefault(emotion_of(cid), []).append(cid)
    pools = {emo: list(rng.permutation(members)) for emo, members in sorted(by_emotion.items())}
    order = list(rng.permutation(sorted(pools)))
    held: list[str] = []
    while len(held) < n_val + n_test:
        for emo in order:
            if pools[emo] and len(held) < n_val + n_test:
                held.append(pools[emo].pop())
    # Interleave so that validation and test both span the emotions.
    test = set(held[:n_test])
    val = set(held[n_test:])
    return {cid: "test" if cid in test else "val" if cid in val else "train" for cid in ids}


def find_speaker_dir(root: str | os.PathLike, kind: str, speaker: str) -> Path:
    """``<root>/<kind>/<speaker>`` or the nested ``<root>/<kind>/<kind>/<speaker>`` variant."""
    root = Path(root)
    if not root.is_dir():
        raise InputError(f"{root}: corpus root not found (set corpus.root in the config)")
    for candidate in (root / kind / speaker, root / kind / kind / speaker):
        if candidate.is_dir():
            return candidate
    raise InputError(f"{root}: no {kind}/{speaker} folder (nor {kind}/{kind}/{speaker})")


@dataclass(frozen=True)
class ClipFiles:
    """The files of one clip: the video, and the separate audio when present."""

    clip_id: str
    emotion: str
    number: int
    video: Path
    audio: Path | None


def discover_clips(root: str | os.PathLike, speaker: str) -> list[ClipFiles]:
    """Find every clip of ``speaker`` under a SAVEE-layout ``root``, sorted by emotion and number.

    Unknown file names in the video folder are an error (they would otherwise be
    skipped silently); the separate wav is used when present, else the clip's own
    audio track.
    """
    video_dir = find_speaker_dir(root, "AudioVisualClip", speaker)
    try:
        audio_dir: Path | None = find_speaker_dir(root, "AudioData", speaker)
    except InputError:
        audio_dir = None
    clips = []
    for path in sorted(video_dir.iterdir()):
        if path.name.startswith(".") or path.is_dir():
            continue
        if path.suffix.lower() not in (".avi", ".mp4", ".mov", ".mkv"):
            raise InputError(f"{path}: unsupported format {path.suffix!r} in the video folder")
        name = parse_clip_id(path.name)
        audio = None
        if audio_dir is not None:
            wav = audio_dir / f"{name.audio_stem}.wav"
            audio = wav if wav.is_file() else None
        clips.append(ClipFiles(name.clip_id, name.emotion, name.number, path, audio))
    if not clips:
        raise InputError(f"{video_dir}: no clips found")
    ids = [c.clip_id for c in clips]
    dupes = sorted({i for i in ids if ids.count(i) > 1})
    if dupes:
        raise InputError(f"{video_dir}: several files for clip(s) {', '.join(dupes)}")
    order = {code: i for i, code in enumerate(EMOTION_CODES)}
    return sorted(clips, key=lambda c: (order[c.emotion], c.number))


MANIFEST_COLUMNS = [
    "clip",
    "speaker",
    "emotion",
    "emotion_name",
    "sentence",
    "split",
    "n_frames",
    "n_video_frames",
    "n_audio_frames",
    "fps",
    "width",
    "height",
    "sample_rate",
    "duration_s",
    "video",
    "audio",
]


def check_decodes(path: str | os.PathLike, stream: str = "v") -> None:
    """Decode every frame of the file's first video (``"v"``) or audio (``"a"``) stream with
    ffmpeg, discarding the output; any decoding error (flipped bytes, a cut-off last frame)
    raises :class:`InputError` naming the file and ffmpeg's first complaint."""
    import subprocess

    from talkinghead.audio import ffmpeg_exe

    cmd = [ffmpeg_exe(), "-nostdin", "-v", "error", "-i", str(path), "-map", f"0:{stream}:0"]
    proc = subprocess.run(cmd + ["-f", "null", "-"], capture_output=True)
    complaints = proc.stderr.decode(errors="replace").strip().splitlines()
    if proc.returncode != 0 or complaints:
        kind = "video" if stream == "v" else "audio"
        first = complaints[0] if complaints else f"ffmpeg exit status {proc.returncode}"
        raise InputError(f"{path}: the {kind} does not decode completely (damaged: {first})")


def manifest_row(
    clip_id: str, video: Path, audio: Path | None, labels: dict, tolerance_frames: int = 1
) -> dict:
    """One manifest row (:data:`MANIFEST_COLUMNS`) of a clip: ``labels`` gives ``speaker``,
    ``emotion``, ``emotion_name``, ``sentence``, ``split``; the rest is read from the files,
    which must decode completely and agree in duration (see :func:`build_manifest`)."""
    from talkinghead.audio import load_audio
    from talkinghead.frames import frame_count
    from talkinghead.video import probe_video

    info = probe_video(video)
    check_decodes(video, "v")
    source = audio if audio is not None else video
    if audio is None:
        check_decodes(video, "a")
    signal, sr = load_audio(source)
    n_samples = len(signal)
    n_aud = frame_count(n_samples, sr, info["fps"], rounding="floor")
    gap = abs(info["n_frames"] / info["fps"] - n_samples / sr) * info["fps"]
    if gap > tolerance_frames:
        raise InputError(
            f"{source}: the audio lasts {n_samples / sr:.3f} s, the video {Path(video).name} "
            f"{info['n_frames'] / info['fps']:.3f} s ({gap:.1f} frames apart, more than "
            f"corpus.av_tolerance_frames = {tolerance_frames}); a truncated or mismatched file"
        )
    return {
        "clip": clip_id,
        **{k: labels[k] for k in ("speaker", "emotion", "emotion_name", "sentence", "split")},
        "n_frames": min(info["n_frames"], n_aud),
        "n_video_frames": info["n_frames"],
        "n_audio_frames": n_aud,
        "fps": info["fps"],
        "width": info["size"][0],
        "height": info["size"][1],
        "sample_rate": sr,
        "duration_s": n_samples / sr,
        "video": str(video),
        "audio": str(audio) if audio is not None else "",
    }


def build_manifest(
    root: str | os.PathLike,
    speaker: str,
    split_seed: int,
    n_val: int,
    n_test: int,
    tolerance_frames: int = 1,
):
    """One row per clip (see :data:`MANIFEST_COLUMNS`), with the fixed-seed split.

    Frame rate, size and sample rate are read from each file, never assumed. Every clip's
    video and audio must decode completely (:func:`check_decodes`, and a WAV must hold all
    the samples its header declares), their durations must agree within ``tolerance_frames``
    video frames, and all clips must share one sample rate and one frame rate; the first
    problem raises :class:`InputError` naming the file. A clip without a separate ``.wav``
    takes its own audio track. ``n_frames`` is the number of paired frames (the shorter of
    video and audio).
    """
    import pandas as pd

    clips = discover_clips(root, speaker)
    split = split_clips([c.clip_id for c in clips], split_seed, n_val, n_test)
    rows = [
        manifest_row(
            clip.clip_id,
            clip.video,
            clip.audio,
            {
                "speaker": speaker,
                "emotion": clip.emotion,
                "emotion_name": EMOTIONS[clip.emotion],
                "sentence": clip.number,
                "split": split[clip.clip_id],
            },
            tolerance_frames,
        )
        for clip in clips
    ]
    table = pd.DataFrame(rows, columns=MANIFEST_COLUMNS)
    corpus_rates(table)
    return table


def corpus_rates(table) -> tuple[int, float]:
    """``(sample_rate, fps)`` shared by every clip of a manifest; :class:`InputError` naming
    the clips that differ from the rest when a corpus mixes rates."""
    out = []
    for column, unit in (("sample_rate", "Hz"), ("fps", "fps")):
        counts = table[column].value_counts()
        if len(counts) == 0:
            raise InputError("the manifest holds no clips")
        if len(counts) > 1:
            odd = table[table[column] != counts.index[0]]
            files = ", ".join(
                f"{r.audio or r.video} ({getattr(r, column):g} {unit})"
                for r in odd.head(3).itertuples()
            )
            raise InputError(
                f"the corpus mixes {column.replace('_', ' ')}s: most clips have "
                f"{counts.index[0]:g} {unit}, but {files}; convert them to one rate"
            )
        out.append(counts.index[0])
    return int(out[0]), float(out[1])


def read_manifest(path: str | os.PathLike):
    """Read a manifest TSV written by the ingest rule."""
    import pandas as pd

    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: manifest not found")
    table = pd.read_csv(path, sep="\t", dtype={"clip": str, "audio": str}, keep_default_na=False)
    missing = [c for c in MANIFEST_COLUMNS if c not in table.columns]
    if missing:
        raise InputError(f"{path}: manifest lacks column(s) {', '.join(missing)}")
    return table


#: Paper 2.1: SAVEE speaker DC as paired frames.
PAPER_TOTAL_PAIRS = 27765


def corpus_summary(manifest):
    """Clips, paired frames and seconds per emotion, with totals and the paper's pair count."""
    import pandas as pd

    rows = []
    for code in EMOTION_CODES:
        part = manifest[manifest["emotion"] == code]
        if len(part):
            rows.append(
                {
                    "emotion": EMOTIONS[code],
                    "clips": len(part),
                    "paired_frames": int(part["n_frames"].sum()),
                    "seconds": round(float(part["duration_s"].sum()), 1),
                    "train/val/test": "/".join(
                        str(int((part["split"] == s).sum())) for s in ("train", "val", "test")
                    ),
                }
            )
    total = {
        "emotion": "total",
        "clips": len(manifest),
        "paired_frames": int(manifest["n_frames"].sum()),
        "seconds": round(float(manifest["duration_s"].sum()), 1),
        "train/val/test": "/".join(
            str(int((manifest["split"] == s).sum())) for s in ("train", "val", "test")
        ),
    }
    paper = {"emotion": "paper (SAVEE DC)", "clips": 120, "paired_frames": PAPER_TOTAL_PAIRS}
    return pd.DataFrame(rows + [total, paper])
