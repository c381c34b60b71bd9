"""A folder of one's own videos as a corpus (``corpus.kind: videos``, issue 25 item 2).

The videos are read in place: any container ffmpeg reads, one frontal speaker, each file a
clip named by its stem (characters other than letters, digits, ``-`` and ``_`` become ``_``).
An optional CSV (``corpus.labels``; columns ``clip``, ``emotion``, ``transcript``) gives
emotions and transcripts; without them the label-free parts of the workflow run alone.
What each label column, filled for every usable clip, adds is :class:`LabelParts`: the
transcripts feed the forced alignment (the phone labels); with the emotions too, the
comparative method and what compares with it (Table 1, the baselines, the per-emotion
tables, the emotion stand-ins). A corpus whose every clip has an emotion names its clips as
SAVEE does (:func:`emotion_names`: ``h1``, ``n2``), since those parts read a clip's emotion
from its name; the report names each clip's file. :func:`omissions` says what is left out.

Before any job, :func:`screen_folder` probes every clip (duration, frame rate, sound) and
counts faces on a few frames (the face mesh of the optional environment, as automatic
landmarks do); very short clips, clips without sound, without a face or with several faces,
and clips at another frame rate than ``media.fps`` are named in one table and left out.
Frame and sample rates are kept, not resampled: resampling the frame rate would drop,
repeat or blend frames of the paired audio-visual frames the method learns from, and the
features are computed at the file's own sample rate (all usable clips must share one).

The screen's results are cached (``screen.tsv``, by file size and modification time), so
that only new or changed clips are probed again when the workflow is read.
"""

from __future__ import annotations

import csv
import io
import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from talkinghead.errors import InputError
from talkinghead.savee import EMOTIONS

#: File name endings taken for videos (case-insensitive); other files in the folder are ignored.
VIDEO_EXTENSIONS = (".avi", ".mp4", ".mov", ".mkv", ".webm", ".m4v", ".mpg", ".mpeg", ".wmv")
#: Columns of the screen table, one row per video file.
SCREEN_COLUMNS = (
    "clip",
    "file",
    "size",
    "mtime_ns",
    "duration_s",
    "fps",
    "sample_rate",
    "faces",
    "reason",
)
#: Frames per clip on which faces are counted (evenly spread inside the clip).
FACE_FRAMES = 3

_UNSAFE = re.compile(r"[^A-Za-z0-9_-]")


@dataclass(frozen=True)
class VideoClip:
    """One video file of the folder and its clip id."""

    clip_id: str
    path: Path


def clip_id_of(path: str | os.PathLike) -> str:
    """The clip id of a video file: its stem, unsafe characters as ``_`` (``My take 1.mov``
    -> ``My_take_1``)."""
    return _UNSAFE.sub("_", Path(path).stem)


def discover_videos(folder: str | os.PathLike) -> list[VideoClip]:
    """Every video file directly in ``folder`` (:data:`VIDEO_EXTENSIONS`), sorted by clip id;
    :class:`InputError` for a missing folder, no video, or two files with one clip id."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"{folder}: video folder not found (set corpus.root in the config)")
    clips = [
        VideoClip(clip_id_of(p), p)
        for p in sorted(folder.iterdir())
        if p.is_file() and not p.name.startswith(".") and p.suffix.lower() in VIDEO_EXTENSIONS
    ]
    if not clips:
        raise InputError(
            f"{folder}: no video files (expected {', '.join(VIDEO_EXTENSIONS)} directly inside)"
        )
    seen: dict[str, Path] = {}
    for clip in clips:
        if clip.clip_id in seen:
            raise InputError(
                f"{folder}: {seen[clip.clip_id].name} and {clip.path.name} both make clip id "
                f"{clip.clip_id!r}; rename one"
            )
        seen[clip.clip_id] = clip.path
    return sorted(clips, key=lambda c: c.clip_id)


def read_labels(path: str | os.PathLike, clip_ids: list[str]) -> dict[str, dict[str, str]]:
    """The optional CSV: clip id -> ``{"emotion": code or "", "transcript": text or ""}``.

    Columns ``clip`` (a clip id or file name), ``emotion`` (a SAVEE code such as ``h`` or a
    name such as ``happiness``), ``transcript``; either of the last two may be missing or
    empty. A clip the folder lacks, an unknown emotion or a missing ``clip`` column is an
    :class:`InputError` naming the line.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: labels CSV not found (corpus.labels)")
    rows = list(csv.DictReader(io.StringIO(path.read_text(encoding="utf-8-sig"))))
    names = {v: k for k, v in EMOTIONS.items()}
    out: dict[str, dict[str, str]] = {}
    known = set(clip_ids)
    for line, row in enumerate(rows, start=2):
        if "clip" not in row:
            raise InputError(f"{path}: no 'clip' column (columns: clip, emotion, transcript)")
        clip = clip_id_of(row["clip"].strip())
        if clip not in known:
            raise InputError(f"{path} line {line}: clip {row['clip']!r} is not in the folder")
        emotion = (row.get("emotion") or "").strip().lower()
        if emotion and emotion not in EMOTIONS:
            if emotion not in names:
                raise InputError(
                    f"{path} line {line}: emotion {emotion!r} is not one of "
                    f"{', '.join(sorted(names))} (or their codes {', '.join(EMOTIONS)})"
                )
            emotion = names[emotion]
        out[clip] = {"emotion": emotion, "transcript": (row.get("transcript") or "").strip()}
    return out


def labels_complete(labels: dict[str, dict[str, str]], clips: list[str], key: str) -> bool:
    """Whether every clip of ``clips`` has a non-empty ``key`` (emotion or transcript)."""
    return bool(clips) and all(labels.get(c, {}).get(key) for c in clips)


def probe_media(path: str | os.PathLike) -> dict:
    """``duration_s``, ``fps`` (0 without video) and ``sample_rate`` (0 without sound) of a
    file, from ffmpeg's description of its streams (nothing is decoded)."""
    from talkinghead.audio import ffmpeg_exe

    done = subprocess.run(
        [ffmpeg_exe(), "-nostdin", "-hide_banner", "-i", str(path)],
        capture_output=True,
        text=True,
        errors="replace",
    )
    text = done.stderr
    if "Invalid data found" in text or "Stream #" not in text:
        raise InputError(f"{path}: ffmpeg cannot read this file as a video")
    duration = re.search(r"Duration: (\d+):(\d+):(\d+(?:\.\d+)?)", text)
    seconds = 0.0
    if duration:
        h, m, s = duration.groups()
        seconds = int(h) * 3600 + int(m) * 60 + float(s)
    video = re.search(r"Stream #[^\n]*Video:[^\n]*?(\d+(?:\.\d+)?) (?:fps|tbr)", text)
    audio = re.search(r"Stream #[^\n]*Audio:[^\n]*?(\d+) Hz", text)
    return {
        "duration_s": seconds,
        "fps": float(video.group(1)) if video else 0.0,
        "sample_rate": int(audio.group(1)) if audio else 0,
    }


def exclusion_reason(probe: dict, faces: list[int], min_s: float, fps: float) -> str:
    """Why a probed clip is left out ("" when usable): too short, no video, no sound,
    another frame rate than ``fps``, no face or several faces on most sampled frames."""
    if probe["fps"] <= 0:
        return "no video stream (not a video that ffmpeg reads)"
    if probe["duration_s"] < min_s:
        return f"too short ({probe['duration_s']:.2f} s, corpus.min_clip_s is {min_s:g} s)"
    if probe["sample_rate"] <= 0:
        return "no sound (no audio stream)"
    if abs(probe["fps"] - fps) > 0.01:
        return f"frame rate {probe['fps']:g} fps, media.fps is {fps:g} (re-encode or set media.fps)"
    majority = len(faces) // 2 + 1
    if sum(n == 0 for n in faces) >= majority:
        return "no face found"
    if sum(n > 1 for n in faces) >= majority:
        return f"more than one face ({max(faces)} faces found)"
    return ""


def _read_cache(path: Path) -> dict[str, dict[str, str]]:
    if not path.is_file():
        return {}
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f, delimiter="\t"))
    if not rows or set(SCREEN_COLUMNS) - set(rows[0]):
        return {}
    return {r["file"]: r for r in rows}


def _cached_probe(cached: dict | None, key: dict) -> tuple[dict, list[int]] | None:
    """``(probe, faces)`` of a cache row of the same file version, else None (also for a row
    that does not parse: the file is probed again)."""
    if not cached or any(cached.get(k) != v for k, v in key.items()):
        return None
    try:
        faces = [int(n) for n in cached["faces"].split(",") if n]
        return {k: float(cached[k]) for k in ("duration_s", "fps", "sample_rate")}, faces
    except (ValueError, AttributeError):
        return None


def screen_table_text(rows: list[dict]) -> str:
    """The screen table as TSV text (:data:`SCREEN_COLUMNS`)."""
    out = io.StringIO()
    writer = csv.DictWriter(out, SCREEN_COLUMNS, delimiter="\t", lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return out.getvalue()


def screen_folder(
    folder: str | os.PathLike,
    cache: str | os.PathLike,
    min_s: float,
    fps: float,
    count_faces=None,
) -> list[dict]:
    """One row per video file of ``folder`` (:data:`SCREEN_COLUMNS`); ``reason`` is empty
    for a usable clip. ``count_faces(paths, times) -> [[faces per time], ...]`` counts faces
    (default :func:`count_faces_annotate`: the optional environment's face mesh); clips
    already in ``cache`` with the same size and modification time are not probed again.
    The table is written back to ``cache`` (atomically)."""
    from talkinghead.io import write_text_atomic

    count_faces = count_faces or count_faces_annotate
    cache = Path(cache)
    old = _read_cache(cache)
    rows = []
    for clip in discover_videos(folder):
        stat = clip.path.stat()
        key = {"size": str(stat.st_size), "mtime_ns": str(stat.st_mtime_ns)}
        found = _cached_probe(old.get(str(clip.path)), key)
        if found is not None:
            probe, faces = found
        else:
            try:
                probe = probe_media(clip.path)
            except InputError:  # left out below, as a file without a video stream
                probe = {"duration_s": 0.0, "fps": 0.0, "sample_rate": 0}
            faces = []
        rows.append({"clip": clip.clip_id, "file": str(clip.path), **key, **probe, "faces": faces})
    # faces are counted only where the cheap checks pass (unusable clips are not decoded)
    need = [
        i for i, r in enumerate(rows) if not r["faces"] and not exclusion_reason(r, [1], min_s, fps)
    ]
    if need:
        times = [
            [rows[i]["duration_s"] * (k + 1) / (FACE_FRAMES + 1) for k in range(FACE_FRAMES)]
            for i in need
        ]
        counts = count_faces([rows[i]["file"] for i in need], times)
        for i, faces in zip(need, counts, strict=True):
            rows[i]["faces"] = [int(n) for n in faces]
    for row in rows:
        row["reason"] = exclusion_reason(row, row["faces"] or [1], min_s, fps)
        row["sample_rate"] = int(row["sample_rate"])
    out = [{**r, "faces": ",".join(map(str, r["faces"]))} for r in rows]
    write_text_atomic(cache, screen_table_text(out), "video screen table")
    return out


def common_rate_reasons(rows: list[dict]) -> list[dict]:
    """``rows`` with the usable clips at another sample rate than most usable clips left out
    (reason named): the corpus keeps one sample rate."""
    usable = [r for r in rows if not r["reason"]]
    if not usable:
        return rows
    rates = [r["sample_rate"] for r in usable]
    common = max(sorted(set(rates)), key=rates.count)
    for row in usable:
        if row["sample_rate"] != common:
            row["reason"] = (
                f"sample rate {row['sample_rate']} Hz, most clips have {common} Hz "
                "(re-encode it to one rate)"
            )
    return rows


def check_enough(
    rows: list[dict], n_val: int, n_test: int, min_train: int = 2, table: str = "the screen table"
) -> list[str]:
    """The usable clip ids; :class:`InputError` (one line) when fewer remain than the split
    needs (``n_val + n_test`` held out, at least ``min_train`` to train on); ``table`` names
    where the reasons are."""
    usable = [r["clip"] for r in rows if not r["reason"]]
    need = n_val + n_test + min_train
    if len(usable) < need:
        left = len(rows) - len(usable)
        raise InputError(
            f"{len(usable)} usable clip(s) of {len(rows)} ({left} left out: see {table}), "
            f"but the split needs at least {need} (split.n_val {n_val} + split.n_test "
            f"{n_test} + {min_train} to train on); record more clips or lower the split"
        )
    return usable


def build_manifest(
    rows: list[dict],
    split: dict[str, str],
    labels: dict[str, dict[str, str]],
    speaker: str,
    tolerance_frames: int = 1,
):
    """The manifest (:data:`talkinghead.savee.MANIFEST_COLUMNS`) of the usable clips of a
    screen table ``rows``, in the split ``split``; the emotion from ``labels`` (empty where
    none is given); ``sentence`` numbers the clips in order. Files are checked as SAVEE's
    (:func:`talkinghead.savee.manifest_row`)."""
    import pandas as pd

    from talkinghead.savee import MANIFEST_COLUMNS, corpus_rates, manifest_row

    usable = [r for r in rows if not r["reason"]]
    table = []
    for number, row in enumerate(usable, start=1):
        emotion = labels.get(row["clip"], {}).get("emotion", "")
        meta = {
            "speaker": speaker,
            "emotion": emotion,
            "emotion_name": EMOTIONS.get(emotion, ""),
            "sentence": number,
            "split": split[row["clip"]],
        }
        table.append(manifest_row(row["clip"], Path(row["file"]), None, meta, tolerance_frames))
    table = pd.DataFrame(table, columns=MANIFEST_COLUMNS)
    corpus_rates(table)
    return table


def excluded_table_text(rows: list[dict]) -> str:
    """The clips left out as TSV text: ``clip``, ``file``, ``reason``."""
    out = io.StringIO()
    writer = csv.writer(out, delimiter="\t", lineterminator="\n")
    writer.writerow(["clip", "file", "reason"])
    writer.writerows([r["clip"], r["file"], r["reason"]] for r in rows)
    return out.getvalue()


def alignment_outcome(label_path: str | os.PathLike) -> str:
    """Why the forced alignment gave a clip no phones (its label file's ``# excluded:``
    line), or ``""`` when it gave some."""
    from talkinghead.phonetic import read_labels

    if read_labels(label_path):
        return ""
    text = Path(label_path).read_text(encoding="utf-8", errors="replace").strip()
    return text.removeprefix("# excluded:").strip() or "no phone labels"


def alignment_lines(outcomes: dict[str, str]) -> list[str]:
    """Markdown lines of the forced alignment: clips aligned, and each clip without phones
    with why (``outcomes``: clip -> :func:`alignment_outcome`); none without outcomes."""
    if not outcomes:
        return []
    failed = {c: why for c, why in outcomes.items() if why}
    lines = [
        "## Forced alignment",
        "",
        f"{len(outcomes) - len(failed)} of {len(outcomes)} clips aligned (labels/<clip>.lab)"
        + ("; left out of the phoneme input:" if failed else "."),
        "",
    ]
    lines += [f"- {c}: {why}" for c, why in sorted(failed.items())]
    return lines + ([""] if failed else [])


def report_text(
    rows: list[dict],
    left_out: list,
    manifest_path: str | os.PathLike,
    alignment: dict[str, str] | None = None,
) -> str:
    """The video corpus's report (Markdown): clips found, used and left out (with a count
    per reason), the split, the file of each clip named by emotion (:func:`renamed_table`),
    the forced alignment's outcome (``alignment``: clip -> :func:`alignment_outcome`), and
    each part of the paper left out with why (``left_out``: :func:`omissions`)."""
    from talkinghead.savee import read_manifest

    manifest = read_manifest(manifest_path)
    excluded = [r for r in rows if r["reason"]]
    kinds: dict[str, int] = {}
    for row in excluded:
        kinds[row["reason"].split(" (")[0]] = kinds.get(row["reason"].split(" (")[0], 0) + 1
    split = manifest["split"].value_counts().to_dict()
    lines = [
        "# Video corpus",
        "",
        f"{len(rows)} video files, {len(manifest)} clips used, {len(excluded)} left out "
        "(videos/excluded.tsv names each).",
        "",
        f"Split: {split.get('train', 0)} train, {split.get('val', 0)} validation, "
        f"{split.get('test', 0)} test clips; {int(manifest['n_frames'].sum())} paired frames, "
        f"{float(manifest['duration_s'].sum()):.1f} s.",
        "",
        "| left out because | clips |",
        "|---|---|",
        *(f"| {k} | {n} |" for k, n in sorted(kinds.items())),
        "",
        *renamed_table(rows),
        *alignment_lines(alignment or {}),
        "## Parts of the paper left out",
        "",
        *(f"- {part}: {why}." for part, why in left_out),
        "",
    ]
    return "\n".join(lines)


@dataclass(frozen=True)
class LabelParts:
    """Which labels the CSV gives for every usable clip, and so which parts of the paper's
    workflow a video corpus runs (:func:`label_parts`).

    ============  ===========  =========================================================
    emotions      transcripts  runs, beside the proposed method (which needs no labels)
    ============  ===========  =========================================================
    no            no           nothing more
    no            yes          the forced alignment (phone labels, the phone set)
    yes           no           clips named by emotion: a split stratified by emotion,
                               per-emotion mean codes in the model (``--emotion``)
    yes           yes          all of the above, the comparative method, the phones-only
                               and realistic baselines, Table 1 with its per-emotion
                               breakdown, the voice profiles, the emotion stand-ins
    ============  ===========  =========================================================

    A label column counts only when it is filled for every usable clip: a part trained or
    scored on some clips only would not be the paper's.
    """

    emotions: bool
    transcripts: bool

    @property
    def comparative(self) -> bool:
        """Whether the phoneme+emotion input (the comparative method) and what needs it run."""
        return self.emotions and self.transcripts


def label_parts(labels: dict[str, dict[str, str]], clips: list[str]) -> LabelParts:
    """The :class:`LabelParts` of the usable ``clips`` under the CSV's ``labels``."""
    return LabelParts(
        emotions=labels_complete(labels, clips, "emotion"),
        transcripts=labels_complete(labels, clips, "transcript"),
    )


#: Clips of one emotion a corpus named by emotion may hold (SAVEE's names have two digits).
MAX_PER_EMOTION = 99


def emotion_names(labels: dict[str, dict[str, str]], clips: list[str]) -> dict[str, str]:
    """Clip id -> its name by emotion, as SAVEE names clips (``h1``, ``h2``, ``n1``): the
    emotion's code and the clip's number among that emotion's clips in clip-id order. The
    comparative method, Table 1 and the per-emotion tables read a clip's emotion from its
    name (:func:`talkinghead.savee.parse_clip_id`). One :class:`InputError` when an emotion
    has more than :data:`MAX_PER_EMOTION` clips."""
    count: dict[str, int] = {}
    out = {}
    for clip in sorted(clips):
        code = labels[clip]["emotion"]
        count[code] = count.get(code, 0) + 1
        out[clip] = f"{code}{count[code]}"
    over = {code: n for code, n in count.items() if n > MAX_PER_EMOTION}
    if over:
        code, n = sorted(over.items())[0]
        raise InputError(
            f"corpus.labels: {n} clips of emotion {EMOTIONS[code]!r}, but a corpus named by "
            f"emotion holds at most {MAX_PER_EMOTION} of each (SAVEE's clip names); leave "
            "the emotion column empty, or use fewer clips of that emotion"
        )
    return out


def rename_clips(
    rows: list[dict], labels: dict[str, dict[str, str]], names: dict[str, str]
) -> tuple[list[dict], dict[str, dict[str, str]]]:
    """The screen ``rows`` and ``labels`` with the usable clips under their ``names``
    (:func:`emotion_names`); the clips left out keep their ids (each row keeps its file)."""
    rows = [r if r["reason"] else {**r, "clip": names[r["clip"]]} for r in rows]
    return rows, {names[c]: v for c, v in labels.items() if c in names}


def transcripts_text(labels: dict[str, dict[str, str]], clips: list[str]) -> str:
    """The ``clips``' transcripts as the aligner reads them (``clip<TAB>text``, see
    :func:`talkinghead.alignment.read_transcripts`), white space as single spaces."""
    lines = ["clip\ttext"]
    lines += [f"{c}\t{' '.join(labels[c]['transcript'].split())}" for c in clips]
    return "\n".join(lines) + "\n"


def renamed_table(rows: list[dict]) -> list[str]:
    """Markdown lines naming the file of each usable clip whose name is not its file's stem
    (a corpus named by emotion); none when every clip keeps its file's name."""
    renamed = [r for r in rows if not r["reason"] and r["clip"] != clip_id_of(r["file"])]
    if not renamed:
        return []
    return [
        "## Clip names",
        "",
        "The CSV gives every clip an emotion, so the clips are named as SAVEE's are (the "
        "emotion's code and a number, in the order of the files' names): the comparative "
        "method, Table 1 and the per-emotion tables read a clip's emotion from its name.",
        "",
        "| clip | file |",
        "|---|---|",
        *(f"| {r['clip']} | {Path(r['file']).name} |" for r in renamed),
        "",
    ]


def omissions(labels: dict[str, dict[str, str]], clips: list[str]) -> list[tuple[str, str]]:
    """``(part, why)`` of every part of the paper's workflow a video corpus leaves out, by
    which labels the CSV gives for every clip (:class:`LabelParts`)."""
    parts = label_parts(labels, clips)
    no_emotion = "no emotion label for every clip (corpus.labels)"
    no_text = "no transcript for every clip (corpus.labels)"
    gaps = [(no_emotion, parts.emotions), (no_text, parts.transcripts)]
    missing = " and ".join(why for why, given in gaps if not given)
    out = []
    if not parts.comparative:
        out += [
            (
                "comparative method (phoneme-based networks)",
                f"its input is the phones and the emotion: {missing}",
            ),
            (
                "phones-only and realistic baselines",
                f"they are the comparative method's, on its phones: {missing}",
            ),
            (
                "Table 1 and its per-emotion breakdown",
                f"it compares the proposed method with the comparative one: {missing}",
            ),
            (
                "voice profiles (per emotion)",
                f"they need emotions and phone labels: {missing}",
            ),
            (
                "emotion stand-ins (objective measures, questionnaire)",
                f"they compare the proposed and the comparative method: {missing}",
            ),
        ]
    if not parts.transcripts:
        out.append(("forced alignment", f"it needs transcripts: {no_text}"))
    out += [
        (
            "oracle budget, driver account, AAM ceiling row",
            "they need the true face and drivers, which only the simulated speaker has",
        ),
        (
            "hand landmarks",
            "a video folder has none: landmarks.source is automatic (annotate_landmarks)",
        ),
    ]
    return out


def count_faces_annotate(paths: list[str], times: list[list[float]]) -> list[list[int]]:
    """Faces found at ``times`` (seconds) of each video, by the face mesh of the optional
    environment (``.venv-annotate``; one :class:`InputError` naming its installer if missing)."""
    import json

    from talkinghead.annotate import env

    python, environ = env.interpreter_and_environment()
    request = json.dumps({"paths": paths, "times": times})
    done = subprocess.run(
        [str(python), "-m", "talkinghead.videos"],
        input=request,
        capture_output=True,
        text=True,
        env=environ,
        check=False,
    )
    if done.returncode != 0:
        tail = (done.stderr.strip().splitlines() or [""])[-1]
        raise RuntimeError(f"the face count failed (exit {done.returncode}): {tail}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def _count_faces_main() -> None:
    """In the optional environment: read ``{"paths", "times"}`` as JSON on stdin, print the
    face counts per path and time as JSON."""
    import json

    import cv2

    from talkinghead.annotate.mesh import detect_meshes, open_detector

    request = json.loads(sys.stdin.read())
    detector = open_detector()
    result = []
    for path, times in zip(request["paths"], request["times"], strict=True):
        capture = cv2.VideoCapture(path)
        counts = []
        for t in times:
            capture.set(cv2.CAP_PROP_POS_MSEC, 1000.0 * t)
            ok, frame = capture.read()
            counts.append(len(detect_meshes(detector, frame[:, :, ::-1].copy())) if ok else 0)
        capture.release()
        result.append(counts)
    print(json.dumps(result))


if __name__ == "__main__":
    _count_faces_main()
