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

The arousal contrast (issue 27 item 4): :func:`plan_at_affect` plans a corpus clip again at
another shared affect level (the generator's own draws, only the affect changed), and
:func:`arousal_contrast` compares the face's change between two levels
(:func:`arousal_change`, :func:`contrast_gain`) with the true faces' change.
"""

from __future__ import annotations

import dataclasses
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
from talkinghead.metrics import bootstrap_ci
from talkinghead.simulated import ClipPlan, plan_clip, sound, speech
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


#: The arousal contrast's low and high shared affect levels (units of within-category affect,
#: :mod:`talkinghead.simulated.affect`): one standard deviation below and above the emotion's
#: typical intensity. For sadness and disgust more affect is lower and quieter speech.
AROUSAL_LEVELS = (-1.0, 1.0)


def plan_at_affect(plan: ClipPlan, affect: float, corpus_seed: int) -> ClipPlan:
    """Corpus clip ``plan`` (of corpus seed ``corpus_seed``, the default silences) planned at
    shared affect level ``affect``: the same text, stress, random draws and face affect, only
    the affect (and the prosody it moves) changed, through
    :func:`talkinghead.simulated.plan_clip`. A plan it cannot reproduce at its own affect
    (another seed or silences): :class:`InputError`."""

    def at(level: float) -> ClipPlan:
        other = plan_clip(plan.text, plan.emotion_code, number=plan.number,
                          speaker=plan.speaker, seed=corpus_seed, split=plan.split,
                          couplings=plan.couplings, affect=level)  # fmt: skip
        return dataclasses.replace(other, group=plan.group)

    if at(plan.affect) != plan:
        raise InputError(
            f"{plan.clip_id}: not a plan of corpus seed {corpus_seed} with the default silences"
        )
    return at(float(affect))


def arousal_change(low: np.ndarray, high: np.ndarray, iod: float) -> np.ndarray:
    """The face's change between two renditions: the clip-mean shape of ``high`` ``(F2, 68,
    2)`` minus that of ``low`` ``(F1, 68, 2)`` (frame counts may differ), in units of ``iod``
    (the inter-ocular distance, same units as the points): ``(68, 2)``."""
    low, high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    if low.ndim != 3 or high.ndim != 3 or low.shape[1:] != high.shape[1:] or not (iod > 0):
        raise InputError(
            f"arousal_change: need (F, P, 2) shapes and iod > 0, got {low.shape}, "
            f"{high.shape}, iod={iod}"
        )
    return (high.mean(axis=0) - low.mean(axis=0)) / float(iod)


def change_size(delta: np.ndarray) -> float:
    """Size of a change ``(P, 2)``: root mean square over the points of their displacement."""
    return float(np.sqrt(np.mean(np.sum(np.asarray(delta, dtype=float) ** 2, axis=-1))))


def contrast_gain(delta: np.ndarray, true_delta: np.ndarray) -> float:
    """Signed share of the true change ``true_delta`` that ``delta`` makes (both ``(P, 2)``):
    the projection ``<delta, true> / <true, true>`` (1: the true change, 0: none or at right
    angles, negative: the opposite way); NaN when the true change is 0."""
    t = np.asarray(true_delta, dtype=float).ravel()
    norm = float(t @ t)
    return float(np.asarray(delta, dtype=float).ravel() @ t / norm) if norm > 0 else math.nan


def median_interval(
    values: np.ndarray, n_boot: int = 2000, seed: int = 0, ci: float = 0.95
) -> tuple[float, float, float]:
    """Median of ``values`` and its percentile bootstrap interval: ``(median, low, high)``."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return math.nan, math.nan, math.nan
    low, high = bootstrap_ci(v, n_boot, seed, ci, statistic=np.median)
    return float(np.median(v)), low, high


def pair_changes(
    pairs: Mapping[str, tuple[np.ndarray, np.ndarray]],
    true_pairs: Mapping[str, tuple[np.ndarray, np.ndarray]],
    iod: float,
) -> dict[str, np.ndarray]:
    """Per sentence pair that both hold (``clip``, sorted): the model's and the truth's change
    sizes (``change_iod``, ``true_change_iod``: :func:`arousal_change`, :func:`change_size`),
    their ``ratio`` (NaN where the truth does not move) and the ``gain``
    (:func:`contrast_gain`). ``pairs[clip]``, ``true_pairs[clip]``: the ``(low, high)``
    landmarks ``(F, 68, 2)`` at the two affect levels."""
    clips = sorted(set(pairs) & set(true_pairs))
    if not clips:
        raise InputError("arousal_contrast: no sentence pair in both the model's and the truth's")
    model = {c: arousal_change(*pairs[c], iod) for c in clips}
    true = {c: arousal_change(*true_pairs[c], iod) for c in clips}
    size = np.array([change_size(model[c]) for c in clips])
    true_size = np.array([change_size(true[c]) for c in clips])
    moved = true_size > 0
    return {
        "clip": np.array(clips),
        "change_iod": size,
        "true_change_iod": true_size,
        "ratio": np.where(moved, size / np.where(moved, true_size, 1.0), np.nan),
        "gain": np.array([contrast_gain(model[c], true[c]) for c in clips]),
    }


def arousal_contrast(
    pairs: Mapping[str, tuple[np.ndarray, np.ndarray]],
    true_pairs: Mapping[str, tuple[np.ndarray, np.ndarray]],
    iod: float,
    n_boot: int = 2000,
) -> dict[str, float]:
    """One voice through one model against the truth (:func:`pair_changes`): each of
    ``change_iod``, ``true_change_iod``, ``ratio`` and ``gain`` as the median over the sentence
    pairs with its 95 % bootstrap interval (``_lo``, ``_hi``: :func:`median_interval`);
    ``n_pairs``: the pairs used."""
    per_pair = pair_changes(pairs, true_pairs, iod)
    out: dict[str, float] = {"n_pairs": len(per_pair["clip"])}
    for name, values in per_pair.items():
        if name != "clip":
            out[name], out[f"{name}_lo"], out[f"{name}_hi"] = median_interval(values, n_boot)
    return out
