"""Voice transfer (issue 16): the corpus's sentences and emotional prosody spoken by Festival
voices the networks never heard, and the measures that compare them with the training voice.

Voices (:data:`VOICES`): ``kal`` (the corpus's own, ``festvox-kallpc16k``), ``ked`` (US male
diphone, ``festvox-kdlpc16k``) and ``slt`` (US female HMM voice, ``festvox-us-slt-hts``).

:func:`speak` renders a :class:`talkinghead.simulated.ClipPlan` the way
:func:`talkinghead.simulated.generate_clip` renders its sound, with another voice:

- diphone voices: the generator's own chain (Festival front end, prosodic retiming, the
  emotion's F0 design with the shared affect, diphone resynthesis, loudness envelope and
  spectral tilt, 44.1 kHz, noise floor); for ``kal`` the result is the corpus's wav, sample
  for sample. The unseen voice's raw diphone output is first levelled to the training voice's
  for the same clip (:func:`level_to`; ``ked`` is about 10 dB louder), so that the emotion's
  loudness, not the voice's, sets the level.
- the HMM voice speaks with its own timing and intonation model (it cannot resynthesise a
  given F0 track): the emotion's speech rate (hts_engine's ``-r``), the clip's mean pitch
  shift from neutral (:func:`talkinghead.augment.pitch_shift`, which moves the formants
  too), the clip's lead and trail silences, loudness envelope (level, stressed words, affect)
  and tilt; not the F0 range, accents, terminal contour, jitter or stressed-word lengthening.

:func:`transfer_scores` gives, for one voice and one model, the emotion recognisability of the
predicted codes and the mouth-sync lag and mouth-loudness correlation
(:func:`talkinghead.objective.objective_table`).
"""

from __future__ import annotations

import math
import shutil
import subprocess
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import soundfile as sf

from talkinghead import augment, objective
from talkinghead.audio import resample
from talkinghead.errors import InputError
from talkinghead.simulated import ClipPlan, sound, speech
from talkinghead.simulated.prosody import (
    NEUTRAL_F0_HZ,
    Timing,
)


@dataclass(frozen=True)
class Voice:
    """A Festival voice: its ``command`` (``voice_...``), Debian ``package`` and ``kind``
    (``diphone``: resynthesises given phone times and F0; ``hts``: its own models)."""

    command: str
    package: str
    kind: str
    description: str


VOICES: dict[str, Voice] = {
    "kal": Voice("voice_kal_diphone", "festvox-kallpc16k", "diphone", "US male diphone"),
    "ked": Voice("voice_ked_diphone", "festvox-kdlpc16k", "diphone", "US male diphone"),
    "slt": Voice("voice_cmu_us_slt_arctic_hts", "festvox-us-slt-hts", "hts", "US female HMM"),
}
TRAINING_VOICE = "kal"


def _voice(name: str) -> Voice:
    if name not in VOICES:
        raise InputError(f"voice {name!r}: unknown (use one of {', '.join(VOICES)})")
    return VOICES[name]


def voice_missing(name: str) -> str | None:
    """``None`` if Festival speaks with voice ``name``, else why not (with the package)."""
    voice = _voice(name)
    if shutil.which("festival") is None:
        return "Festival is not installed (apt-get install festival)"
    with tempfile.TemporaryDirectory() as tmp:
        try:
            out = speech.run_festival(
                f'({voice.command})\n(format t "VOICE_OK\\n")\n', Path(tmp), voice.command, 60
            )
        except (InputError, RuntimeError, OSError, subprocess.TimeoutExpired):
            out = ""
    if "VOICE_OK" not in out:
        return f"voice {name} ({voice.command}) missing: apt-get install {voice.package}"
    return None


def level_to(wave: np.ndarray, reference: np.ndarray, sr: int) -> np.ndarray:
    """``wave`` scaled so that its active speech power equals ``reference``'s
    (:func:`talkinghead.augment.active_power`); ``(N,)`` float32, unchanged if either is silent."""
    have, want = augment.active_power(wave, sr), augment.active_power(reference, sr)
    if have <= 0 or want <= 0:
        return np.asarray(wave, np.float32)
    return (np.asarray(wave, np.float64) * math.sqrt(want / have)).astype(np.float32)


def _hts_wave(text: str, command: str, rate: float) -> tuple[np.ndarray, int, list[tuple]]:
    """HMM synthesis of ``text`` at speech ``rate`` (> 1 faster): wave, its rate and the
    ``(phone, end s)`` the engine wrote back."""
    script = f"""({command})
(set! hts_engine_params (append hts_engine_params (list (list "-r" {rate:.6f}))))
(set! u (Utterance Text {speech.scheme_string(text)}))
(utt.synth u)
(utt.save.wave u "out.wav" 'riff)
(mapcar (lambda (s) (format t "SEG %s %f\n" (item.name s) (item.feat s "end")))
  (utt.relation.items u 'Segment))
"""
    with tempfile.TemporaryDirectory() as tmp:
        out = speech.run_festival(script, Path(tmp), command)
        wave, sr = sf.read(str(Path(tmp) / "out.wav"), dtype="float32")
    segs = [(p[1], float(p[2])) for p in (line.split() for line in out.splitlines())
            if len(p) == 3 and p[0] == "SEG"]  # fmt: skip
    return wave, int(sr), segs


def _hts_timing(phones: speech.Phones, stressed: tuple[int, ...]) -> Timing:
    """The HMM rendition's :class:`Timing`: stressed words' spans and main-vowel centres."""
    starts, ends = phones.starts, phones.ends
    words = [np.flatnonzero(phones.word == w) for w in stressed]
    words = [idx for idx in words if idx.size]
    spans = np.array([(starts[idx[0]], ends[idx[-1]]) for idx in words], float).reshape(-1, 2)
    centres = []
    for idx in words:  # the main (stressed) vowel, else any vowel, else the first phone
        ranked = sorted(idx, key=lambda i: (not phones.vowel[i], phones.stress[i] <= 0, i))
        centres.append(0.5 * (starts[ranked[0]] + ends[ranked[0]]))
    return Timing(phones.names, starts, ends, phones.word.copy(), phones.vowel.copy(), spans,
                  np.array(centres, float))  # fmt: skip


def _hts_speech(plan: ClipPlan, name: str, fps: float):
    """HMM voice: own timing and intonation at the emotion's rate and mean pitch, the clip's
    silences; ``(wave16, timing)``."""
    pro = plan.prosody
    sr16 = speech.FESTIVAL_SR
    natural, _ = speech.festival_phones(plan.text, voice=VOICES[name].command)  # HTS: own times
    wave, sr, segs = _hts_wave(plan.text, VOICES[name].command, 1.0 / pro.duration_stretch)
    names = [n for n, _ in segs]
    if tuple(names) != natural.names:
        raise RuntimeError(f"{plan.clip_id}: the HMM voice's phones changed with the rate")
    wave16 = resample(wave, sr, sr16).astype(np.float64)
    ends = np.array([e for _, e in segs])
    # the clip's own lead and trail silences in place of the voice's
    cut0 = float(ends[0]) if names[0] == speech.SILENCE else 0.0
    cut1 = float(ends[-2]) if names[-1] == speech.SILENCE and len(names) > 1 else float(ends[-1])
    body = wave16[int(round(cut0 * sr16)) : int(round(cut1 * sr16))]
    new_ends = ends - cut0 + pro.lead_s
    new_ends[-1] = new_ends[-2] + pro.trail_s if names[-1] == speech.SILENCE else new_ends[-1]
    new_ends[-1] = math.ceil(new_ends[-1] * fps - 1e-9) / fps
    out = np.zeros(int(round(new_ends[-1] * sr16)))
    start = int(round(pro.lead_s * sr16))
    body = body[: out.size - start]
    out[start : start + body.size] = body
    shift = 12.0 * math.log2(pro.f0_mean_hz / NEUTRAL_F0_HZ)
    out = augment.pitch_shift(out, sr16, shift) if out.any() else out.astype(np.float32)
    phones = speech.Phones(tuple(names), new_ends, natural.word, natural.vowel, natural.stress)
    return out, _hts_timing(phones, sound.spoken_stress(plan, phones))


def speak(plan: ClipPlan, voice: str = TRAINING_VOICE, *, fps: float = 60.0, sr: int = 44100):
    """The clip's sound ``(samples,)`` float32 at ``sr`` spoken by ``voice`` (module docstring):
    whole video frames long, with the corpus's noise floor; seeded by the plan alone."""
    v = _voice(voice)
    rng = np.random.default_rng([plan.seed, 1])
    if v.kind == "diphone":
        wave16, timing, _ = sound.diphone_speech(plan, fps, rng, v.command)
    else:
        wave16, timing = _hts_speech(plan, voice, fps)
    if voice != TRAINING_VOICE:
        ref, _, _ = sound.diphone_speech(plan, fps, np.random.default_rng([plan.seed, 1]))
        wave16 = level_to(wave16, ref, speech.FESTIVAL_SR)
    return sound.clip_audio(wave16, timing, plan, rng, fps, sr)


def transfer_scores(
    codes: Mapping[str, np.ndarray],
    landmarks: Mapping[str, np.ndarray],
    loudness: Mapping[str, np.ndarray],
    emotions: Mapping[str, str],
    classifier: objective.EmotionClassifier,
    fps: float = 60.0,
    max_lag: int = 10,
) -> dict[str, float]:
    """One voice through one model: ``emotion_accuracy`` (share of clips whose predicted codes
    the classifier assigns to the clip's emotion), ``emotion_posterior`` (the classifier's
    probability of the clip's emotion, mean over clips), ``lag_ms`` (peak of
    the clip-averaged cross-correlation of the mouth opening with the loudness, within
    ``max_lag`` frames; positive: the mouth is late), ``mouth_loudness_corr`` (mean over
    clips, lag 0) and
    ``recognised`` (the clips classified as their emotion, comma-separated).

    ``codes[clip]`` ``(F, dims)``, ``landmarks[clip]`` ``(F, 68, 2)``, ``loudness[clip]``
    ``(F,)`` (e.g. log energy, dB), ``emotions[clip]`` SAVEE code. Uses
    :func:`talkinghead.objective.objective_table` (machine measures, not human judgements).
    """
    table = objective.objective_table(
        {"m": dict(codes)}, {"m": dict(landmarks)}, loudness, emotions,
        classifier=classifier, fps=fps, max_lag=max_lag, reference="m",
    )  # fmt: skip
    row = table.loc["m"]
    predicted = objective.predict_emotions(classifier, codes)
    clips = sorted(codes)
    scores = classifier.decision_function(
        np.stack([objective.clip_features(codes[c]) for c in clips])
    )
    posterior = np.exp(scores - scores.max(axis=1, keepdims=True))
    posterior /= posterior.sum(axis=1, keepdims=True)
    truth = [classifier.classes.index(emotions[c]) for c in clips]
    return {
        "n_clips": int(row["n_clips"]),
        "emotion_accuracy": float(row["emotion_accuracy"]),
        "emotion_posterior": float(np.mean(posterior[np.arange(len(clips)), truth])),
        "lag_ms": float(row["lag_vs_energy_ms"]),
        "mouth_loudness_corr": float(row["mouth_energy_corr"]),
        "recognised": ",".join(c for c in sorted(predicted) if predicted[c] == emotions[c]),
    }
