"""The embedded default corpus: a SAVEE-shaped expressive synthetic speaker.

:func:`plan_corpus` lays out the clips (text, emotion, stressed words, prosody)
without synthesising anything; :func:`generate_clip` writes every file of one clip
(video, wav, phone labels, ground truth, annotations) and can run for each clip
as a separate job; :func:`write_transcripts` writes ``transcripts.tsv`` from the
plan alone. Everything is deterministic for a seed: each clip's random streams
come from ``(seed, speaker, clip id)``.
"""

from __future__ import annotations

import hashlib
import math
import os
import re
import shutil
import tempfile
import time
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from talkinghead.audio import resample, write_wav
from talkinghead.errors import InputError
from talkinghead.frames import frame_times
from talkinghead.io import write_text_atomic
from talkinghead.landmarks import write_pts
from talkinghead.savee import EMOTION_CODES, EMOTIONS, split_clips
from talkinghead.simulated import face as face_mod
from talkinghead.simulated.affect import (
    AFFECT_STEP_S,
    Couplings,
    affect_track,
    draw_drift,
    pseudo_accents,
)
from talkinghead.simulated.prosody import (
    AFFECT_VOICE,
    Prosody,
    design_f0,
    draw_prosody,
    gain_envelope_db,
    retime,
    shape_voice,
)
from talkinghead.simulated.render import FaceRenderer, build_canvas, face_layout
from talkinghead.simulated.speech import (
    FESTIVAL_SR,
    check_tts,
    festival_phones,
    festival_resynth,
)
from talkinghead.video import write_video

DEFAULT_SPEAKER = "SYN"
LEAD_SILENCE_S = 0.35
TRAIL_SILENCE_S = 0.515
AUDIO_WINDOW_S = 1 / 30  # the 33.3 ms audio frame of the project's time convention
NOISE_FLOOR_DB = -66.0
LOUDNESS_REF_DB = -33.0  # loudness (dBFS) at which the mouth opens by its viseme targets
_CODE_OF = {name: code for code, name in EMOTIONS.items()}
_FUNCTION_WORDS = frozenset(
    "a an the and or but if so of to in on at by for with from into onto over under is "
    "are was were be been am i you he she it we they me my your his her its our their "
    "this that these those there here as than then do does did have has had not no "
    "yes who what when how all some any each every too very can will would should".split()
)


@dataclass(frozen=True)
class ClipPlan:
    """Everything needed to generate one clip, decided before any synthesis.

    clip_id: SAVEE video name (``a1``); emotion_code: ``a`` ... ``su``; number:
    1-based; text: the sentence; group: ``common``, ``specific:<code>`` or
    ``generic``; stressed_words: indices into :attr:`words`; prosody: the clip's
    prosody; affect: the utterance's affect level shared by voice and face (standard
    normal within the emotion, :mod:`talkinghead.simulated.affect`); face_affect: the
    level of the face's independent affect (never heard); couplings: how the face
    follows the voice; seed: the clip's own seed; split: ``train``, ``val`` or ``test``.
    """

    speaker: str
    clip_id: str
    emotion_code: str
    number: int
    text: str
    group: str
    stressed_words: tuple[int, ...]
    prosody: Prosody
    affect: float
    face_affect: float
    couplings: Couplings
    seed: int
    split: str

    @property
    def emotion(self) -> str:
        """Emotion name, e.g. ``anger``."""
        return EMOTIONS[self.emotion_code]

    @property
    def audio_stem(self) -> str:
        """Audio and label file name without extension, e.g. ``a01``."""
        return f"{self.emotion_code}{self.number:02d}"

    @property
    def words(self) -> tuple[str, ...]:
        return tuple(split_words(self.text))

    def to_dict(self) -> dict:
        """A JSON-friendly dict (for manifests and logs)."""
        out = asdict(self)
        out["emotion"] = self.emotion
        out["stressed_words"] = list(self.stressed_words)
        out["stressed_text"] = [self.words[i] for i in self.stressed_words]
        return out


def split_words(text: str) -> list[str]:
    """Written words of a sentence (letters and apostrophes), as Festival counts them."""
    return re.findall(r"[A-Za-z']+", text)


def clip_seed(seed: int, speaker: str, clip_id: str) -> int:
    """A clip's own seed from the corpus seed, speaker and clip id (stable across runs)."""
    digest = hashlib.sha256(f"{int(seed)}:{speaker}:{clip_id}".encode()).digest()
    return int.from_bytes(digest[:8], "little") & ((1 << 63) - 1)


def load_sentences() -> dict[str, list[str]]:
    """The packaged sentence list: ``{"common": [...], "specific:a": [...], "generic": [...]}``."""
    text = resources.files("talkinghead.simulated").joinpath("sentences.txt").read_text()
    groups: dict[str, list[str]] = {}
    for line in text.splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        group, sentence = line.split("\t", 1)
        groups.setdefault(group.strip(), []).append(sentence.strip())
    return groups


def _emotion_code(emotion: str) -> str:
    if emotion in EMOTIONS:
        return emotion
    if emotion in _CODE_OF:
        return _CODE_OF[emotion]
    names = ", ".join(EMOTIONS.values())
    raise InputError(f"emotion {emotion!r}: unknown (use one of {names} or their SAVEE codes)")


def _choose_stress(words: list[str], rng: np.random.Generator) -> tuple[int, ...]:
    content = [i for i, w in enumerate(words) if w.lower() not in _FUNCTION_WORDS and len(w) > 2]
    pool = content or list(range(len(words)))
    k = min(len(pool), 1 + int(rng.random() < 0.5))
    return tuple(sorted(int(i) for i in rng.choice(pool, size=k, replace=False)))


def _check_silences(lead_silence_s: float, trail_silence_s: float) -> None:
    for name, value in (("lead_silence_s", lead_silence_s), ("trail_silence_s", trail_silence_s)):
        if not (0.05 <= value <= 5.0):
            raise InputError(f"{name}={value}: must lie between 0.05 and 5 seconds")


def _make_plan(
    speaker: str, code: str, number: int, text: str, group: str, seed: int, split: str,
    lead_silence_s: float, trail_silence_s: float, stressed_words: tuple[int, ...] | None,
    couplings: Couplings | None = None, affect: float | None = None,
) -> ClipPlan:  # fmt: skip
    clip_id = f"{code}{number}"
    own_seed = clip_seed(seed, speaker, clip_id)
    rng = np.random.default_rng([own_seed, 0])
    words = split_words(text)
    if not words:
        raise InputError(f"text {text!r}: no words to speak")
    stress = _choose_stress(words, rng) if stressed_words is None else tuple(stressed_words)
    if any(not 0 <= i < len(words) for i in stress):
        raise InputError(f"stressed_words={stress}: indices must lie in 0..{len(words) - 1}")
    affect_rng = np.random.default_rng([own_seed, 5])
    drawn, face_affect = (float(v) for v in affect_rng.standard_normal(2))
    affect = drawn if affect is None else float(affect)
    prosody = draw_prosody(EMOTIONS[code], rng, lead_silence_s, trail_silence_s, affect)
    return ClipPlan(speaker, clip_id, code, number, text, group, stress, prosody, affect,
                    face_affect, couplings or Couplings(), own_seed, split)  # fmt: skip


def plan_corpus(
    speaker: str = DEFAULT_SPEAKER,
    n_per_emotion: int = 15,
    n_neutral: int = 30,
    seed: int = 0,
    *,
    split_seed: int = 0,
    n_val: int = 6,
    n_test: int = 6,
    lead_silence_s: float = LEAD_SILENCE_S,
    trail_silence_s: float = TRAIL_SILENCE_S,
    sentences: str = "full",
    couplings: Couplings | None = None,
) -> list[ClipPlan]:
    """Lay out a SAVEE-shaped corpus: ``n_per_emotion`` clips of each of six emotions and
    ``n_neutral`` neutral ones (SAVEE: 15 and 30, 120 in all). Cheap: no synthesis.

    Sentences as in SAVEE's design: clips 1-3 of every emotion share the common
    sentences, clips 4-5 are the emotion's own sentences (which neutral repeats
    after its common ones), the rest generic sentences dealt out in turn. The text
    of each clip does not depend on ``seed``; stress and prosody do. The split
    comes from :func:`talkinghead.savee.split_clips` (``split_seed``, ``n_val``,
    ``n_test``). ``sentences="short"`` uses the packaged sentences of about a second
    (the first two shared by all emotions) for tiny test corpora. ``couplings``: how
    the face follows the voice (default :class:`Couplings`: rho 0.7); every other draw
    of the plan is the same at any couplings.
    """
    if not isinstance(speaker, str) or not re.fullmatch(r"[A-Za-z0-9_]+", speaker):
        raise InputError(f"speaker={speaker!r}: use letters, digits and underscores")
    for name, value in (("n_per_emotion", n_per_emotion), ("n_neutral", n_neutral)):
        if not isinstance(value, int | np.integer) or value < 0 or value > 99:
            raise InputError(f"{name}={value!r}: must be a whole number from 0 to 99")
    if n_per_emotion + n_neutral == 0:
        raise InputError("plan_corpus: n_per_emotion and n_neutral are both 0 (no clips)")
    _check_silences(lead_silence_s, trail_silence_s)
    if sentences not in ("full", "short"):
        raise InputError(f"sentences={sentences!r}: use 'full' (SAVEE-like) or 'short'")
    groups = load_sentences()
    emotional = [c for c in EMOTION_CODES if c != "n"]
    if sentences == "short":
        common, generic = groups["short"][:2], groups["short"][2:]
        specific: dict[str, list[str]] = {c: [] for c in emotional}
    else:
        common, generic = groups["common"], groups["generic"]
        specific = {c: groups[f"specific:{c}"] for c in emotional}
    specific_all = [(s, f"specific:{c}") for c in emotional for s in specific[c]]
    texts: dict[str, list[tuple[str, str]]] = {}
    cursor = 0
    for code in EMOTION_CODES:
        count = n_neutral if code == "n" else n_per_emotion
        own = [(s, "common") for s in common]
        own += specific_all if code == "n" else [(s, f"specific:{code}") for s in specific[code]]
        chosen = own[:count]
        while len(chosen) < count:
            chosen.append((generic[cursor % len(generic)], "generic"))
            cursor += 1
        texts[code] = chosen
    clip_ids = [f"{code}{k + 1}" for code in EMOTION_CODES for k in range(len(texts[code]))]
    splits = split_clips(clip_ids, split_seed, n_val, n_test)
    plan = []
    for code in EMOTION_CODES:
        for k, (text, group) in enumerate(texts[code]):
            clip_id = f"{code}{k + 1}"
            plan.append(_make_plan(speaker, code, k + 1, text, group, seed, splits[clip_id],
                                   lead_silence_s, trail_silence_s, None,
                                   couplings))  # fmt: skip
    return plan


def plan_clip(
    text: str,
    emotion: str = "neutral",
    *,
    number: int = 1,
    speaker: str = DEFAULT_SPEAKER,
    seed: int = 0,
    stressed_words: tuple[int, ...] | None = None,
    split: str = "train",
    lead_silence_s: float = LEAD_SILENCE_S,
    trail_silence_s: float = TRAIL_SILENCE_S,
    couplings: Couplings | None = None,
    affect: float | None = None,
) -> ClipPlan:
    """Plan one clip of any text (e.g. short test clips); ``stressed_words=()`` stresses none;
    ``affect`` sets the shared affect level (default: drawn, standard normal)."""
    code = _emotion_code(emotion)
    if split not in ("train", "val", "test"):
        raise InputError(f"split={split!r}: must be train, val or test")
    if not isinstance(number, int | np.integer) or not 1 <= number <= 99:
        raise InputError(f"number={number!r}: must be a whole number from 1 to 99")
    _check_silences(lead_silence_s, trail_silence_s)
    return _make_plan(speaker, code, int(number), text, "custom", seed, split, lead_silence_s,
                      trail_silence_s, stressed_words, couplings, affect)  # fmt: skip


def write_transcripts(root: str | os.PathLike, plan: list[ClipPlan]) -> Path:
    """Write ``<root>/transcripts.tsv`` (columns clip, text; header line), atomically."""
    if not plan:
        raise InputError("write_transcripts: the plan holds no clips")
    lines = ["clip\ttext"] + [f"{p.clip_id}\t{p.text}" for p in plan]
    return write_text_atomic(Path(root) / "transcripts.tsv", "\n".join(lines) + "\n")


# --------------------------------------------------------------------------- writing helpers


def write_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """An ``.npz`` with fixed zip time stamps (same bytes on a rerun), written atomically."""
    from talkinghead.io import write_npz as _write_npz

    _write_npz(path, arrays)


def write_htk_lab(path: Path, names: tuple[str, ...], starts: np.ndarray, ends: np.ndarray) -> None:
    """HTK label file: ``start end phone`` per line, times in 100 ns units, atomically."""
    b = np.round(np.concatenate([starts[:1], ends]) * 1e7).astype(np.int64)
    lines = [f"{b[k]} {b[k + 1]} {n}" for k, n in enumerate(names)]
    write_text_atomic(path, "\n".join(lines) + "\n")


def _replace_dir(final: Path, build) -> None:
    """Fill a fresh temporary folder with ``build(folder)``, then swap it in for ``final``."""
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.", dir=final.parent))
    try:
        build(tmp)
        if final.exists():
            trash = Path(tempfile.mkdtemp(prefix=f".{final.name}.old.", dir=final.parent))
            os.replace(final, trash / "old")
            os.replace(tmp, final)
            shutil.rmtree(trash, ignore_errors=True)
        else:
            os.replace(tmp, final)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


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


def clip_face(
    plan: ClipPlan,
    basis: face_mod.FaceBasis,
    voice: dict,
    couplings: Couplings | None = None,
    *,
    mouth_lead_s: float = 0.04,
    blink_rate_hz: float = 0.3,
    head_motion: float = 1.0,
) -> face_mod.FaceMotion:
    """The clip's face from what its voice gave: ``voice`` holds (as the ground truth stores
    them) ``loudness_db``, ``loudness_lead_db``, ``f0_hz``, ``affect_shared`` (F,),
    ``phone_names``/``phone_starts``/``phone_ends``, ``speech_span``,
    ``stressed_vowel_times`` and ``fps``. Its random draws come from the clip's own face
    stream alone, so the same clip's face at other ``couplings`` (default: the plan's)
    rebuilds from the stored ground truth without synthesising the voice again.
    """
    couplings = plan.couplings if couplings is None else couplings
    rng = np.random.default_rng([plan.seed, 3])
    f64 = {k: np.asarray(voice[k], dtype=np.float64) for k in
           ("loudness_db", "loudness_lead_db", "f0_hz", "affect_shared")}  # fmt: skip
    times = frame_times(f64["f0_hz"].size, float(voice["fps"]))
    speech = tuple(float(v) for v in voice["speech_span"])
    accents = np.asarray(voice["stressed_vowel_times"], dtype=float)
    drift = draw_drift(rng, float(times[-1]) + 0.5)
    independent = affect_track(times, plan.face_affect, drift,
                               pseudo_accents(rng, accents.size, speech))  # fmt: skip
    names = tuple(str(n) for n in voice["phone_names"])
    return face_mod.face_motion(
        basis,
        emotion=plan.emotion,
        times=times,
        phones=(names, np.asarray(voice["phone_starts"]), np.asarray(voice["phone_ends"])),
        speech=speech,
        loudness_db_lead=f64["loudness_lead_db"],
        loudness_db=f64["loudness_db"],
        f0_hz=f64["f0_hz"],
        stressed_centres=accents,
        affect_shared=f64["affect_shared"],
        affect_independent=independent,
        couplings=couplings,
        articulation=plan.prosody.articulation,
        rng=rng,
        mouth_lead_s=mouth_lead_s,
        loudness_ref_db=LOUDNESS_REF_DB,
        blink_rate_hz=blink_rate_hz,
        head_motion=head_motion,
    )


#: Ground-truth fields that hold what the face heard from the voice (:func:`clip_face`).
VOICE_FIELDS = (
    "loudness_db",
    "loudness_lead_db",
    "f0_hz",
    "affect_shared",
    "phone_names",
    "phone_starts",
    "phone_ends",
    "speech_span",
    "stressed_vowel_times",
    "fps",
)


def truth_tracks(truth) -> face_mod.FaceTracks:
    """The face's drivers as ``GroundTruth/<spk>/<clip>.npz`` (``truth``, loaded) stores them."""
    return face_mod.FaceTracks(
        phone_visemes=np.asarray(truth["phone_visemes"], dtype=float),
        articulation=float(truth["articulation"]),
        loudness_gain=np.asarray(truth["loudness_gain"], dtype=float),
        affect=np.asarray(truth["affect"], dtype=float),
        envelope=np.asarray(truth["expression_envelope"], dtype=float),
        brow=np.asarray(truth["brow_raise"], dtype=float),
        blink=np.asarray(truth["blink"], dtype=float),
        head=np.asarray(truth["head_pose"], dtype=float),
    )


def rebuild_landmarks(truth, tracks: face_mod.FaceTracks | None = None, field=None) -> np.ndarray:
    """Landmarks ``(F, 68, 2)`` px from stored drivers (``tracks``: default the stored ones;
    ``field``: the expression at full intensity, default the clip's emotion's)."""
    basis = face_mod.face_basis(np.asarray(truth["neutral_shape"], dtype=float))
    if field is None:
        field = face_mod.expression_field(basis, str(truth["emotion"]))
    tracks = truth_tracks(truth) if tracks is None else tracks
    return face_mod.compose(basis, field, tracks, np.asarray(truth["point_depth"]))[0]


def face_at_couplings(truth, plan: ClipPlan, couplings: Couplings) -> face_mod.FaceMotion:
    """The clip's face at other ``couplings`` (e.g. another rho), from its stored voice
    (with :func:`generate_clip`'s default mouth lead, blink rate and head motion, which the
    workflow keeps)."""
    basis = face_mod.face_basis(np.asarray(truth["neutral_shape"], dtype=float))
    return clip_face(plan, basis, {k: truth[k] for k in VOICE_FIELDS}, couplings)


def face_truth(motion: face_mod.FaceMotion, couplings: Couplings) -> dict[str, np.ndarray]:
    """The ground-truth fields of a clip's face: landmarks and every driver behind them."""
    tracks = motion.tracks
    return {
        "landmarks": motion.landmarks.astype(np.float32),
        "visemes": motion.visemes.astype(np.float32),
        "expression_intensity": motion.expression.astype(np.float32),
        "blink": tracks.blink,
        "brow_raise": tracks.brow,
        "head_pose": tracks.head,
        "phone_visemes": tracks.phone_visemes,
        "articulation": np.array(tracks.articulation),
        "loudness_gain": tracks.loudness_gain,
        "affect": tracks.affect,
        "affect_voice": motion.affect_voice,
        "affect_unheard": motion.affect_unheard,
        "expression_envelope": tracks.envelope,
        "brow_voice": motion.brow_voice,
        "head_label": motion.head_label,
        "head_voice": motion.head_voice,
        "coupling": np.array(couplings.affect),
        "head_prosody": np.array(couplings.head_prosody),
        "prosodic_events": np.array(couplings.prosodic_events),
        "loudness_jaw": np.array(couplings.loudness_jaw),
        "blinks_in_pauses": np.array(couplings.blinks_in_pauses),
    }


def truth_at_couplings(truth, plan: ClipPlan, couplings: Couplings) -> dict[str, np.ndarray]:
    """The clip's ground truth as the generator would write it at other ``couplings`` (the
    same voice; the face rebuilt by :func:`face_at_couplings`), without rendering."""
    return dict(truth) | face_truth(face_at_couplings(truth, plan, couplings), couplings)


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
    check_tts()
    width, height = int(size[0]), int(size[1])
    fps, sr = float(fps), int(sr)
    pro = plan.prosody
    rng = np.random.default_rng([plan.seed, 1])

    # Speech: Festival front end, prosodic timing, the shared affect, F0, resynthesis, loudness.
    phones, targets = festival_phones(plan.text, pro.duration_stretch)
    n_written = len(plan.words)
    n_spoken = int(phones.word.max()) + 1 if (phones.word >= 0).any() else 0
    stressed = tuple(i for i in plan.stressed_words if i < n_spoken)
    if n_written != n_spoken:  # Festival expanded something: stress by its own word order
        stressed = tuple(min(i, n_spoken - 1) for i in stressed) if n_spoken else ()
    timing, _ = retime(phones, stressed, pro, rng, fps)
    word_times = np.array(
        [[timing.starts[timing.word == w][0], timing.ends[timing.word == w][-1]]
         for w in range(n_spoken)]
    ).reshape(-1, 2)  # fmt: skip
    shared_drift = draw_drift(np.random.default_rng([plan.seed, 4]), float(timing.ends[-1]))
    grid = np.arange(shared_drift.size) * AFFECT_STEP_S
    moving = affect_track(grid, plan.affect, shared_drift, timing.stressed_vowel) - plan.affect
    spread = AFFECT_VOICE[plan.emotion]
    f0_times, f0_hz = design_f0(
        timing, targets, phones.ends, pro, rng, affect_st=(grid, spread.f0_st * moving)
    )
    wave16 = festival_resynth(timing.names, timing.ends, f0_times, f0_hz)
    envelope = gain_envelope_db(
        timing, pro, rng, wave16.size, FESTIVAL_SR, affect_db=(grid, spread.gain_db * moving)
    )
    voice16 = shape_voice(wave16, envelope, pro.tilt)
    n_frames = int(round(timing.ends[-1] * fps))
    # whole frames of audio: rounding down at a rate with a fractional number of samples per
    # frame (16 kHz at 60 fps: 266.7) would leave the last frame a fraction of a sample short
    n_samples = int(math.ceil(n_frames * sr / fps - 1e-9))
    audio = np.zeros(n_samples, np.float32)
    speech = resample(voice16, FESTIVAL_SR, sr)[:n_samples]
    audio[: speech.size] = speech
    audio += (10 ** (NOISE_FLOOR_DB / 20) * rng.standard_normal(n_samples)).astype(np.float32)
    audio = np.clip(audio, -1.0, 1.0)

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

    # Face: landmarks for every frame, then the rendered video.
    photo, photo_points = face_mod.takeo()
    layout = face_layout(photo_points, (width, height), face_height=face_height)
    canvas, neutral = build_canvas(photo, photo_points, layout)
    basis = face_mod.face_basis(neutral)
    options = {"mouth_lead_s": mouth_lead_s, "blink_rate_hz": blink_rate_hz,
               "head_motion": head_motion}  # fmt: skip
    motion = clip_face(plan, basis, voice, **options)
    landmarks = motion.landmarks
    inside = (landmarks[..., 0] >= 0) & (landmarks[..., 0] <= width - 1)
    inside &= (landmarks[..., 1] >= 0) & (landmarks[..., 1] <= height - 1)
    if not inside.all():
        raise InputError(
            f"{plan.clip_id}: landmarks leave the {width}x{height} frame (lower face_height "
            f"or head_motion)"
        )
    renderer = FaceRenderer(canvas, neutral)
    depth = face_mod.POINT_DEPTH * basis.u
    pivot = face_mod.head_pivot(basis)
    anchor_depth = face_mod.anchor_depths(neutral, renderer.anchors, depth)
    anchors = face_mod.project_head(renderer.anchors, anchor_depth, motion.head, pivot)

    def frames():
        for i in range(n_frames):
            yield renderer.render(landmarks[i], anchors[i])

    paths = clip_paths(root, plan)
    write_wav(paths["audio"], audio, sr)
    write_htk_lab(paths["labels"], timing.names, timing.starts, timing.ends)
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
        _replace_dir(paths["landmarks"], write_annotations)
    elif paths["landmarks"].exists():
        shutil.rmtree(paths["landmarks"])
    write_npz(
        paths["ground_truth"],
        voice
        | face_truth(motion, plan.couplings)
        | {
            "times": times.astype(np.float32),
            "neutral_shape": neutral,
            "point_depth": depth,
            "head_pivot": pivot,
            "affect_level": np.array(plan.affect),
            "face_affect_level": np.array(plan.face_affect),
            "stressed_word_times": timing.stressed.astype(np.float32),
            "stressed_word_index": np.array(stressed, dtype=np.int32),
            "word_times": word_times.astype(np.float32),
            "stressed_words": np.array(
                [plan.words[i] if i < n_written else "" for i in stressed], dtype=str
            ),
            "annotated_frames": np.asarray(chosen, dtype=np.int32),
            "emotion": np.array(plan.emotion),
            "text": np.array(plan.text),
            "sr": np.array(sr),
        },
    )
    write_video(paths["video"], frames(), fps, audio=(audio, sr))
    return {
        "clip": plan.clip_id,
        "emotion": plan.emotion,
        "n_frames": n_frames,
        "duration_s": n_frames / fps,
        "n_annotated": n_annot,
        "seconds": time.perf_counter() - started,
    }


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


def plan_from_config(
    synthetic: dict, split: dict, speaker: str = DEFAULT_SPEAKER
) -> list[ClipPlan]:
    """:func:`plan_corpus` from the workflow's ``synthetic`` and ``split`` config sections."""
    return plan_corpus(
        speaker,
        synthetic["n_per_emotion"],
        synthetic["n_neutral"],
        synthetic["seed"],
        split_seed=split["seed"],
        n_val=split["n_val"],
        n_test=split["n_test"],
        sentences=synthetic.get("sentences", "full"),
        couplings=Couplings.from_config(synthetic.get("affect")),
    )
