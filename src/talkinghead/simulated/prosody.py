"""Emotional prosody rules and their application to Festival's phones (durations, F0, gain).

Emotions follow the qualitative rules for emotional speech synthesis of Murray and
Arnott (1993, "Toward the simulation of emotion in synthetic speech", JASA 93(2),
Table I), quantified here relative to neutral speech:

=========  ============  ============  ============  =========  ==========================
emotion    pitch level   pitch range   speech rate   intensity  pitch changes, other
=========  ============  ============  ============  =========  ==========================
anger      very much up  much wider    a bit faster  higher     abrupt on stressed words
happiness  much higher   much wider    faster/slower higher     smooth upward inflections
sadness    a bit lower   a bit narrow  a bit slower  lower      downward inflections
fear       very much up  much wider    much faster   normal     irregular voicing
disgust    very much low a bit wider   much slower   lower      wide downward terminal
surprise   much higher   much wider    normal        higher     rising end (1995 rules)
=========  ============  ============  ============  =========  ==========================

Within an utterance one or two words carry an extra pitch accent, loudness and
lengthening (the per-clip "stressed words"), so clips that share text and emotion
still differ.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter

from talkinghead.simulated.speech import FESTIVAL_SR, SILENCE, Phones


@dataclass(frozen=True)
class EmotionRule:
    """Prosody of an emotion relative to neutral speech.

    f0_shift_st: mean F0 shift (semitones); f0_range: factor on F0 excursions;
    duration_stretch: Festival's Duration_Stretch (> 1 slower); gain_db: loudness;
    accent: factor on the stressed-word pitch accent; accent_width: its time width
    factor (< 1 abrupt); terminal_st: F0 change over the last word (> 0 rising);
    jitter_st: fast irregular F0 variation (std, semitones); tilt: spectral tilt
    (> 0 brighter, tense voice; < 0 darker); articulation: factor on mouth movements.
    """

    f0_shift_st: float
    f0_range: float
    duration_stretch: float
    gain_db: float
    accent: float
    accent_width: float
    terminal_st: float
    jitter_st: float
    tilt: float
    articulation: float


EMOTION_RULES: dict[str, EmotionRule] = {
    "neutral": EmotionRule(0.0, 1.0, 1.00, 0.0, 1.0, 1.0, -2.5, 0.10, 0.0, 1.00),
    "anger": EmotionRule(4.0, 1.6, 0.92, 6.0, 1.4, 0.6, -3.0, 0.20, 0.6, 1.15),
    "happiness": EmotionRule(3.5, 1.7, 0.95, 3.0, 1.2, 1.5, 1.0, 0.10, 0.3, 1.05),
    "sadness": EmotionRule(-1.0, 0.6, 1.15, -5.0, 0.6, 1.3, -3.5, 0.10, -0.35, 0.70),
    "fear": EmotionRule(5.5, 1.5, 0.85, 0.0, 1.0, 1.0, 0.0, 0.70, 0.2, 1.10),
    "disgust": EmotionRule(-3.0, 1.15, 1.25, -3.0, 0.9, 1.2, -6.0, 0.15, -0.1, 0.90),
    "surprise": EmotionRule(4.5, 1.8, 0.97, 2.0, 1.3, 1.2, 7.0, 0.10, 0.2, 1.10),
}


@dataclass(frozen=True)
class VoiceSpread:
    """What one unit of affect does to the voice of an emotion category.

    f0_st: mean F0 (semitones); f0_range: log factor on F0 excursions; gain_db:
    loudness (dB); rate: log factor on speaking rate (``duration_stretch`` divided
    by ``exp(rate)``); tilt: spectral tilt (vocal effort, > 0 tenser and brighter).
    """

    f0_st: float
    f0_range: float
    gain_db: float
    rate: float
    tilt: float


#: One unit of within-category affect per emotion (see :mod:`talkinghead.simulated.affect`):
#: about half the F0 and energy difference of Banse and Scherer's (1996) within-family
#: variants (hot/cold anger, elation/happiness, panic/anxiety, despair/sadness), in the
#: directions of Juslin and Laukka's (2003) meta-analysis (arousal: higher, wider, louder,
#: faster, tenser; sadness and disgust further down). Approximate figures.
AFFECT_VOICE: dict[str, VoiceSpread] = {
    "neutral": VoiceSpread(0.8, 0.06, 1.2, 0.03, 0.05),
    "anger": VoiceSpread(2.0, 0.12, 2.5, 0.04, 0.15),
    "happiness": VoiceSpread(1.8, 0.12, 2.0, 0.03, 0.10),
    "sadness": VoiceSpread(-1.0, -0.10, -2.0, -0.05, -0.10),
    "fear": VoiceSpread(2.0, 0.10, 1.5, 0.05, 0.10),
    "disgust": VoiceSpread(-1.0, 0.06, -1.5, -0.04, -0.05),
    "surprise": VoiceSpread(2.0, 0.12, 2.0, 0.02, 0.10),
}

NEUTRAL_F0_HZ = 105.0  # the kal voice's own mean pitch
F0_STEP_S = 0.005
SPEECH_LEVEL = 0.5  # linear gain on Festival's output (neutral vowels near -30 dBFS)


@dataclass(frozen=True)
class Prosody:
    """Concrete prosody of one clip (drawn per clip from its emotion's rule).

    f0_mean_hz, f0_range, duration_stretch, gain_db, terminal_st, jitter_st, tilt:
    as in :class:`EmotionRule`, moved by the clip's affect and varied per clip;
    articulation: the emotion's factor on mouth movements; accent_st:
    pitch accent of a stressed word (semitones); accent_width: its width factor;
    stress_gain_db: extra loudness on a stressed word; stress_stretch: its
    lengthening factor; lead_s / trail_s: silence before and after the speech.
    """

    f0_mean_hz: float
    f0_range: float
    duration_stretch: float
    gain_db: float
    accent_st: float
    accent_width: float
    stress_gain_db: float
    stress_stretch: float
    terminal_st: float
    jitter_st: float
    tilt: float
    articulation: float
    lead_s: float
    trail_s: float


def draw_prosody(
    emotion: str, rng: np.random.Generator, lead_s: float, trail_s: float, affect: float = 0.0
) -> Prosody:
    """Per-clip prosody: the emotion's rule, moved by ``affect`` units of within-category
    affect (:data:`AFFECT_VOICE`), plus small Gaussian variation the face never sees."""
    rule, spread = EMOTION_RULES[emotion], AFFECT_VOICE[emotion]
    a = float(affect)
    return Prosody(
        f0_mean_hz=float(
            NEUTRAL_F0_HZ * 2 ** ((rule.f0_shift_st + spread.f0_st * a + rng.normal(0, 0.7)) / 12)
        ),
        f0_range=float(rule.f0_range * np.exp(spread.f0_range * a + rng.normal(0, 0.12))),
        duration_stretch=float(
            rule.duration_stretch * np.exp(-spread.rate * a + rng.normal(0, 0.04))
        ),
        gain_db=float(rule.gain_db + spread.gain_db * a + rng.normal(0, 1.0)),
        accent_st=float(rule.accent * rng.uniform(3.0, 4.5)),
        accent_width=float(rule.accent_width),
        stress_gain_db=float(rng.uniform(4.0, 6.0)),
        stress_stretch=float(rng.uniform(1.12, 1.22)),
        terminal_st=float(rule.terminal_st + rng.normal(0, 1.0)),
        jitter_st=float(rule.jitter_st),
        tilt=float(rule.tilt + spread.tilt * a),
        articulation=float(rule.articulation),
        lead_s=float(max(0.05, lead_s + rng.uniform(-0.05, 0.05))),
        trail_s=float(max(0.05, trail_s + rng.uniform(-0.05, 0.05))),
    )


def smooth_noise(rng: np.random.Generator, n: int, step_s: float, cutoff_hz: float) -> np.ndarray:
    """Stationary unit-variance low-pass noise ``(n,)`` sampled every ``step_s`` seconds.

    White noise through a one-pole low-pass forwards and backwards (zero phase), padded
    by five time constants on each side and scaled by the filter's own gain, so that the
    variance is 1 at every length (a short clip is not inflated to unit sample variance).
    """
    alpha = float(np.exp(-2 * np.pi * cutoff_hz * step_s))
    pad = int(np.ceil(5.0 / (1.0 - alpha)))
    white = rng.standard_normal(n + 2 * pad)
    smooth = lfilter([1 - alpha], [1, -alpha], white)
    smooth = lfilter([1 - alpha], [1, -alpha], smooth[::-1])[::-1][pad : pad + n]
    lag0 = (1 - alpha) ** 2 / (1 - alpha**2)  # autocorrelation of the one-pole response
    return smooth / np.sqrt(lag0**2 * (1 + alpha**2) / (1 - alpha**2))


@dataclass(frozen=True)
class Timing:
    """The clip's phones after prosodic timing: ``names`` (P,), ``starts``/``ends`` (P,) s,
    ``word`` (P,), ``vowel`` (P,); ``stressed`` (S, 2) start/end seconds of the stressed
    words and ``stressed_vowel`` (S,) the centre of each one's main vowel."""

    names: tuple[str, ...]
    starts: np.ndarray
    ends: np.ndarray
    word: np.ndarray
    vowel: np.ndarray
    stressed: np.ndarray
    stressed_vowel: np.ndarray

    @property
    def speech_span(self) -> tuple[float, float]:
        """Start of the first and end of the last non-silent phone (s)."""
        idx = [i for i, n in enumerate(self.names) if n != SILENCE]
        return float(self.starts[idx[0]]), float(self.ends[idx[-1]])


def retime(
    phones: Phones,
    stressed_words: tuple[int, ...],
    prosody: Prosody,
    rng: np.random.Generator,
    fps: float,
) -> tuple[Timing, np.ndarray]:
    """New phone durations: jitter, stressed-word lengthening, lead and trail silence.

    The total length is padded to a whole number of video frames. Returns the timing
    and the map ``(P,)`` of old phone ends to new ones (for moving F0 targets).
    """
    durs = np.diff(np.concatenate([[0.0], phones.ends]))
    durs = durs * np.exp(rng.normal(0, 0.05, durs.size))
    for w in stressed_words:
        in_word = phones.word == w
        durs[in_word] *= prosody.stress_stretch
        main = in_word & phones.vowel & (phones.stress > 0)
        if not main.any():
            main = in_word & phones.vowel
        durs[main] *= 1.12
    if phones.names[0] == SILENCE:
        durs[0] = prosody.lead_s
    if phones.names[-1] == SILENCE:
        durs[-1] = prosody.trail_s
    ends = np.cumsum(durs)
    total = np.ceil(ends[-1] * fps - 1e-9) / fps
    ends[-1] = total
    starts = np.concatenate([[0.0], ends[:-1]])
    spans, centres = [], []
    for w in stressed_words:
        idx = np.flatnonzero(phones.word == w)
        if idx.size == 0:
            continue
        spans.append((starts[idx[0]], ends[idx[-1]]))
        main = idx[phones.vowel[idx] & (phones.stress[idx] > 0)]
        if main.size == 0:
            main = idx[phones.vowel[idx]] if phones.vowel[idx].any() else idx
        centres.append(0.5 * (starts[main[0]] + ends[main[0]]))
    timing = Timing(
        phones.names,
        starts,
        ends,
        phones.word.copy(),
        phones.vowel.copy(),
        np.array(spans, dtype=float).reshape(-1, 2),
        np.array(centres, dtype=float),
    )
    return timing, ends


def _warp_times(times: np.ndarray, old_ends: np.ndarray, new_ends: np.ndarray) -> np.ndarray:
    old = np.concatenate([[0.0], old_ends])
    new = np.concatenate([[0.0], new_ends])
    return np.interp(times, old, new)


def design_f0(
    timing: Timing,
    targets: np.ndarray,
    old_ends: np.ndarray,
    prosody: Prosody,
    rng: np.random.Generator,
    affect_st: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """F0 track for pass 2: ``(times (n,), hz (n,))`` every 5 ms over the whole clip.

    Festival's intonation targets (moved to the new timing) give the base shape;
    the emotion sets level and range; stressed words get a pitch accent; the last
    word gets the terminal contour; fast jitter and slow drift add variation;
    ``affect_st`` (times (G,) s, semitones (G,)) adds the affect's own movement.
    """
    total = float(timing.ends[-1])
    times = np.arange(0.0, total + F0_STEP_S / 2, F0_STEP_S)
    if len(targets):
        t_pos = _warp_times(targets[:, 0], old_ends, timing.ends)
        t_st = 12 * np.log2(np.maximum(targets[:, 1], 40.0) / NEUTRAL_F0_HZ)
        base = np.interp(times, t_pos, t_st) - t_st.mean()
    else:
        base = np.zeros_like(times)
    st = 12 * np.log2(prosody.f0_mean_hz / NEUTRAL_F0_HZ) + prosody.f0_range * base
    for (w_start, w_end), centre in zip(timing.stressed, timing.stressed_vowel, strict=True):
        sigma = prosody.accent_width * (0.035 + 0.2 * (w_end - w_start))
        st = st + prosody.accent_st * np.exp(-0.5 * ((times - centre) / sigma) ** 2)
    s_start, s_end = timing.speech_span
    words = timing.word[timing.word >= 0]
    if words.size:
        last = timing.word == words.max()
        l_start = float(timing.starts[last][0])
        ramp = np.clip((times - l_start) / max(s_end - l_start, 1e-3), 0.0, 1.0)
        st = st + prosody.terminal_st * ramp**1.5
    st = st + prosody.jitter_st * smooth_noise(rng, times.size, F0_STEP_S, 18.0)
    st = st + 0.5 * smooth_noise(rng, times.size, F0_STEP_S, 1.0)
    if affect_st is not None:
        st = st + np.interp(times, *affect_st)
    hz = np.clip(NEUTRAL_F0_HZ * 2 ** (st / 12), 55.0, 350.0)
    return times, hz


def gain_envelope_db(
    timing: Timing,
    prosody: Prosody,
    rng: np.random.Generator,
    n: int,
    sr: int,
    affect_db: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """Loudness envelope ``(n,)`` in dB: emotion level, stressed words, declination, drift,
    and ``affect_db`` (times (G,) s, dB (G,)), the affect's own movement."""
    t = np.arange(n) / sr
    env = np.full(n, prosody.gain_db)
    ramp = 0.04
    for w_start, w_end in timing.stressed:
        rise = np.clip((t - (w_start - ramp)) / ramp, 0, 1)
        fall = np.clip(((w_end + ramp) - t) / ramp, 0, 1)
        bump = np.minimum(rise, fall)
        env += prosody.stress_gain_db * (0.5 - 0.5 * np.cos(np.pi * bump))
    s_start, s_end = timing.speech_span
    env -= 2.0 * np.clip((t - s_start) / max(s_end - s_start, 1e-3), 0, 1)
    step = 0.01
    drift = smooth_noise(rng, int(np.ceil(n / sr / step)) + 2, step, 1.5)
    env += 0.7 * np.interp(t, np.arange(drift.size) * step, drift)
    if affect_db is not None:
        env += np.interp(t, *affect_db)
    return env


def shape_voice(wave: np.ndarray, env_db: np.ndarray, tilt: float) -> np.ndarray:
    """Apply spectral tilt and the gain envelope to Festival's 16 kHz output; soft-limit."""
    x = np.asarray(wave, dtype=np.float64)
    if tilt:
        alpha = float(np.exp(-2 * np.pi * 1000.0 / FESTIVAL_SR))
        low = lfilter([1 - alpha], [1, -alpha], x)
        x = x + tilt * (x - low)
    y = x * SPEECH_LEVEL * 10 ** (env_db / 20)
    over = np.abs(y) > 0.9
    y[over] = np.sign(y[over]) * (0.9 + 0.099 * np.tanh((np.abs(y[over]) - 0.9) / 0.099))
    return y.astype(np.float32)
