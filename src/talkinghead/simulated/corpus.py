"""The embedded default corpus: a SAVEE-shaped expressive synthetic speaker.

:func:`plan_corpus` lays out the clips (text, emotion, stressed words, prosody)
without synthesising anything; :func:`generate_clip` writes every file of one clip
(video, wav, phone labels, ground truth, annotations) and can run for each clip
as a separate job; :func:`write_transcripts` writes ``transcripts.tsv`` from the
plan alone. Everything is deterministic for a seed: each clip's random streams
come from ``(seed, speaker, clip id)``.
"""

from __future__ import annotations

import os
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from talkinghead.audio import write_wav
from talkinghead.errors import InputError
from talkinghead.frames import frame_times
from talkinghead.io import replace_folder, write_npz, write_text_atomic
from talkinghead.landmarks import write_pts
from talkinghead.simulated import face as face_mod
from talkinghead.simulated.affect import (
    affect_track,
)
from talkinghead.simulated.plan import (
    ClipPlan,
)
from talkinghead.simulated.render import FaceRenderer, build_canvas, face_layout
from talkinghead.simulated.sound import clip_audio, diphone_speech, spoken_stress
from talkinghead.simulated.speech import (
    check_tts,
)
from talkinghead.simulated.truth import (
    clip_face,
    face_truth,
)
from talkinghead.video import write_video

AUDIO_WINDOW_S = 1 / 30  # the 33.3 ms audio frame of the project's time convention


def write_transcripts(root: str | os.PathLike, plan: list[ClipPlan]) -> Path:
    """Write ``<root>/transcripts.tsv`` (columns clip, text; header line), atomically."""
    if not plan:
        raise InputError("write_transcripts: the plan holds no clips")
    lines = ["clip\ttext"] + [f"{p.clip_id}\t{p.text}" for p in plan]
    return write_text_atomic(Path(root) / "transcripts.tsv", "\n".join(lines) + "\n")


# --------------------------------------------------------------------------- writing helpers


def write_htk_lab(path: Path, names: tuple[str, ...], starts: np.ndarray, ends: np.ndarray) -> None:
    """HTK label file: ``start end phone`` per line, times in 100 ns units, atomically."""
    b = np.round(np.concatenate([starts[:1], ends]) * 1e7).astype(np.int64)
    lines = [f"{b[k]} {b[k + 1]} {n}" for k, n in enumerate(names)]
    write_text_atomic(path, "\n".join(lines) + "\n")


# --------------------------------------------------------------------------- measurement


def rms_db(signal: np.ndarray, sr: int, times: np.ndarray, window_s: float = AUDIO_WINDOW_S):
    """Loudness (dB re full scale) of ``window_s`` windows centred on ``times`` (s), (F,).

    The signal is zero-padded at its edges, as the project's audio frames are.
    """
    x = np.asarray(signal, dtype=np.float64)
    half = int(round(window_s * sr / 2))
    energy = np.concatenate([[0.0], np.cumsum(x * x)])
    centre = np.round(np.asarray(times) * sr).astype(np.int64)
    lo = np.clip(centre - half, 0, x.size)
    hi = np.clip(centre + half, 0, x.size)
    mean = (energy[hi] - energy[lo]) / (2 * half)
    return 10 * np.log10(mean + 1e-12)


def measure_f0(signal: np.ndarray, sr: int, times: np.ndarray) -> np.ndarray:
    """F0 (Hz, 0 when unvoiced) at ``times`` from SWIPE' on a 16 kHz copy, (F,): the project's
    one F0 path (:func:`talkinghead.pitch.f0_track`, 60-400 Hz, 5 ms hop) on the 16-bit-scaled
    signal, sampled at the nearest track frame."""
    from talkinghead.audio import INT16_SCALE
    from talkinghead.pitch import f0_at, f0_track

    track, period = f0_track(signal, sr, f0_min=60.0, f0_max=400.0, scale=INT16_SCALE)
    return f0_at(track, period, times, nearest=True)


# --------------------------------------------------------------------------- one clip


def _check_generate_args(fps, size, sr, annotate_frames, annotator_noise_px, face_height):
    if not (isinstance(fps, int | float) and 1 <= fps <= 240):
        raise InputError(f"fps={fps!r}: must be a frame rate from 1 to 240")
    if (
        not isinstance(size, tuple | list)
        or len(size) != 2
        or not all(isinstance(v, int | np.integer) for v in size)
    ):
        raise InputError(f"size={size!r}: must be (width, height) in whole pixels")
    width, height = size
    if height < 64 or width < 64:
        raise InputError(f"size={tuple(size)}: too small (at least 64x64 pixels)")
    if width < 0.8 * height or width > 4 * height:
        raise InputError(f"size={tuple(size)}: width must lie between 0.8 and 4 times the height")
    if width % 2 or height % 2:
        raise InputError(f"size={tuple(size)}: width and height must be even")
    if not (isinstance(sr, int | np.integer) and 8000 <= sr <= 192000):
        raise InputError(f"sr={sr!r}: must be a sample rate from 8000 to 192000 Hz")
    if not (isinstance(annotate_frames, int | np.integer) and annotate_frames >= 0):
        raise InputError(f"annotate_frames={annotate_frames!r}: must be a whole number >= 0")
    if not (annotator_noise_px >= 0 and np.isfinite(annotator_noise_px)):
        raise InputError(f"annotator_noise_px={annotator_noise_px!r}: must be >= 0")
    if not 0.2 <= face_height <= 0.7:
        raise InputError(f"face_height={face_height!r}: must lie between 0.2 and 0.7")


def clip_paths(root: str | os.PathLike, plan: ClipPlan) -> dict[str, Path]:
    """Where :func:`generate_clip` writes the clip's files (keys video, audio, labels,
    ground_truth, landmarks)."""
    root = Path(root)
    spk = plan.speaker
    return {
        "video": root / "AudioVisualClip" / spk / f"{plan.clip_id}.avi",
        "audio": root / "AudioData" / spk / f"{plan.audio_stem}.wav",
        "labels": root / "PhoneLabels" / spk / f"{plan.audio_stem}.lab",
        "ground_truth": root / "GroundTruth" / spk / f"{plan.clip_id}.npz",
        "landmarks": root / "Landmarks" / spk / plan.clip_id,
    }


def generate_clip(
    root: str | os.PathLike,
    plan: ClipPlan,
    *,
    fps: float = 60.0,
    size: tuple[int, int] = (320, 256),
    sr: int = 44100,
    annotate_frames: int = 50,
    annotator_noise_px: float = 1.0,
    is_training: bool | None = None,
    mouth_lead_s: float = 0.04,
    face_height: float = 0.5,
    head_motion: float = 1.0,
    blink_rate_hz: float = 0.3,
) -> dict:
    """Synthesise one clip and write all its files under the SAVEE-layout ``root``.

    Writes the 60 fps MJPEG+PCM ``.avi``, the mono wav at ``sr``, the HTK phone labels,
    ``GroundTruth/<spk>/<clip>.npz`` (true landmarks for every frame and what drove
    them) and, for training clips (``is_training``; default: the plan's split), noisy
    ``.pts`` annotations of ``annotate_frames`` random frames. ``size`` is (width,
    height). Returns a summary dict (clip, n_frames, duration_s, n_annotated, seconds).
    """
    started = time.perf_counter()
    _check_generate_args(fps, size, sr, annotate_frames, annotator_noise_px, face_height)
    width, height = int(size[0]), int(size[1])
    fps, sr = float(fps), int(sr)
    options = {"mouth_lead_s": mouth_lead_s, "blink_rate_hz": blink_rate_hz,
               "head_motion": head_motion, "face_height": face_height}  # fmt: skip
    speech, canvas, neutral, basis, motion = _speech_and_face(plan, fps, (width, height), sr,
                                                              options)  # fmt: skip
    n_frames = speech.n_frames
    landmarks = motion.landmarks
    renderer = FaceRenderer(canvas, neutral)
    depth = face_mod.POINT_DEPTH * basis.u
    pivot = face_mod.head_pivot(basis)
    anchor_depth = face_mod.anchor_depths(neutral, renderer.anchors, depth)
    anchors = face_mod.project_head(renderer.anchors, anchor_depth, motion.head, pivot)

    def frames():
        for i in range(n_frames):
            yield renderer.render(landmarks[i], anchors[i])

    paths = clip_paths(root, plan)
    _write_speech(paths, speech, sr)
    training = plan.split == "train" if is_training is None else bool(is_training)
    n_annot = min(annotate_frames, n_frames) if training else 0
    annot_rng = np.random.default_rng([plan.seed, 2])
    chosen = np.sort(annot_rng.choice(n_frames, size=n_annot, replace=False)) if n_annot else []
    noisy = landmarks[chosen] + annot_rng.normal(0.0, annotator_noise_px, (n_annot, 68, 2))
    noisy[..., 0] = np.clip(noisy[..., 0], 0, width - 1)
    noisy[..., 1] = np.clip(noisy[..., 1], 0, height - 1)

    def write_annotations(folder: Path) -> None:
        for frame, pts in zip(chosen, noisy, strict=True):
            write_pts(folder / f"{int(frame):05d}.pts", pts)

    if n_annot:
        replace_folder(paths["landmarks"], write_annotations)
    elif paths["landmarks"].exists():
        shutil.rmtree(paths["landmarks"])
    write_npz(
        paths["ground_truth"],
        _truth_record(plan, speech, motion, neutral, (depth, pivot), chosen, sr),
    )
    write_video(paths["video"], frames(), fps, audio=(speech.audio, sr))
    return _summary(plan, n_frames, fps, n_annot, started)


def _summary(plan: ClipPlan, n_frames: int, fps: float, n_annotated: int, started: float) -> dict:
    return {
        "clip": plan.clip_id,
        "emotion": plan.emotion,
        "n_frames": n_frames,
        "duration_s": n_frames / fps,
        "n_annotated": n_annotated,
        "seconds": time.perf_counter() - started,
    }


@dataclass(frozen=True)
class ClipSpeech:
    """A clip's synthesised speech and what the face hears of it (:func:`clip_speech`):
    ``audio`` ``(samples,)`` at the corpus rate, the phone ``timing``, ``voice`` (the ground
    truth's voice fields, :data:`talkinghead.simulated.truth.VOICE_FIELDS`, as stored),
    ``word_times`` ``(words, 2)`` s, ``stressed`` (the spoken stressed words' indices),
    ``n_frames`` video frames at ``times`` ``(n_frames,)`` s."""

    audio: np.ndarray
    timing: object
    voice: dict
    word_times: np.ndarray
    stressed: list
    n_frames: int
    times: np.ndarray


def clip_speech(plan: ClipPlan, fps: float, sr: int, mouth_lead_s: float = 0.04) -> ClipSpeech:
    """Synthesise a clip's speech (Festival front end, prosodic timing, the shared affect, F0,
    resynthesis, loudness) and measure what its face hears at the frame times: the first half
    of :func:`generate_clip`, from the clip's own speech stream (the same numbers)."""
    rng = np.random.default_rng([plan.seed, 1])
    wave16, timing, shared_drift = diphone_speech(plan, fps, rng)
    n_spoken = int(timing.word.max()) + 1 if (timing.word >= 0).any() else 0
    word_times = np.array(
        [[timing.starts[timing.word == w][0], timing.ends[timing.word == w][-1]]
         for w in range(n_spoken)]
    ).reshape(-1, 2)  # fmt: skip
    audio = clip_audio(wave16, timing, plan, rng, fps, sr)
    n_frames = int(round(timing.ends[-1] * fps))
    stressed = spoken_stress(plan, timing)

    # What the face hears, at the frame times (centres of frames, the project's convention),
    # rounded as stored so that the face rebuilds exactly from the ground truth.
    times = frame_times(n_frames, fps)
    as_stored = {
        "loudness_db": rms_db(audio, sr, times),
        "loudness_lead_db": rms_db(audio, sr, times + mouth_lead_s),
        "f0_hz": measure_f0(audio, sr, times),
        "affect_shared": affect_track(times, plan.affect, shared_drift, timing.stressed_vowel),
    }
    voice = {k: v.astype(np.float32) for k, v in as_stored.items()}
    voice |= {
        "phone_names": np.array(timing.names, dtype=str),
        "phone_starts": timing.starts,
        "phone_ends": timing.ends,
        "speech_span": np.array(timing.speech_span),
        "stressed_vowel_times": timing.stressed_vowel,
        "fps": np.array(fps),
    }
    return ClipSpeech(audio, timing, voice, word_times, stressed, n_frames, times)


def _speech_and_face(plan: ClipPlan, fps: float, size: tuple[int, int], sr: int, options: dict):
    """``(speech, canvas, neutral, basis, motion)`` of a clip: :func:`clip_speech`, the
    photograph laid out in the frame, and the face motion (:func:`clip_face`; ``options``: the
    mouth lead, blink rate, head motion and face height), refused when a landmark leaves the
    frame."""
    check_tts()
    width, height = size
    speech = clip_speech(plan, fps, sr, options["mouth_lead_s"])

    # Face: landmarks for every frame (then, in generate_clip, the rendered video).
    photo, photo_points = face_mod.takeo()
    layout = face_layout(photo_points, (width, height), face_height=options["face_height"])
    canvas, neutral = build_canvas(photo, photo_points, layout)
    basis = face_mod.face_basis(neutral)
    motion = clip_face(plan, basis, speech.voice, **{k: v for k, v in options.items()
                                                     if k != "face_height"})  # fmt: skip
    landmarks = motion.landmarks
    inside = (landmarks[..., 0] >= 0) & (landmarks[..., 0] <= width - 1)
    inside &= (landmarks[..., 1] >= 0) & (landmarks[..., 1] <= height - 1)
    if not inside.all():
        raise InputError(
            f"{plan.clip_id}: landmarks leave the {width}x{height} frame (lower face_height "
            f"or head_motion)"
        )
    return speech, canvas, neutral, basis, motion


def _write_speech(paths: dict[str, Path], speech: ClipSpeech, sr: int) -> None:
    write_wav(paths["audio"], speech.audio, sr)
    timing = speech.timing
    write_htk_lab(paths["labels"], timing.names, timing.starts, timing.ends)


def _truth_record(plan, speech: ClipSpeech, motion, neutral, depth_pivot, chosen, sr) -> dict:
    """The fields of ``GroundTruth/<spk>/<clip>.npz``, in the order they are written."""
    depth, pivot = depth_pivot
    n_written = len(plan.words)
    timing, stressed = speech.timing, speech.stressed
    return (
        speech.voice
        | face_truth(motion, plan.couplings)
        | {
            "times": speech.times.astype(np.float32),
            "neutral_shape": neutral,
            "point_depth": depth,
            "head_pivot": pivot,
            "affect_level": np.array(plan.affect),
            "face_affect_level": np.array(plan.face_affect),
            "stressed_word_times": timing.stressed.astype(np.float32),
            "stressed_word_index": np.array(stressed, dtype=np.int32),
            "word_times": speech.word_times.astype(np.float32),
            "stressed_words": np.array(
                [plan.words[i] if i < n_written else "" for i in stressed], dtype=str
            ),
            "annotated_frames": np.asarray(chosen, dtype=np.int32),
            "emotion": np.array(plan.emotion),
            "text": np.array(plan.text),
            "sr": np.array(sr),
        }
    )


def generate_clip_truth(
    root: str | os.PathLike,
    plan: ClipPlan,
    *,
    fps: float = 60.0,
    size: tuple[int, int] = (320, 256),
    sr: int = 44100,
    mouth_lead_s: float = 0.04,
    face_height: float = 0.5,
    head_motion: float = 1.0,
    blink_rate_hz: float = 0.3,
) -> dict:
    """The files of one clip that need no rendering: the wav, the HTK phone labels and the
    ground truth, the same bytes as :func:`generate_clip` writes for the same plan and
    options (no video, no annotations: ``annotated_frames`` is empty). For corpora that are
    coded from the true landmarks (the learning curve, issue 27). Returns :func:`generate_clip`'s
    summary (``n_annotated`` 0)."""
    started = time.perf_counter()
    _check_generate_args(fps, size, sr, 0, 0.0, face_height)
    fps, sr = float(fps), int(sr)
    options = {"mouth_lead_s": mouth_lead_s, "blink_rate_hz": blink_rate_hz,
               "head_motion": head_motion, "face_height": face_height}  # fmt: skip
    speech, _, neutral, basis, motion = _speech_and_face(plan, fps, (int(size[0]), int(size[1])),
                                                         sr, options)  # fmt: skip
    depth = face_mod.POINT_DEPTH * basis.u
    pivot = face_mod.head_pivot(basis)
    paths = clip_paths(root, plan)
    _write_speech(paths, speech, sr)
    record = _truth_record(plan, speech, motion, neutral, (depth, pivot), [], sr)
    write_npz(paths["ground_truth"], record)
    return _summary(plan, speech.n_frames, fps, 0, started)


def generate_corpus(
    root: str | os.PathLike, plan: list[ClipPlan], *, jobs: int = 1, **options
) -> list[dict]:
    """Generate every clip of ``plan`` (in ``jobs`` processes) and ``transcripts.tsv``."""
    if not plan:
        raise InputError("generate_corpus: the plan holds no clips")
    if jobs <= 1:
        summaries = [generate_clip(root, p, **options) for p in plan]
    else:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=int(jobs)) as pool:
            futures = [pool.submit(generate_clip, root, p, **options) for p in plan]
            summaries = [f.result() for f in futures]
    write_transcripts(root, plan)
    return summaries
