"""A generated clip's sound: the generator's speech chain in steps that other voices reuse.

:func:`diphone_speech` runs Festival's front end, the emotion's prosodic timing, the shared
affect (:func:`shared_affect`), the designed F0 and diphone resynthesis, giving the raw wave
at :data:`~talkinghead.simulated.speech.FESTIVAL_SR`; :func:`clip_audio` then applies the
loudness envelope and spectral tilt, resamples to the clip's rate, pads to whole video frames
and adds the noise floor. :func:`~talkinghead.simulated.generate_clip` is these two steps;
:mod:`talkinghead.voice_transfer` puts other voices between them. The random stream ``rng``
is the clip's (``default_rng([plan.seed, 1])``), drawn in the same order by both steps.
"""

from __future__ import annotations

import math

import numpy as np

from talkinghead.audio import resample
from talkinghead.simulated.affect import AFFECT_STEP_S, affect_track, draw_drift
from talkinghead.simulated.plan import ClipPlan
from talkinghead.simulated.prosody import (
    AFFECT_VOICE,
    Timing,
    design_f0,
    gain_envelope_db,
    retime,
    shape_voice,
)
from talkinghead.simulated.speech import (
    FESTIVAL_SR,
    VOICE,
    Phones,
    festival_phones,
    festival_resynth,
)

NOISE_FLOOR_DB = -66.0  # the corpus's recording noise (dBFS, white)


def spoken_stress(plan: ClipPlan, phones: Phones | Timing) -> tuple[int, ...]:
    """The plan's stressed words as indices of the words Festival spoke (``phones.word``, the
    word of each phone; it may expand a word, e.g. a number, into several: then stress goes
    by its own word order)."""
    n_spoken = int(phones.word.max()) + 1 if (phones.word >= 0).any() else 0
    stressed = tuple(i for i in plan.stressed_words if i < n_spoken)
    if len(plan.words) != n_spoken:
        stressed = tuple(min(i, n_spoken - 1) for i in stressed) if n_spoken else ()
    return stressed


def shared_affect(plan: ClipPlan, timing: Timing) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The utterance's affect drift ``(A,)``, its time grid ``(A,)`` s and the affect's moving
    part on that grid ``(A,)`` (the level removed), from the clip's own stream."""
    drift = draw_drift(np.random.default_rng([plan.seed, 4]), float(timing.ends[-1]))
    grid = np.arange(drift.size) * AFFECT_STEP_S
    return drift, grid, affect_track(grid, plan.affect, drift, timing.stressed_vowel) - plan.affect


def diphone_speech(
    plan: ClipPlan, fps: float, rng: np.random.Generator, voice: str = VOICE
) -> tuple[np.ndarray, Timing, np.ndarray]:
    """The clip spoken by the Festival diphone ``voice`` (default the corpus's): the raw wave
    ``(N,)`` at ``FESTIVAL_SR``, its phone :class:`Timing` and the shared affect's drift."""
    pro = plan.prosody
    phones, targets = festival_phones(plan.text, pro.duration_stretch, voice)
    timing, _ = retime(phones, spoken_stress(plan, phones), pro, rng, fps)
    drift, grid, moving = shared_affect(plan, timing)
    spread = AFFECT_VOICE[plan.emotion]
    f0_times, f0_hz = design_f0(
        timing, targets, phones.ends, pro, rng, affect_st=(grid, spread.f0_st * moving)
    )
    wave16 = festival_resynth(timing.names, timing.ends, f0_times, f0_hz, voice)
    return wave16, timing, drift


def clip_audio(
    wave16: np.ndarray,
    timing: Timing,
    plan: ClipPlan,
    rng: np.random.Generator,
    fps: float,
    sr: int,
) -> np.ndarray:
    """The clip's recording ``(samples,)`` float32 at ``sr`` from a raw wave at
    ``FESTIVAL_SR``: the emotion's loudness envelope (with the shared affect) and tilt, whole
    video frames long (the last phone's end, rounded to frames), plus the noise floor."""
    pro = plan.prosody
    _, grid, moving = shared_affect(plan, timing)
    spread = AFFECT_VOICE[plan.emotion]
    envelope = gain_envelope_db(
        timing, pro, rng, wave16.size, FESTIVAL_SR, affect_db=(grid, spread.gain_db * moving)
    )
    voice16 = shape_voice(wave16, envelope, pro.tilt)
    n_frames = int(round(float(timing.ends[-1]) * fps))
    # whole frames of audio: rounding down at a rate with a fractional number of samples per
    # frame (16 kHz at 60 fps: 266.7) would leave the last frame a fraction of a sample short
    n_samples = int(math.ceil(n_frames * sr / fps - 1e-9))
    audio = np.zeros(n_samples, np.float32)
    body = resample(voice16, FESTIVAL_SR, sr)[:n_samples]
    audio[: body.size] = body
    audio += (10 ** (NOISE_FLOOR_DB / 20) * rng.standard_normal(n_samples)).astype(np.float32)
    return np.clip(audio, -1.0, 1.0)
