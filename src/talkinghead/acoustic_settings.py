"""The acoustic feature settings: one frozen record of every setting of the 40-dim features.

:class:`AcousticSettings` is the one place the settings and their defaults live. The features
(:func:`talkinghead.acoustic.acoustic_features`, :func:`talkinghead.acoustic.mfcc_energy`), the
blockwise and streaming feature code (:mod:`talkinghead.blockwise`), a network checkpoint's
``features`` meta and the model bundle's manifest (:mod:`talkinghead.bundle`) all read it; the
workflow config's ``acoustic:`` section (plus ``frames: window_s``) maps onto it with
:meth:`AcousticSettings.from_config`, and :meth:`AcousticSettings.as_dict` gives the plain
dict stored in checkpoints and manifests (and the keyword arguments of the feature functions).

=================  =========  ==========================================================
field              default    meaning
=================  =========  ==========================================================
``window_s``       1/30       analysis window, s (paper: 33.3 ms)
``preemphasis``    0.97       pre-emphasis coefficient
``n_filters``      20         mel channels
``n_ceps``         12         cepstra c1..c12 (the 40-dim layout needs 12)
``lifter``         22         cepstral lifter (HTK's CEPLIFTER)
``delta_window``   2          Δ and Δ² regression window, frames
``f0_method``      "swipe"    SPTK F0 tracker: "swipe" (SWIPE') or "rapt"
``f0_min``         60.0       lowest F0 searched, Hz
``f0_max``         400.0      highest F0 searched, Hz
``f0_mode``        "raw"      "raw" (Hz, 0 unvoiced) or "log_interp"
``nfft``           None       FFT length (None: next power of two >= the window)
``variant``        "paper"    "paper" or "robust" (the recording-path-robust set); the
                              network input decides it (:data:`talkinghead.networks.INPUTS`)
=================  =========  ==========================================================
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields, replace

from talkinghead.errors import InputError


@dataclass(frozen=True)
class AcousticSettings:
    """Settings of the acoustic features (module docstring for the fields and defaults)."""

    window_s: float = 1 / 30
    preemphasis: float = 0.97
    n_filters: int = 20
    n_ceps: int = 12
    lifter: int = 22
    delta_window: int = 2
    f0_method: str = "swipe"
    f0_min: float = 60.0
    f0_max: float = 400.0
    f0_mode: str = "raw"
    nfft: int | None = None
    variant: str = "paper"

    @classmethod
    def keys(cls) -> tuple[str, ...]:
        """The field names, in order."""
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_config(cls, config: Mapping | None = None, *, strict: bool = True, **overrides):
        """Settings from a mapping (the config's ``acoustic:`` section, with ``window_s``; a
        checkpoint's ``features`` meta; a manifest's ``acoustic``) and keyword ``overrides``.
        Missing keys and ``None`` values take the defaults. ``strict``: an unknown key raises
        :class:`InputError` (else it is ignored: metadata may hold other keys)."""
        given = {**(dict(config) if config is not None else {}), **overrides}
        if not isinstance(config, Mapping | None):
            raise InputError(f"acoustic settings {config!r}: expected a mapping")
        known = cls.keys()
        unknown = sorted(str(k) for k in given if k not in known)
        if strict and unknown:
            raise InputError(
                f"acoustic settings: unknown key(s) {', '.join(unknown)}; known: {', '.join(known)}"
            )
        return cls(**{k: v for k, v in given.items() if k in known and v is not None})

    @classmethod
    def coerce(cls, settings: AcousticSettings | Mapping | None) -> AcousticSettings:
        """``settings`` itself, or :meth:`from_config` of a mapping (``None``: the defaults)."""
        if isinstance(settings, cls):
            return settings
        return cls.from_config(settings)

    def as_dict(self) -> dict:
        """Every field as a plain dict (JSON-serialisable): the form stored in checkpoints
        and manifests, and the keyword arguments of the feature functions."""
        return asdict(self)

    def replace(self, **changes) -> AcousticSettings:
        """A copy with ``changes`` (unknown names raise :class:`InputError`)."""
        AcousticSettings.from_config(changes)  # unknown names: one InputError line
        return replace(self, **changes)

    @property
    def robust(self) -> bool:
        """Whether this is the recording-path-robust feature set."""
        return self.variant == "robust"

    def f0_kwargs(self) -> dict:
        """Keyword arguments of :func:`talkinghead.pitch.f0_track` for these settings."""
        return {"method": self.f0_method, "f0_min": self.f0_min, "f0_max": self.f0_max}


#: The defaults (the paper's settings and HTK's).
DEFAULT_SETTINGS = AcousticSettings()
