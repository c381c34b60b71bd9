"""The synthetic speaker's face over a clip: every driver of the landmarks as a track
(:class:`FaceTracks`), built from the voice and the affect by :func:`face_motion` and turned
into landmarks by :func:`compose` (the face itself: :mod:`talkinghead.simulated.face`; the
drivers and their sources are described there). Units: the neutral face's interocular
distance ``u`` unless a name says pixels."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from talkinghead.simulated.affect import Couplings, mix_affect
from talkinghead.simulated.face import (
    POINT_DEPTH,
    FaceBasis,
    blink_closure,
    coarticulate,
    expression_field,
    head_pivot,
    project_head,
    smoothstep,
)
from talkinghead.simulated.prosody import smooth_noise

# Head posture per emotion: (roll degrees, scale change, dx u, dy u), scaled by intensity.
POSTURE: dict[str, tuple[float, float, float, float]] = {
    "neutral": (0.0, 0.0, 0.0, 0.0),
    "happiness": (1.0, 0.005, 0.0, -0.005),
    "sadness": (1.5, -0.01, 0.0, 0.03),
    "surprise": (0.0, 0.01, 0.0, -0.02),
    "anger": (0.0, 0.015, 0.0, 0.01),
    "disgust": (-1.5, -0.005, 0.01, 0.0),
    "fear": (-0.5, -0.012, 0.0, -0.01),
}

EXPRESSION_PEAK = 0.8  # expression intensity of an emotional clip at affect 0
K_EXPRESSION = 0.25  # relative change of expression intensity per unit of face affect
K_ARTICULATION = 0.08  # log change of jaw and lip movement per unit of face affect
K_HEAD = 0.25  # log change of head-motion energy per unit of the face's affect level
K_BROW = 0.8  # change of the log-odds of a brow raise on an F0 rise per unit of face affect
BROW_ON_RISE = 0.38  # share of F0 rises that carry a brow raise (Cave et al. 1996)
BROW_SHARE_ON_RISES = 0.71  # share of rapid brow movements that fall on F0 rises (ibid.)
BROW_AMPLITUDE = 0.6  # peak raise (units of the brow field) of a mean raise
PITCH_SD_DEG, YAW_SD_DEG, ROLL_SD_DEG = 2.0, 2.0, 1.0  # head rotation (Busso et al. 2007)
NOD_DEG = 2.0  # chin-down nod on a pitch accent (Graf et al. 2002)
TURN_LIMIT_DEG = 8.0  # pitch and yaw saturate softly here (the face stays inside the frame)


def f0_rises(exc_st: np.ndarray, step_s: float, min_rise_st: float = 1.0) -> np.ndarray:
    """Frames ``(R,)`` where the F0 excursion (:func:`f0_excursion_st`) rises by at least
    ``min_rise_st`` within 0.3 s to a local peak: the middle of each rise."""
    k = max(1, int(round(0.3 / step_s)))
    out = []
    for i in range(1, exc_st.size - 1):
        if not (exc_st[i] >= exc_st[i - 1] and exc_st[i] > exc_st[i + 1]):
            continue
        lo = max(0, i - k)
        j = lo + int(np.argmin(exc_st[lo : i + 1]))
        if exc_st[i] - exc_st[j] >= min_rise_st:
            out.append((i + j) // 2)
    return np.array(out, dtype=int)


def _raise(times: np.ndarray, onset: float) -> np.ndarray:
    """One brow raise starting at ``onset`` (s): up in 0.12 s, held 0.1 s, down in 0.3 s."""
    dt = times - onset
    return smoothstep(dt / 0.12) * (1 - smoothstep((dt - 0.22) / 0.3))


def _bump(times: np.ndarray, centre: float, width: float) -> np.ndarray:
    return np.exp(-0.5 * ((times - centre) / width) ** 2)


@dataclass(frozen=True)
class FaceTracks:
    """What drives the face, per frame: enough to rebuild its landmarks (:func:`compose`).

    phone_visemes (F, 4): jaw, lip opening, rounding, spreading from the phones alone;
    articulation: the emotion's factor on them; loudness_gain (F,): Schulman's jaw and
    lip gain from the measured loudness (1 when uncoupled); affect (F,): the face's
    affect; envelope (F,): expression intensity at affect 0 (0 for neutral); brow (F,):
    brow raise; blink (F,): eyelid closure; head (F, 6): roll, scale, tx, ty, pitch, yaw.
    """

    phone_visemes: np.ndarray
    articulation: float
    loudness_gain: np.ndarray
    affect: np.ndarray
    envelope: np.ndarray
    brow: np.ndarray
    blink: np.ndarray
    head: np.ndarray


def expression_envelope(times: np.ndarray, speech: tuple[float, float], emotion: str) -> np.ndarray:
    """Expression intensity ``(F,)`` at affect 0: ramps up around speech onset, eases at the
    end (0 throughout for neutral)."""
    if emotion == "neutral":
        return np.zeros(np.shape(times))
    onset = smoothstep((times - (speech[0] - 0.3)) / 0.7)
    offset = smoothstep((times - speech[1]) / 0.6)
    return EXPRESSION_PEAK * (0.35 + 0.65 * onset) * (1 - 0.25 * offset)


def posture_head(emotion: str, envelope: np.ndarray, u: float) -> np.ndarray:
    """The emotion's head posture ``(F, 6)`` (roll, scale, tx, ty, pitch, yaw), following the
    expression envelope (:data:`POSTURE`)."""
    roll_deg, dscale, dx, dy = POSTURE[emotion]
    post = np.asarray(envelope, dtype=float) / EXPRESSION_PEAK
    zero = np.zeros_like(post)
    cols = [np.deg2rad(roll_deg) * post, 1.0 + dscale * post, dx * u * post, dy * u * post]
    return np.stack(cols + [zero, zero], axis=1)


def expression_of(envelope: np.ndarray, affect: np.ndarray) -> np.ndarray:
    """Expression intensity ``(F,)``: the envelope moved by the face's affect, by
    :data:`K_EXPRESSION` per unit, saturating smoothly so that it never passes the
    prototype's full intensity (1)."""
    factor = 1.0 + K_EXPRESSION * np.asarray(affect, dtype=float)
    room = 1.0 / EXPRESSION_PEAK - 1.0
    over = 1.0 + room * np.tanh((factor - 1.0) / room)
    return envelope * np.where(factor > 1.0, over, np.maximum(factor, 0.0))


def compose(
    basis: FaceBasis, field: np.ndarray, tracks: FaceTracks, depth: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Landmarks ``(F, 68, 2)`` px and the scaled visemes ``(F, 4)`` from the tracks.

    ``field`` (68, 2) is the emotion's expression at full intensity
    (:func:`expression_field`); ``depth`` (68,) px the points' depths.
    """
    vis = np.array(tracks.phone_visemes, dtype=float)
    gain = np.exp(K_ARTICULATION * np.asarray(tracks.affect, dtype=float))
    # loudness and affect together open the mouth at most as far as loudness alone may
    mouth = tracks.articulation * np.clip(gain * tracks.loudness_gain, 0.35, 1.8)
    vis[:, 0] *= mouth
    vis[:, 1] = np.where(vis[:, 1] > 0, vis[:, 1] * mouth, vis[:, 1])
    vis[:, 2:] *= (tracks.articulation * gain)[:, None]
    expr = expression_of(tracks.envelope, tracks.affect)
    shapes = (
        basis.neutral[None]
        + vis[:, 0, None, None] * basis.jaw[None]
        + vis[:, 1, None, None] * basis.lip_open[None]
        + vis[:, 2, None, None] * basis.rounding[None]
        + vis[:, 3, None, None] * basis.spreading[None]
        + np.asarray(tracks.brow)[:, None, None] * basis.brows[None]
        + expr[:, None, None] * field[None]
    )
    # Lips never cross: each lower inner-lip point stays just below its upper neighbours
    # (so the closed mouth's sliver triangles keep their orientation).
    for low, ups in ((67, [60, 61, 62]), (66, [61, 62, 63]), (65, [62, 63, 64])):
        floor = shapes[:, ups, 1].max(axis=1) + 0.25
        shapes[:, low, 1] = np.maximum(shapes[:, low, 1], floor)
    blink = np.asarray(tracks.blink)
    for up, low in ((37, 41), (38, 40), (43, 47), (44, 46)):
        gap = shapes[:, low, 1] - shapes[:, up, 1]
        shapes[:, up, 1] += blink * 0.9 * gap
        shapes[:, low, 1] -= blink * 0.05 * gap
    return project_head(shapes, depth, tracks.head, head_pivot(basis)), vis


@dataclass(frozen=True)
class FaceMotion:
    """Per-frame ground truth of the face: landmarks (F, 68, 2) px and what drove them.

    tracks: the drivers (:class:`FaceTracks`); visemes (F, 4) after all gains;
    expression (F,) the realised intensity; affect_voice / affect_unheard (F,): the
    parts ``coupling * shared`` and ``sqrt(1 - coupling**2) * independent`` of the face's affect;
    brow_voice (F,): the brow raise the voice predicts (the chance of a raise on each F0
    rise times a mean raise; 0 when uncoupled); head_label (F, 6): the emotion's posture
    alone; head_voice (F, 6): the head motion the voice predicts (posture plus the
    F0- and energy-following rotation and the nods on accents).
    """

    landmarks: np.ndarray
    tracks: FaceTracks
    visemes: np.ndarray
    expression: np.ndarray
    affect_voice: np.ndarray
    affect_unheard: np.ndarray
    brow_voice: np.ndarray
    head_label: np.ndarray
    head_voice: np.ndarray

    @property
    def blink(self) -> np.ndarray:
        return self.tracks.blink

    @property
    def brow(self) -> np.ndarray:
        return self.tracks.brow

    @property
    def head(self) -> np.ndarray:
        return self.tracks.head


def loudness_gain(loudness_db: np.ndarray, ref_db: float) -> np.ndarray:
    """Factor on mouth opening from loudness (dB re full scale): 1 at ``ref_db``, more if louder."""
    return np.clip(0.55 + 0.45 * 10 ** ((loudness_db - ref_db) / 40.0), 0.35, 1.8)


def f0_excursion_st(f0_hz: np.ndarray, speech_mask: np.ndarray, step_s: float) -> np.ndarray:
    """F0 above the clip's voiced median, in semitones, filled over unvoiced gaps, smoothed."""
    voiced = (f0_hz > 0) & speech_mask
    exc = np.zeros_like(f0_hz, dtype=float)
    if voiced.sum() >= 2:
        st = 12 * np.log2(np.where(voiced, f0_hz, 1.0) / np.median(f0_hz[voiced]))
        idx = np.flatnonzero(voiced)
        exc = np.interp(np.arange(f0_hz.size), idx, st[idx])
        exc[~speech_mask] = 0.0
        k = max(1, int(round(0.06 / step_s)))
        exc = np.convolve(np.pad(exc, k, mode="edge"), np.ones(2 * k + 1) / (2 * k + 1), "same")
        exc = exc[k:-k]
    return exc


def _standardised(x: np.ndarray) -> np.ndarray:
    """``x`` minus its mean over its own standard deviation, limited to +-2.5."""
    sd = float(np.std(x))
    return np.clip((x - np.mean(x)) / sd, -2.5, 2.5) if sd > 1e-9 else np.zeros_like(x)


def brow_events(
    times, rises, speech, affect, affect_voice, rng, coupled
) -> tuple[np.ndarray, np.ndarray]:
    """Realised brow raise ``(F,)`` and the one the voice predicts ``(F,)``.

    Each F0 rise carries a raise with probability :data:`BROW_ON_RISE` (log-odds moved by
    the face's affect); further raises at random times make the rises' share of all raises
    :data:`BROW_SHARE_ON_RISES` on average. Uncoupled, the same numbers of raises fall at
    random times. The draws do not depend on the affect's values (same stream at any coupling).
    """
    logit0 = np.log(BROW_ON_RISE / (1 - BROW_ON_RISE))
    lo, hi = speech
    n_rises = len(rises)
    u = rng.random(n_rises)
    amp = rng.uniform(0.7, 1.0, n_rises)
    n_off = rng.poisson(BROW_ON_RISE * n_rises * (1 - BROW_SHARE_ON_RISES) / BROW_SHARE_ON_RISES)
    off_times = rng.uniform(lo, hi, n_off)
    off_amp = rng.uniform(0.7, 1.0, n_off)
    moved = rng.uniform(lo, hi, n_rises)  # where the on-rise raises fall when uncoupled
    brow, expected = np.zeros_like(times), np.zeros_like(times)
    for k, frame in enumerate(rises):
        onset = float(times[frame]) - 0.06
        p = 1 / (1 + np.exp(-(logit0 + K_BROW * affect[frame])))
        if u[k] < p:
            at = onset if coupled else float(moved[k])
            brow = np.maximum(brow, BROW_AMPLITUDE * amp[k] * _raise(times, at))
        if coupled:
            p_voice = 1 / (1 + np.exp(-(logit0 + K_BROW * affect_voice[frame])))
            expected = expected + p_voice * BROW_AMPLITUDE * 0.85 * _raise(times, onset)
    for t0, a in zip(off_times, off_amp, strict=True):
        brow = np.maximum(brow, BROW_AMPLITUDE * a * _raise(times, float(t0)))
    return brow, expected


def face_motion(
    basis: FaceBasis,
    *,
    emotion: str,
    times: np.ndarray,
    phones: tuple[tuple[str, ...], np.ndarray, np.ndarray],
    speech: tuple[float, float],
    loudness_db_lead: np.ndarray,
    loudness_db: np.ndarray,
    f0_hz: np.ndarray,
    stressed_centres: np.ndarray,
    affect_shared: np.ndarray,
    affect_independent: np.ndarray,
    couplings: Couplings,
    articulation: float,
    rng: np.random.Generator,
    mouth_lead_s: float = 0.04,
    loudness_ref_db: float = -31.0,
    blink_rate_hz: float = 0.3,
    head_motion: float = 1.0,
) -> FaceMotion:
    """Landmarks for every frame time in ``times`` (s) and every driver behind them.

    ``phones`` is (names, starts, ends) in seconds; ``loudness_db_lead`` (F,) the
    measured loudness at ``times + mouth_lead_s``, ``loudness_db`` (F,) at ``times``,
    ``f0_hz`` (F,) the measured F0 at ``times`` (0 = unvoiced); ``stressed_centres``
    (S,) the stressed vowels (s); ``affect_shared`` (F,) the affect the voice carries,
    ``affect_independent`` (F,) the face's own, mixed by ``couplings.coupling``. ``rng`` is
    the face's own stream: its draws never depend on the couplings' values, so a clip's
    face can be rebuilt at any coupling from the same voice.
    """
    names, starts, ends = phones
    n = times.size
    step = float(times[1] - times[0]) if n > 1 else 1 / 60
    coupling = float(couplings.coupling)
    affect_voice = mix_affect(affect_shared, np.zeros(n), coupling)
    affect_unheard = mix_affect(np.zeros(n), affect_independent, coupling)
    affect = affect_voice + affect_unheard
    # utterance levels (the tracks' means over the speech) set the head-motion energy
    speech_mask = (times >= speech[0]) & (times <= speech[1])
    level = float(np.mean(affect[speech_mask])) if speech_mask.any() else 0.0
    level_voice = float(np.mean(affect_voice[speech_mask])) if speech_mask.any() else 0.0

    phone_vis = coarticulate(names, starts, ends, times + mouth_lead_s)
    if couplings.loudness_jaw:
        lgain = loudness_gain(loudness_db_lead, loudness_ref_db)
    else:
        lgain = np.ones(n)
    envelope = expression_envelope(times, speech, emotion)

    exc = f0_excursion_st(f0_hz, speech_mask, step)
    rises = f0_rises(exc, step)
    brow, brow_voice = brow_events(
        times, rises, speech, affect, affect_voice, rng, couplings.prosodic_events
    )
    pauses = [(a, b) for a, b, p in zip(starts, ends, names, strict=True) if p == "pau"]
    blink = blink_closure(
        times, rng, blink_rate_hz, np.array(pauses) if couplings.blinks_in_pauses else None
    )

    # Head: the emotion's posture, slow drift, pitch and yaw following F0 and energy (Busso
    # et al. 2007, canonical correlation about 0.7), a nod on each pitch accent.
    u = basis.u
    r = float(couplings.head_prosody)
    drift = np.stack([smooth_noise(rng, n, step, c) for c in (0.4, 0.3, 0.3, 0.4, 0.5, 0.5)])
    nod_times = np.asarray(stressed_centres, dtype=float) + 0.02
    moved_nods = rng.uniform(speech[0], speech[1], nod_times.size)
    if not couplings.prosodic_events:
        nod_times = np.sort(moved_nods)
    nods = sum((_bump(times, c, 0.07) for c in nod_times), np.zeros(n))
    smooth_k = max(1, int(round(0.1 / step)))
    kernel = np.ones(2 * smooth_k + 1) / (2 * smooth_k + 1)
    energy_db = np.where(speech_mask, np.maximum(loudness_db, loudness_db.max() - 30), 0.0)
    z_f0 = _standardised(exc)
    z_energy = _standardised(np.convolve(np.pad(energy_db, smooth_k, "edge"), kernel, "valid"))
    head_label = posture_head(emotion, envelope, u)

    def voice_part(energy: float) -> np.ndarray:
        part = np.zeros((n, 6))
        part[:, 4] = energy * np.deg2rad(PITCH_SD_DEG) * r * z_f0
        part[:, 5] = energy * np.deg2rad(YAW_SD_DEG) * r * z_energy
        if couplings.prosodic_events:
            part[:, 4] += energy * np.deg2rad(NOD_DEG) * nods
        return part

    energy = head_motion * float(np.exp(K_HEAD * np.clip(level, -2.5, 2.5)))
    free = np.sqrt(1 - r * r)
    head = head_label + voice_part(energy)
    head[:, 0] += energy * np.deg2rad(ROLL_SD_DEG) * drift[0]
    head[:, 1] += energy * 0.008 * drift[1]
    head[:, 2] += energy * 0.02 * u * drift[2]
    head[:, 3] += energy * 0.012 * u * drift[3]
    head[:, 4] += energy * np.deg2rad(PITCH_SD_DEG) * free * drift[4]
    head[:, 5] += energy * np.deg2rad(YAW_SD_DEG) * free * drift[5]
    if not couplings.prosodic_events:
        head[:, 4] += energy * np.deg2rad(NOD_DEG) * nods
    head_voice = head_label + voice_part(
        head_motion * float(np.exp(K_HEAD * np.clip(level_voice, -2.5, 2.5)))
    )
    limit = np.deg2rad(TURN_LIMIT_DEG)
    for pose in (head, head_voice):
        pose[:, 4:] = limit * np.tanh(pose[:, 4:] / limit)

    tracks = FaceTracks(phone_vis, float(articulation), lgain, affect, envelope, brow, blink,
                        head)  # fmt: skip
    landmarks, vis = compose(basis, expression_field(basis, emotion), tracks,
                             POINT_DEPTH * u)  # fmt: skip
    return FaceMotion(
        landmarks=landmarks,
        tracks=tracks,
        visemes=vis,
        expression=expression_of(envelope, affect),
        affect_voice=affect_voice,
        affect_unheard=affect_unheard,
        brow_voice=brow_voice,
        head_label=head_label,
        head_voice=head_voice,
    )
