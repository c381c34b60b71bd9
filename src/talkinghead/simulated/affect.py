"""One affect state per utterance, shared by the voice and the face.

Each clip draws an affect level (standard normal: the utterance's position within
its emotion category, 0 = the category's typical intensity, +1 = one standard
deviation more intense). Over the utterance the state varies slowly and peaks on
the pitch accents (:func:`affect_track`). The *shared* track drives the voice (F0
level and range, loudness and vocal effort, speaking rate: :data:`AFFECT_VOICE`)
and, through the *coupling* (written rho in formulas, figures and the sweep's paths), the
face::

    face affect = coupling * shared + sqrt(1 - coupling**2) * independent

where ``independent`` is drawn the same way (its own level, drift and accent-like
peaks at random times) and never reaches the audio (:func:`mix_affect`).
Coupling 0 makes the face's affect independent of the voice; 1 makes them identical.
The default (:attr:`Couplings.coupling`, the one place it is written; the config's
``synthetic.affect.coupling`` and the ground truth's ``coupling`` are the same value) is the
order of the voice-face correlations in the literature (Busso et al. 2007; Yehia, Kuratate
and Vatikiotis-Bateson 2002), fixed in advance.

Within-category spreads (one unit of affect; :data:`AFFECT_VOICE`, kept beside the
emotion rules in :mod:`talkinghead.simulated.prosody`), approximate, from the literature:

- Banse and Scherer (1996, "Acoustic profiles in vocal emotion expression", JPSP
  70(3)): within-family variants (hot vs cold anger, elation vs happiness, panic vs
  anxiety, despair vs sadness) differ by several semitones of mean F0 and several
  dB of energy; one unit here is about half such a difference (1.5-2 semitones,
  2-3 dB) for the emotional categories;
- Juslin and Laukka (2003, "Communication of emotions in vocal expression and music
  performance", Psych. Bull. 129(5)): arousal dominates the vocal profile: more
  intense anger, happiness, fear and surprise are higher, wider, louder, faster and
  tenser; more intense sadness (and disgust) lower, quieter and slower. A unit of
  affect therefore pushes the voice further in its category's direction from
  neutral (the directions of :data:`talkinghead.simulated.prosody.EMOTION_RULES`);
  neutral speech varies less, as engagement (higher, louder, faster when positive).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import numpy as np

from talkinghead.errors import InputError
from talkinghead.simulated.prosody import smooth_noise

AFFECT_STEP_S = 0.01  # the drift's sampling step (s)
DRIFT_SD = 0.35  # slow within-utterance variation, in units of affect
DRIFT_CUTOFF_HZ = 0.5
ACCENT_PEAK = 0.6  # affect added at the centre of a pitch accent (units of affect)
ACCENT_WIDTH_S = 0.15  # Gaussian standard deviation of an accent's affect peak (s)


@dataclass(frozen=True)
class Couplings:
    """How the face follows the voice beyond the phones and the label.

    coupling: the coupling of :func:`mix_affect` in [0, 1]; head_prosody: correlation of
    head pitch and yaw with the F0 and energy contours in [0, 1] (Busso et al. 2007:
    canonical correlation about 0.7); prosodic_events: brow raises fall on F0 rises
    and nods on pitch accents (Cave et al. 1996; Graf et al. 2002), else the same
    numbers of events fall at random times; loudness_jaw: louder speech opens the
    jaw and lips wider (Schulman 1989); blinks_in_pauses: blinks fall preferentially
    in pauses (Nakano and Kitazawa 2010), else uniformly.

    The defaults here are the only place they are written: the config's ``synthetic.affect``
    keys are these fields by name, and a key left out takes its default (:meth:`from_config`).
    """

    coupling: float = 0.7
    head_prosody: float = 0.7
    prosodic_events: bool = True
    loudness_jaw: bool = True
    blinks_in_pauses: bool = True

    def __post_init__(self) -> None:
        for name in ("coupling", "head_prosody"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and 0.0 <= value <= 1.0):
                raise InputError(f"couplings.{name}={value!r}: must lie in [0, 1]")

    @classmethod
    def off(cls) -> Couplings:
        """Every prosody coupling switched off: the face follows only phones and label."""
        return cls(0.0, 0.0, False, False, False)

    @classmethod
    def from_config(cls, affect: dict | None) -> Couplings:
        """From the config's ``synthetic.affect`` section (missing keys: the defaults; an
        unknown key: :class:`InputError` naming it)."""
        affect = dict(affect or {})
        types = {f.name: type(getattr(cls(), f.name)) for f in fields(cls)}
        unknown = sorted(set(affect) - set(types))
        if unknown:
            raise InputError(
                f"synthetic.affect: unknown key(s) {', '.join(unknown)}; known: {', '.join(types)}"
            )
        return cls(**{k: types[k](v) for k, v in affect.items()})

    def as_config(self) -> dict:
        """The ``synthetic.affect`` section these couplings are (every key, in field order)."""
        return asdict(self)


def draw_drift(rng: np.random.Generator, duration_s: float) -> np.ndarray:
    """Slow unit-variance drift ``(n,)`` sampled every :data:`AFFECT_STEP_S` from 0 s."""
    n = int(np.ceil(duration_s / AFFECT_STEP_S)) + 2
    return smooth_noise(rng, n, AFFECT_STEP_S, DRIFT_CUTOFF_HZ)


def affect_track(
    times: np.ndarray, level: float, drift: np.ndarray, accents: np.ndarray
) -> np.ndarray:
    """Affect ``(n,)`` at ``times`` (s): the level, the slow drift (:func:`draw_drift`) and a
    peak of :data:`ACCENT_PEAK` on each accent centre in ``accents`` (s)."""
    times = np.asarray(times, dtype=float)
    grid = np.arange(drift.size) * AFFECT_STEP_S
    out = level + DRIFT_SD * np.interp(times, grid, drift)
    for c in np.asarray(accents, dtype=float):
        out = out + ACCENT_PEAK * np.exp(-0.5 * ((times - c) / ACCENT_WIDTH_S) ** 2)
    return out


def mix_affect(shared: np.ndarray, independent: np.ndarray, coupling: float) -> np.ndarray:
    """The face's affect: ``coupling * shared + sqrt(1 - coupling**2) * independent``."""
    if not 0.0 <= coupling <= 1.0:
        raise InputError(f"coupling={coupling!r}: must lie in [0, 1]")
    own = np.sqrt(1.0 - coupling * coupling)
    return coupling * np.asarray(shared) + own * np.asarray(independent)


def pseudo_accents(rng: np.random.Generator, n: int, speech: tuple[float, float]) -> np.ndarray:
    """``n`` accent-like times (s) uniform over the speech span: where the independent
    affect peaks (as many peaks as the voice has accents, at times the voice never marks)."""
    return np.sort(rng.uniform(speech[0], speech[1], size=int(n)))
