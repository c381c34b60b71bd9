"""Per-emotion voice profiles of a corpus, measured with the project's own F0 and energy.

Each clip's measures come from its acoustic features (:mod:`talkinghead.acoustic`: the
``e`` column, natural-log frame energy, and the ``f0`` column, Hz with 0 unvoiced) and its
phone labels: median F0 over voiced frames (semitones re 100 Hz), F0 range (90th minus
10th percentile of the voiced frames' semitones), loudness (mean energy of the voiced
frames, dB) and speaking rate (phones per second of non-silent speech). The profile of
an emotion is the mean over its clips, beside its difference from neutral and the
direction the literature reports (Murray and Arnott 1993; Banse and Scherer 1996;
Juslin and Laukka 2003): anger, happiness, fear and surprise higher and wider in F0
than neutral; sadness lower, quieter and slower.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from talkinghead.acoustic import FEATURE_NAMES
from talkinghead.errors import InputError
from talkinghead.phonetic import Label

MEASURES = ("f0_st", "f0_range_st", "loudness_db", "rate_phones_s")

#: Expected sign of (emotion - neutral) per measure, where the literature is consistent.
EXPECTED: dict[str, dict[str, int]] = {
    "anger": {"f0_st": 1, "f0_range_st": 1},
    "happiness": {"f0_st": 1, "f0_range_st": 1},
    "fear": {"f0_st": 1, "f0_range_st": 1},
    "surprise": {"f0_st": 1, "f0_range_st": 1},
    "sadness": {"f0_st": -1, "loudness_db": -1, "rate_phones_s": -1},
}
_E, _F0 = FEATURE_NAMES.index("e"), FEATURE_NAMES.index("f0")
_DB_PER_NEPER = 10.0 / np.log(10.0)


def clip_voice(features: np.ndarray, labels: Sequence[Label], silence: str = "pau") -> dict:
    """The four :data:`MEASURES` of one clip from its ``(F, 40)`` features and phone labels."""
    features = np.asarray(features, dtype=float)
    if features.ndim != 2 or features.shape[1] != len(FEATURE_NAMES):
        raise InputError(f"features {features.shape}: expected (frames, {len(FEATURE_NAMES)})")
    f0 = features[:, _F0]
    voiced = f0 > 0
    if voiced.sum() < 2:
        raise InputError("clip_voice: fewer than two voiced frames")
    st = 12 * np.log2(f0[voiced] / 100.0)
    speech = [(a, b) for a, b, p in labels if p != silence]
    span = sum(b - a for a, b in speech)
    if span <= 0:
        raise InputError("clip_voice: the labels hold no speech")
    return {
        "f0_st": float(np.median(st)),
        "f0_range_st": float(np.percentile(st, 90) - np.percentile(st, 10)),
        "loudness_db": float(np.mean(features[voiced, _E]) * _DB_PER_NEPER),
        "rate_phones_s": len(speech) / span,
    }


def voice_profile(per_clip: pd.DataFrame) -> pd.DataFrame:
    """Rows per emotion: ``n_clips``, the mean and SD over clips of each measure, its
    difference from neutral, the expected direction (``+``, ``-`` or empty) and whether the
    measured difference has that sign. ``per_clip`` has ``emotion`` and :data:`MEASURES`."""
    if "neutral" not in set(per_clip["emotion"]):
        raise InputError("voice_profile: no neutral clips to compare with")
    means = per_clip.groupby("emotion")[list(MEASURES)].mean()
    sds = per_clip.groupby("emotion")[list(MEASURES)].std(ddof=1)
    rows = []
    for emotion in means.index:
        row = {"emotion": emotion, "n_clips": int((per_clip["emotion"] == emotion).sum())}
        for m in MEASURES:
            diff = float(means.loc[emotion, m] - means.loc["neutral", m])
            sign = EXPECTED.get(emotion, {}).get(m, 0)
            row |= {
                m: float(means.loc[emotion, m]),
                f"{m}_sd": float(sds.loc[emotion, m]),
                f"{m}_vs_neutral": diff,
                f"{m}_expected": {1: "+", -1: "-", 0: ""}[sign],
                f"{m}_holds": "" if not sign else ("yes" if np.sign(diff) == sign else "no"),
            }
        rows.append(row)
    order = {e: k for k, e in enumerate(["neutral", *EXPECTED, "disgust"])}
    return (
        pd.DataFrame(rows).sort_values("emotion", key=lambda s: s.map(order)).reset_index(drop=True)
    )


def corpus_profile(
    features: Mapping[str, np.ndarray],
    labels: Mapping[str, Sequence[Label]],
    emotions: Mapping[str, str],
    silence: str = "pau",
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(per-clip measures, per-emotion profile)`` of clips keyed alike in the three maps."""
    rows = []
    for clip, feats in features.items():
        try:
            rows.append({"clip": clip, "emotion": emotions[clip]}
                        | clip_voice(feats, labels[clip], silence))  # fmt: skip
        except InputError as err:
            raise InputError(f"{clip}: {err}") from None
    per_clip = pd.DataFrame(rows)
    return per_clip, voice_profile(per_clip)
