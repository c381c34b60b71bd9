"""User controls of the synthesized face: expression, upper/lower face, mouth, head motion,
blinks and an emotion override -- one place, shared by ``synthesize``, ``stream`` and ``serve``.

Where they act. Every control acts on the **codes** the acoustic network predicts (AAM units:
the AAM's S shape weights, then its appearance weights, each in standard deviations of its
component; :mod:`talkinghead.aam`), after the network and any resampling in time, before anything is
decoded or written (:meth:`Controller.process`). The video, the ``--codes`` and
``--landmarks`` tables and the live page are all decoded from these controlled codes, so they
agree. With every control neutral (:meth:`Controls.is_neutral`) the codes are returned
untouched (the same array), so the output is the network's, byte for byte; the workflow's
stimuli and Table 1 never pass controls.

For a code ``c``, the neutral code ``n`` (:class:`ControlData`) and the shape basis ``B``
(``(68*2, S)``: the AAM's orthonormal shape components times the square roots of their
eigenvalues), in this order:

1. the deviation ``d = c - n``; its shape part becomes a landmark displacement ``X = B d_s``
   in the model frame (pose removed);
2. ``X`` is split into its *rigid* part ``R``, the least-squares affine motion of the mean
   shape (the network predicts no pose, and the decoder places every frame with the training
   frames' mean pose, so what is left of head motion in the codes is the affine part: turning
   and nodding seen under weak perspective) and the rest ``N = X - R``;
3. ``X' = head * R + expression * (upper * N_upper + lower * N_lower)``, where ``N_upper``
   holds the brow, eye and nose points of ``N`` and ``N_lower`` the jaw and mouth points;
   ``d_s' = B^+ X'`` (least squares: the nearest code the model can represent);
   the appearance part is scaled by ``expression``;
4. the emotion override adds ``emotion_strength * (e - n)``, the chosen emotion's mean code
   ``e`` relative to the neutral one (speech movement stays; the expression shifts);
5. ``d_s' += mouth_open * m``: ``m`` opens the inner lips by one inter-ocular distance (IOD)
   of the mean shape (a negative offset closes them at most until they meet);
6. ``d_s' += blink(t) * blink_strength * g(t) * b``: ``b`` narrows the eyelid gap by one
   model-frame pixel, ``g(t)`` is the frame's gap, so strength 1 closes the eyes exactly;
   ``blink(t)`` in [0, 1] is the blink envelope (:class:`BlinkPlanner`). ``m`` and ``b`` are
   each the least-squares code of the motion asked for (the lips or the lids alone) through
   ``B`` -- the direction this model can show that moves the other points least -- scaled
   so that the gap changes by exactly the amount asked;
7. ``c' = n + d'``.

Data. ``n`` is the mean code of the training corpus's neutral clips when the model bundle
has a ``controls.npz`` (made at export from the training clips' codes and emotion labels:
:func:`corpus_control_data`, :func:`save_control_data`), else the
networks' own mean training code (``code_stats.mean`` of the checkpoint; every bundle has it).
The per-emotion means exist only in a bundle with ``controls.npz``; the emotion override
refuses a bundle without them in one line. ``B``, ``m`` and ``b`` come from the bundle's AAM.

Blinks (``blinks="natural"``) follow a renewal process of ``blink_rate`` blinks a minute
(gaps between due times of at least :data:`BLINK_REFRACTORY_S`, exponential above it;
seeded, so the same input gives the same blinks). A due blink waits for a pause -- at least
:data:`PAUSE_MIN_S` of audio below :data:`PAUSE_DBFS` (longer than a stop closure) -- since
speakers blink mostly in pauses; after :data:`BLINK_MAX_WAIT_S` without one it starts on a
frame with an open mouth. A blink never starts on, and (offline, where the frames ahead are
known) never overlaps, a *closed-mouth consonant*: a frame inside speech whose inner-lip
opening is below :data:`CLOSED_MOUTH_IOD` IOD. Streaming decides each frame when it comes
out, so there a closure that starts after the blink has begun cannot be avoided.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np

from talkinghead.errors import InputError

#: Frame-level pause detection: a frame whose audio (RMS over the analysis window) is below
#: this level relative to full scale is silent, dBFS.
PAUSE_DBFS = -40.0
#: A pause is at least this long (longer than the closure of a stop consonant), s.
PAUSE_MIN_S = 0.12
#: A due blink waits at most this long for a pause, s.
BLINK_MAX_WAIT_S = 3.0
#: Shortest gap between two blinks, s.
BLINK_REFRACTORY_S = 0.8
#: Blink envelope: closing, closed, opening, s (about 250 ms in all).
BLINK_PHASES_S = (0.07, 0.03, 0.15)
#: Inner-lip opening below which a frame inside speech is a closed-mouth consonant, in IOD.
CLOSED_MOUTH_IOD = 0.02
#: Landmarks of the upper face (brows, nose, eyes; iBUG 68 numbering from 0); the rest (jaw,
#: mouth) are the lower face.
UPPER_FACE = tuple(range(17, 48))
#: The eyelid points, upper and lower, paired (iBUG 68 from 0).
UPPER_LIDS, LOWER_LIDS = [37, 38, 43, 44], [41, 40, 47, 46]
BLINK_MODES = ("off", "natural")

#: name -> (neutral value, low, high, flag, meaning); the ranges are checked by
#: :meth:`Controls.check` and shown by the command line and the page.
RANGES = {
    "expression": (1.0, 0.0, 3.0, "--expression", "scale of the deviation from the neutral code"),
    "upper_face": (1.0, 0.0, 3.0, "--upper-face", "strength of brows, eyes and nose"),
    "lower_face": (1.0, 0.0, 3.0, "--lower-face", "strength of jaw and mouth"),
    "mouth_open": (0.0, -0.1, 0.3, "--mouth-open", "inner-lip opening added, in IOD"),
    "head_motion": (1.0, 0.0, 3.0, "--head-motion", "scale of the rigid (affine) motion"),
    "blink_rate": (20.0, 1.0, 60.0, "--blink-rate", "natural blinks a minute"),
    "blink_strength": (1.0, 0.0, 1.0, "--blink-strength", "eyelid closure of a blink"),
    "emotion_strength": (1.0, 0.0, 1.0, "--emotion-strength", "weight of the emotion override"),
}


@dataclass(frozen=True)
class Controls:
    """The user's settings; the defaults are neutral (the network's output unchanged)."""

    expression: float = 1.0
    upper_face: float = 1.0
    lower_face: float = 1.0
    mouth_open: float = 0.0
    head_motion: float = 1.0
    blinks: str = "off"
    blink_rate: float = 20.0
    blink_strength: float = 1.0
    emotion: str | None = None
    emotion_strength: float = 1.0
    seed: int = 0

    def check(self) -> Controls:
        """``self`` if every value is in range, else :class:`InputError` naming the flag."""
        for name, (_, low, high, flag, _) in RANGES.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise InputError(f"{flag} {value!r}: expected a number in [{low:g}, {high:g}]")
            if not (math.isfinite(value) and low <= value <= high):
                raise InputError(f"{flag} {value:g}: expected a number in [{low:g}, {high:g}]")
        if self.blinks not in BLINK_MODES:
            raise InputError(f"--blinks {self.blinks!r}: expected one of {', '.join(BLINK_MODES)}")
        if self.emotion is not None and (not isinstance(self.emotion, str) or not self.emotion):
            raise InputError(f"--emotion {self.emotion!r}: expected an emotion name")
        return self

    def is_neutral(self) -> bool:
        """Whether the controls leave the codes as the network made them."""
        scales = (self.expression, self.upper_face, self.lower_face, self.head_motion)
        return (
            all(v == 1.0 for v in scales)
            and self.mouth_open == 0.0
            and self.blinks == "off"
            and (self.emotion is None or self.emotion_strength == 0.0)
        )

    def updated(self, values: dict) -> Controls:
        """A copy with ``values`` (field name -> value) changed, checked; unknown names and
        wrong types are :class:`InputError`."""
        known = {f.name for f in fields(self)} - {"seed"}
        unknown = set(values) - known
        if unknown:
            raise InputError(f"unknown control(s): {', '.join(sorted(unknown))}")
        clean = {}
        for name, value in values.items():
            if name == "blinks":
                clean[name] = value
            elif name == "emotion":
                clean[name] = value if value not in ("", "none") else None
            elif isinstance(value, bool) or not isinstance(value, int | float):
                raise InputError(f"control {name}: {value!r} is not a number")
            else:  # (rounded: a slider's 0.1 + 0.2 steps are 0.3)
                clean[name] = round(float(value), 6) if math.isfinite(value) else float(value)
        return replace(self, **clean).check()


def add_arguments(parser, blinks: str = "off") -> None:
    """The control flags of ``synthesize``, ``stream`` and ``serve`` (an argparse parser);
    ``blinks``: the default of ``--blinks``."""
    group = parser.add_argument_group(
        "controls (defaults leave the network's output unchanged; see talkinghead.controls)"
    )
    for name, (neutral, low, high, flag, meaning) in RANGES.items():
        group.add_argument(
            flag,
            dest=name,
            type=float,
            default=neutral,
            metavar="X",
            help=f"{meaning}, {low:g}..{high:g} (default {neutral:g})",
        )
    group.add_argument(
        "--blinks",
        choices=BLINK_MODES,
        default=blinks,
        help=f"blinks added to the face: off (the network's eyes) or natural (in pauses, "
        f"never in a closed-mouth consonant); default {blinks}",
    )
    group.add_argument(
        "--emotion",
        metavar="NAME",
        help="blend in this emotion's mean code (needs a model bundle with controls.npz)",
    )


def from_args(args) -> Controls:
    """:class:`Controls` from parsed :func:`add_arguments` flags, checked."""
    values = {name: getattr(args, name) for name in RANGES}
    return Controls(blinks=args.blinks, emotion=args.emotion, **values).check()


# ------------------------------------------------------------------ data from the model


@dataclass
class ControlData:
    """What the controls need from a trained model (all from its own data)."""

    neutral: np.ndarray  # (D,) neutral code, AAM units
    basis: np.ndarray  # (136, S) shape basis B: components * sqrt(eigenvalues)
    basis_pinv: np.ndarray  # (S, 136)
    mean_shape: np.ndarray  # (68, 2) model frame
    iod: float  # inter-ocular distance of the mean shape, model-frame pixels
    mouth_code: np.ndarray  # (S,) shape code opening the inner lips by 1 IOD
    blink_code: np.ndarray  # (S,) shape code narrowing the eyelid gap by 1 model-frame pixel
    emotions: dict  # name -> (D,) mean code; empty without controls.npz
    source: str  # where ``neutral`` came from
    _maps: dict | None = None

    @property
    def n_shape(self) -> int:
        return self.basis.shape[1]

    def split_map(self, controls: Controls) -> np.ndarray:
        """The ``(S, S)`` matrix taking a shape deviation to its controlled one (steps 2-3)."""
        key = (controls.expression, controls.upper_face, controls.lower_face, controls.head_motion)
        self._maps = self._maps or {}
        if key not in self._maps:
            self._maps[key] = _split_matrix(self, *key)
        return self._maps[key]


def _affine_fields(mean_shape: np.ndarray) -> np.ndarray:
    """``(136, 6)`` displacement fields of the 6 affine motions of the mean shape."""
    centred = mean_shape - mean_shape.mean(axis=0)
    x, y = centred[:, 0], centred[:, 1]
    one, zero = np.ones_like(x), np.zeros_like(x)
    cols = []
    for gx, gy in ((one, zero), (zero, one), (x, zero), (y, zero), (zero, x), (zero, y)):
        cols.append(np.stack([gx, gy], axis=1).ravel())
    return np.stack(cols, axis=1)


def _split_matrix(data: ControlData, expression, upper, lower, head) -> np.ndarray:
    affine = _affine_fields(data.mean_shape)
    rigid = affine @ np.linalg.pinv(affine)  # projector onto the affine fields (136, 136)
    weight = np.full((68, 2), lower)
    weight[list(UPPER_FACE)] = upper
    nonrigid = np.diag(weight.ravel() * expression) @ (np.eye(136) - rigid)
    return data.basis_pinv @ (head * rigid + nonrigid) @ data.basis


def _lip_gap(points: np.ndarray) -> float:
    from talkinghead.landmarks import mouth_opening

    return float(mouth_opening(points))


def _lid_gap(points: np.ndarray) -> float:
    return float(np.mean(points[LOWER_LIDS, 1] - points[UPPER_LIDS, 1]))


def _calibrated(basis, basis_pinv, displacement, gap, change: float) -> np.ndarray:
    """The least-squares code of ``displacement`` (the direction that moves every other
    point least), scaled so that ``gap`` (linear in the points) changes by ``change``."""
    code = basis_pinv @ displacement.ravel()
    per_unit = gap((basis @ code).reshape(68, 2)) - gap(np.zeros((68, 2)))
    if abs(per_unit) < 1e-9:
        return np.zeros_like(code)  # the model cannot show it at all
    return code * (change / per_unit)


def control_data(face, code_mean: np.ndarray, extra: dict | None = None) -> ControlData:
    """:class:`ControlData` of an AAM ``face`` with the network's mean training code
    ``code_mean`` (``(D,)``), or the neutral and emotion means of ``extra`` (a loaded
    ``controls.npz``: :func:`load_control_data`)."""
    from talkinghead.landmarks import interocular_distance

    s0, comps, eig = face.shape_arrays()
    basis = (comps.reshape(len(eig), -1) * np.sqrt(eig)[:, None]).T  # (136, S)
    pinv = np.linalg.pinv(basis)
    iod = float(interocular_distance(s0))
    mouth = np.zeros((68, 2))
    mouth[[61, 62, 63], 1] = -0.5 * iod  # upper inner lip up, lower down: +1 IOD opening
    mouth[[67, 66, 65], 1] = 0.5 * iod
    blink = np.zeros((68, 2))
    for up, low in zip(UPPER_LIDS, LOWER_LIDS, strict=True):  # upper lids onto lower lids
        blink[up] = s0[low] - s0[up]
    emotions, source = {}, "the networks' mean training code (code_stats)"
    neutral = np.asarray(code_mean, np.float64)
    if extra is not None:
        neutral, source = extra["neutral"], "controls.npz (mean code of the neutral clips)"
        emotions = dict(zip(extra["emotions"], extra["emotion_codes"], strict=True))
    return ControlData(
        neutral=np.asarray(neutral, np.float64),
        basis=basis,
        basis_pinv=pinv,
        mean_shape=np.asarray(s0, np.float64),
        iod=iod,
        mouth_code=_calibrated(basis, pinv, mouth, _lip_gap, iod),
        blink_code=_calibrated(basis, pinv, blink, _lid_gap, -1.0),
        emotions={str(k): np.asarray(v, np.float64) for k, v in emotions.items()},
        source=source,
    )


def bundle_control_data(bundle, causal: bool = False) -> ControlData:
    """:class:`ControlData` of a loaded model bundle (its AAM, its network's code statistics
    and, if present, its ``controls.npz``)."""
    _, meta = bundle.network_for(causal)
    return control_data(bundle.aam, meta["code_stats"].mean, getattr(bundle, "controls", None))


def check_controls(bundle, controls: Controls, causal: bool = False) -> None:
    """Before any work: :class:`InputError` if ``controls`` cannot run on ``bundle`` (an
    emotion it has no data for)."""
    if not controls.is_neutral():
        Controller(bundle_control_data(bundle, causal), controls, bundle.fps)


CONTROLS_FORMAT = "talkinghead-controls"


def control_data_from_codes(codes: list[np.ndarray], emotions: list[str | None]) -> dict:
    """The data ``controls.npz`` holds, from the training corpus's code sequences (each
    ``(F, D)``) and each clip's emotion name (``None``: unlabelled): ``neutral`` ``(D,)`` (the
    mean code over the frames of clips labelled ``"neutral"``, else over all frames),
    ``emotions`` ``(E,)`` names and ``emotion_codes`` ``(E, D)`` each emotion's mean code over
    its clips' frames."""
    if not codes or len(codes) != len(emotions):
        raise InputError("control data: give one emotion name per code sequence")
    names = sorted({e for e in emotions if e is not None})
    means = []
    for name in names:
        frames = np.concatenate([c for c, e in zip(codes, emotions, strict=True) if e == name])
        means.append(frames.mean(axis=0))
    by_name = dict(zip(names, means, strict=True))
    everything = np.concatenate(codes).mean(axis=0)
    return {
        "neutral": np.asarray(by_name.get("neutral", everything), np.float64),
        "emotions": np.array(names),
        "emotion_codes": np.asarray(means, np.float64).reshape(len(names), everything.size),
    }


def corpus_control_data(code_paths, split: dict[str, str]) -> dict:
    """:func:`control_data_from_codes` of a corpus's training clips: ``code_paths`` the
    workflow's per-clip code files (``<clip>.npz``), ``split`` clip -> train/val/test; each
    clip's emotion from its SAVEE-style name (``n3`` -> ``neutral``, ``sa12`` -> ``sadness``).
    For the export step (``export_bundle(..., controls=...)``)."""
    from talkinghead.dataset import clip_of, load_codes
    from talkinghead.savee import EMOTIONS, parse_clip_id

    codes, emotions = [], []
    for path in code_paths:
        clip = clip_of(path)
        if split.get(clip) == "train":
            codes.append(load_codes(path))
            try:
                emotions.append(EMOTIONS[parse_clip_id(clip).emotion])
            except InputError:  # (a corpus without SAVEE names: no emotion labels)
                emotions.append(None)
    return control_data_from_codes(codes, emotions)


def save_control_data(path: str | os.PathLike, data: dict) -> Path:
    """Write ``controls.npz`` (arrays only; atomically)."""
    from talkinghead.io import atomic_output

    path = Path(path)
    with atomic_output(path, "controls file") as tmp, open(tmp, "wb") as f:
        np.savez(
            f,
            format=np.array(CONTROLS_FORMAT),
            neutral=np.asarray(data["neutral"], np.float64),
            emotions=np.asarray(data["emotions"], dtype=str),
            emotion_codes=np.asarray(data["emotion_codes"], np.float64),
        )
    return path


def load_control_data(path: str | os.PathLike, n_code: int) -> dict:
    """Read and check a ``controls.npz`` (no pickles); :class:`InputError` naming the file."""
    try:
        with np.load(path, allow_pickle=False) as npz:
            data = {k: npz[k] for k in ("format", "neutral", "emotions", "emotion_codes")}
    except (OSError, ValueError, KeyError) as exc:
        raise InputError(f"{path}: not a controls file ({exc})") from None
    if str(data["format"]) != CONTROLS_FORMAT:
        raise InputError(f"{path}: not a {CONTROLS_FORMAT} file")
    names, table = data["emotions"], data["emotion_codes"]
    if (
        data["neutral"].shape != (n_code,)
        or names.ndim != 1
        or table.shape != (len(names), n_code)
        or not (np.all(np.isfinite(table)) and np.all(np.isfinite(data["neutral"])))
    ):
        raise InputError(f"{path}: arrays of the wrong shape or non-finite for {n_code}-dim codes")
    return {"neutral": data["neutral"], "emotions": [str(n) for n in names], "emotion_codes": table}


# ------------------------------------------------------------------ audio level, blinks


def frame_levels_db(
    signal: np.ndarray,
    sr: int,
    n_frames: int,
    fps: float,
    window_s: float = 1 / 30,
    start: int = 0,
    offset: int = 0,
) -> np.ndarray:
    """RMS level in dBFS of the ``window_s`` window centred on each of ``n_frames`` frame
    centres (frames ``start..``), ``(n_frames,)``; ``signal`` begins at sample ``offset`` of
    the stream and is zero outside itself."""
    from talkinghead.acoustic import frame_signal
    from talkinghead.frames import frame_times

    n_win = max(1, int(round(window_s * sr)))
    times = frame_times(n_frames, fps, start) - offset / sr
    windows = frame_signal(np.asarray(signal, np.float64), sr, times, n_win)
    power = np.mean(windows**2, axis=1) if n_frames else np.zeros(0)
    return 10.0 * np.log10(np.maximum(power, 1e-12))


def _blink_envelope(fps: float) -> np.ndarray:
    close, hold, open_ = (max(1, int(round(s * fps))) for s in BLINK_PHASES_S)
    down = 0.5 - 0.5 * np.cos(np.pi * np.arange(1, close + 1) / close)
    up = 0.5 + 0.5 * np.cos(np.pi * np.arange(1, open_ + 1) / open_)
    return np.concatenate([down, np.ones(hold), up])


class BlinkPlanner:
    """Blink envelope frame by frame (see the module text): ``step(pause, closure, ahead)``
    for each frame in order, ``ahead`` (optional) the closure flags of the frames after it."""

    def __init__(self, rate_per_min: float, fps: float, seed: int = 0):
        self.fps = float(fps)
        self.rng = np.random.default_rng(seed)
        self.mean_gap = 60.0 / float(rate_per_min)
        self.envelope = _blink_envelope(self.fps)
        self.pause_frames = max(1, int(round(PAUSE_MIN_S * self.fps)))
        self.silent_run = 0
        self.frame = 0
        self.blink_at = None  # frame the current blink started on
        self.due = self._next_due(0.0)
        self.starts: list[int] = []

    def _next_due(self, after_s: float) -> float:
        extra = max(self.mean_gap - BLINK_REFRACTORY_S, 0.05)
        return after_s + BLINK_REFRACTORY_S + float(self.rng.exponential(extra))

    def step(self, pause: bool, closure: bool, ahead: np.ndarray | None = None) -> float:
        t = self.frame / self.fps
        self.silent_run = self.silent_run + 1 if pause else 0
        if self.blink_at is None and t >= self.due:
            in_pause = self.silent_run >= self.pause_frames
            overdue = t - self.due >= BLINK_MAX_WAIT_S
            clear = not closure and (ahead is None or not np.any(ahead[: len(self.envelope)]))
            if clear and (in_pause or (overdue and not pause)):
                self.blink_at = self.frame
                self.starts.append(self.frame)
        value = 0.0
        if self.blink_at is not None:
            k = self.frame - self.blink_at
            value = float(self.envelope[k])
            if k + 1 >= len(self.envelope):  # the next is due a gap after this one was due
                self.blink_at = None  # (so waiting for pauses does not lower the rate)
                self.due = max(self._next_due(self.due), t + BLINK_REFRACTORY_S)
        self.frame += 1
        return value


def _model_shapes(data: ControlData, codes: np.ndarray) -> np.ndarray:
    """``(n, 68, 2)`` shapes of codes ``(n, D)`` in the model frame (pose removed)."""
    codes = np.asarray(codes, np.float64)
    return data.mean_shape + (codes[:, : data.n_shape] @ data.basis.T).reshape(-1, 68, 2)


def mouth_opening_iod(data: ControlData, codes: np.ndarray) -> np.ndarray:
    """Inner-lip opening of each code ``(n, D)`` in IODs of the mean shape, ``(n,)``."""
    from talkinghead.landmarks import mouth_opening

    return mouth_opening(_model_shapes(data, codes)) / data.iod


def _lid_gaps(data: ControlData, codes: np.ndarray) -> np.ndarray:
    """Mean eyelid gap of each code, model-frame pixels, ``(n,)``."""
    shapes = _model_shapes(data, codes)
    return np.mean(shapes[:, LOWER_LIDS, 1] - shapes[:, UPPER_LIDS, 1], axis=1)


class Controller:
    """The controls applied to a stream of codes, frame by frame (state: the blinks).

    ``process(codes (n, D), levels_db (n,))`` returns the controlled codes of the next ``n``
    frames; ``lookahead=True`` (offline, all frames at once) lets blinks avoid closed-mouth
    consonants ahead of them too.
    """

    def __init__(self, data: ControlData, controls: Controls, fps: float):
        self.data, self.controls, self.fps = data, controls.check(), float(fps)
        self.neutral_controls = controls.is_neutral()
        if controls.emotion is not None and controls.emotion_strength > 0:
            if not data.emotions:
                raise InputError(
                    f"--emotion {controls.emotion}: this model bundle has no per-emotion codes "
                    "(no controls.npz); export the model again to use the emotion override"
                )
            if controls.emotion not in data.emotions:
                raise InputError(
                    f"--emotion {controls.emotion!r}: expected one of "
                    f"{', '.join(sorted(data.emotions))}"
                )
        self.planner = (
            BlinkPlanner(controls.blink_rate, self.fps, controls.seed)
            if controls.blinks == "natural"
            else None
        )

    def set_controls(self, controls: Controls) -> None:
        """Change the settings mid-stream (the blink clock carries on if blinks stay on)."""
        planner = self.planner
        self.__init__(self.data, controls, self.fps)
        if planner is not None and self.planner is not None:
            planner.mean_gap = self.planner.mean_gap
            self.planner = planner

    def closed_mouth(self, codes: np.ndarray) -> np.ndarray:
        """Inner-lip opening below :data:`CLOSED_MOUTH_IOD` IOD, per code ``(n,)`` bool."""
        return mouth_opening_iod(self.data, codes) < CLOSED_MOUTH_IOD

    def process(self, codes: np.ndarray, levels_db: np.ndarray, lookahead: bool = False):
        if self.neutral_controls:
            return codes
        c, d, s = self.controls, self.data, self.data.n_shape
        x = np.asarray(codes, np.float64)
        dev = x - d.neutral
        out = np.empty_like(dev)
        out[:, :s] = dev[:, :s] @ d.split_map(c).T
        out[:, s:] = c.expression * dev[:, s:]
        if c.emotion is not None and c.emotion_strength > 0:
            out += c.emotion_strength * (d.emotions[c.emotion] - d.neutral)
        if c.mouth_open != 0.0:  # (a negative offset closes the lips at most until they meet)
            opening = np.maximum(mouth_opening_iod(d, d.neutral + out), 0.0)
            out[:, :s] += np.maximum(c.mouth_open, -opening)[:, None] * d.mouth_code
        if self.planner is not None:
            pause = np.asarray(levels_db) < PAUSE_DBFS
            closure = self.closed_mouth(x) & ~pause
            env = np.empty(len(x))
            for i in range(len(x)):
                ahead = closure[i + 1 :] if lookahead else None
                env[i] = self.planner.step(bool(pause[i]), bool(closure[i]), ahead)
            gap = np.maximum(_lid_gaps(d, d.neutral + out), 0.0)  # closes what is open
            out[:, :s] += (c.blink_strength * env * gap)[:, None] * d.blink_code
        return (d.neutral + out).astype(np.asarray(codes).dtype)


def apply_controls(
    codes: np.ndarray,
    data: ControlData,
    controls: Controls | None,
    fps: float,
    levels_db: np.ndarray | None = None,
) -> np.ndarray:
    """Offline: the controlled codes of a whole sequence ``(F, D)`` at ``fps``; ``levels_db``
    (``(F,)``, :func:`frame_levels_db`) is needed for natural blinks. Neutral or ``None``
    controls return ``codes`` itself."""
    if controls is None or controls.is_neutral():
        return codes
    if levels_db is None:
        levels_db = np.zeros(len(codes))
    return Controller(data, controls, fps).process(codes, levels_db, lookahead=True)
