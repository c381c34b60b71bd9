"""A generated clip's face and its ground truth: the face motion :func:`clip_face` builds from
the clip's plan and what the face heard from the voice, the fields the generator stores for it
(:func:`face_truth`), and the face rebuilt from stored drivers or at other couplings
(:func:`rebuild_landmarks`, :func:`truth_at_couplings`) without rendering."""

from __future__ import annotations

import numpy as np

from talkinghead.frames import frame_times
from talkinghead.simulated import face as face_mod
from talkinghead.simulated import motion as motion_mod
from talkinghead.simulated.affect import (
    Couplings,
    affect_track,
    draw_drift,
    pseudo_accents,
)
from talkinghead.simulated.plan import ClipPlan

LOUDNESS_REF_DB = -33.0  # loudness (dBFS) at which the mouth opens by its viseme targets


def clip_face(
    plan: ClipPlan,
    basis: face_mod.FaceBasis,
    voice: dict,
    couplings: Couplings | None = None,
    *,
    mouth_lead_s: float = 0.04,
    blink_rate_hz: float = 0.3,
    head_motion: float = 1.0,
) -> motion_mod.FaceMotion:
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
    return motion_mod.face_motion(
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


def truth_tracks(truth) -> motion_mod.FaceTracks:
    """The face's drivers as ``GroundTruth/<spk>/<clip>.npz`` (``truth``, loaded) stores them."""
    return motion_mod.FaceTracks(
        phone_visemes=np.asarray(truth["phone_visemes"], dtype=float),
        articulation=float(truth["articulation"]),
        loudness_gain=np.asarray(truth["loudness_gain"], dtype=float),
        affect=np.asarray(truth["affect"], dtype=float),
        envelope=np.asarray(truth["expression_envelope"], dtype=float),
        brow=np.asarray(truth["brow_raise"], dtype=float),
        blink=np.asarray(truth["blink"], dtype=float),
        head=np.asarray(truth["head_pose"], dtype=float),
    )


def rebuild_landmarks(truth, tracks: motion_mod.FaceTracks | None = None, field=None) -> np.ndarray:
    """Landmarks ``(F, 68, 2)`` px from stored drivers (``tracks``: default the stored ones;
    ``field``: the expression at full intensity, default the clip's emotion's)."""
    basis = face_mod.face_basis(np.asarray(truth["neutral_shape"], dtype=float))
    if field is None:
        field = face_mod.expression_field(basis, str(truth["emotion"]))
    tracks = truth_tracks(truth) if tracks is None else tracks
    return motion_mod.compose(basis, field, tracks, np.asarray(truth["point_depth"]))[0]


def face_at_couplings(truth, plan: ClipPlan, couplings: Couplings) -> motion_mod.FaceMotion:
    """The clip's face at other ``couplings`` (e.g. another coupling), from its stored voice
    (with :func:`generate_clip`'s default mouth lead, blink rate and head motion, which the
    workflow keeps)."""
    basis = face_mod.face_basis(np.asarray(truth["neutral_shape"], dtype=float))
    return clip_face(plan, basis, {k: truth[k] for k in VOICE_FIELDS}, couplings)


def face_truth(motion: motion_mod.FaceMotion, couplings: Couplings) -> dict[str, np.ndarray]:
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
        "coupling": np.array(couplings.coupling),
        "head_prosody": np.array(couplings.head_prosody),
        "prosodic_events": np.array(couplings.prosodic_events),
        "loudness_jaw": np.array(couplings.loudness_jaw),
        "blinks_in_pauses": np.array(couplings.blinks_in_pauses),
    }


def truth_at_couplings(truth, plan: ClipPlan, couplings: Couplings) -> dict[str, np.ndarray]:
    """The clip's ground truth as the generator would write it at other ``couplings`` (the
    same voice; the face rebuilt by :func:`face_at_couplings`), without rendering."""
    return dict(truth) | face_truth(face_at_couplings(truth, plan, couplings), couplings)
