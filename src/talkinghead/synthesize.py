"""The synthesis part on anyone's speech (paper section 2, Fig. 1): recording -> facial codes ->
talking-head video.

Pipeline, for a recording of any length, rate and channel count:

1. the audio is read as mono and resampled once to the rate the network was trained at
   (:attr:`Bundle.sample_rate`);
2. the 40-dim acoustic features of every video frame (:mod:`talkinghead.acoustic`) are computed
   in blocks of :data:`BLOCK_FRAMES` frames, each block from a stretch of signal holding the
   context its rows need (:func:`blockwise_features`), so memory does not grow with the input
   beyond the signal itself and the (small, 40 floats a frame) feature matrix;
3. the acoustic network maps the whole standardised feature sequence to standardised codes (a
   bidirectional network needs the whole utterance); the codes are mapped back to AAM units;
4. if another frame rate is asked for, the code sequence is resampled in time
   (:func:`resample_codes`: linear interpolation between the network's frame centres);
5. the AAM decodes the codes into frames lazily (:func:`talkinghead.aam.iter_decode`), and the
   frames are streamed to ffmpeg (:func:`talkinghead.video.write_video`) with the input audio,
   so no more than one frame is held at a time.

Model bundle. A folder (``results/<corpus>/model/`` in the workflow) of data only -- nothing in
it can run code when loaded -- holding

============== =============================================================================
``model.json`` ``{"format": "talkinghead-model-bundle", "version": 2, "network": "network.pt",
               "causal": "causal.pt" | null, "aam": "aam.npz", "sha256": {file: hex digest},
               "sample_rate": Hz, "fps": frames/s, "corpus": ..., "network_name": ...,
               "corr": ...}``; sample rate and frame rate are the training corpus's
``network.pt`` the acoustic network (a :func:`talkinghead.training.save_checkpoint` file,
               read with ``torch.load(weights_only=True)``)
``causal.pt``  the causal acoustic network (layout of U/F layers), optional
``aam.npz``    the AAM (:func:`talkinghead.aam.save_model`: arrays and a JSON header)
============== =============================================================================

:func:`load_bundle` validates every manifest field by type and range and checks each file's
SHA-256 before reading it, so a damaged or swapped file is one error naming it.

Exactness of the blocked features. MFCC and energy of a frame depend only on the samples of
its window and Δ/Δ² on the 4 frames either side, so blocks reproduce the whole-signal values
exactly. F0 (SPTK's SWIPE') at a frame depends on the samples within its largest analysis
window (``2 ** round(log2(8 * 16000 / f0_min))`` samples at 16 kHz, 128 ms for 60 Hz) plus one
5 ms F0 hop either side, provided the stretch of signal starts on the grid SWIPE' places its
windows on (:func:`f0_alignment`); blocks are cut that way, which makes the blocked F0 equal the
whole-signal F0 for the default settings (measured: swipe, 60-400 Hz; tested). Other F0 settings
(RAPT, a different ``f0_min``) may give slightly different F0 near block edges. The robust
feature set (``variant="robust"`` in the network's feature settings) computes the same local
rows in blocks and then carries one causal running normalisation
(:func:`feature_normaliser`) over the joined rows, block after block, as the streaming mode does
chunk after chunk.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import shutil
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from talkinghead import aam as aam_module
from talkinghead import acoustic
from talkinghead.audio import MAX_SAMPLE_RATE, MIN_SAMPLE_RATE, load_audio, to_mono
from talkinghead.errors import InputError
from talkinghead.io import atomic_output, check_writable, write_text_atomic
from talkinghead.models import SequenceRegressor
from talkinghead.training import load_checkpoint, save_checkpoint

BUNDLE_FORMAT = "talkinghead-model-bundle"
BUNDLE_VERSION = 2
BUNDLE_MANIFEST = "model.json"
#: The files of a bundle, by manifest key.
BUNDLE_FILES = {"network": "network.pt", "causal": "causal.pt", "aam": "aam.npz"}

#: Environment variable naming the default bundle folder of the command line.
MODEL_ENV = "TALKINGHEAD_MODEL"
#: Default bundle folder, relative to the current directory.
DEFAULT_MODEL_DIR = Path("results") / "synthetic" / "model"
#: Sample rate assumed when neither the bundle nor the checkpoint records one.
DEFAULT_SAMPLE_RATE = 44100
#: Input limits: the longest recording synthesized by default (the CLI's --max-duration), s,
#: and the largest sample magnitude a float recording may hold (+36 dB over full scale).
MAX_DURATION_S = 3600.0
MAX_ABS_SAMPLE = 64.0
#: Feature rows computed per block by :func:`blockwise_features` (20 s at 60 fps).
BLOCK_FRAMES = 1200
#: Extra samples of context (seconds) around what the F0 analysis needs, for the resampler.
RESAMPLER_MARGIN_S = 0.002

#: Acoustic settings :func:`talkinghead.acoustic.acoustic_features` accepts.
FEATURE_KEYS = (
    "window_s",
    "preemphasis",
    "n_filters",
    "n_ceps",
    "lifter",
    "delta_window",
    "f0_method",
    "f0_min",
    "f0_max",
    "f0_mode",
    "nfft",
    "variant",
)


# --------------------------------------------------------------------------------------
# The model bundle
# --------------------------------------------------------------------------------------


@dataclass
class Bundle:
    """A loaded model bundle: the acoustic network(s), their metadata and the AAM."""

    path: Path  # the bundle folder
    manifest: dict  # model.json
    network: SequenceRegressor  # the (best, usually bidirectional) acoustic network
    network_meta: dict  # its checkpoint meta (input_stats, code_stats as NormStats)
    aam: aam_module.FaceModel
    causal: SequenceRegressor | None = None  # the causal network, if the bundle has one
    causal_meta: dict | None = None

    @property
    def fps(self) -> float:
        """Frame rate (frames/s) the networks were trained at (the corpus's, from model.json)."""
        return float(self.manifest["fps"])

    @property
    def sample_rate(self) -> int:
        """Audio rate (Hz) the features of the training clips were computed at."""
        return _sample_rate(self.manifest, self.network_meta)

    @property
    def features(self) -> dict:
        """Keyword arguments of :func:`talkinghead.acoustic.acoustic_features` for this model."""
        return feature_settings(self.network_meta)

    def network_for(self, causal: bool = False) -> tuple[SequenceRegressor, dict]:
        """``(model, meta)`` of the bidirectional (default) or the causal network."""
        if not causal:
            return self.network, self.network_meta
        if self.causal is None:
            raise InputError(
                f"model bundle {self.path}: has no causal network (model.json 'causal' is null);"
                " enable train.causal in the workflow config and export the model again"
            )
        return self.causal, self.causal_meta


def default_model_dir() -> Path:
    """``$TALKINGHEAD_MODEL`` if set, else ``results/synthetic/model`` (relative to the cwd)."""
    env = os.environ.get(MODEL_ENV)
    return Path(env) if env else DEFAULT_MODEL_DIR


def _missing_bundle_hint() -> str:
    return (
        "make one with `make reproduce` or `snakemake --cores 2 results/synthetic/model/model.json`"
        f", or point --model / ${MODEL_ENV} at a model folder"
    )


def _sample_rate(manifest: dict, meta: dict) -> int:
    for source in (manifest, meta.get("features") or {}, meta):
        value = source.get("sample_rate") if isinstance(source, dict) else None
        if value:
            return int(value)
    return DEFAULT_SAMPLE_RATE


def check_sample_rate(sr, what: str = "sample rate") -> int:
    """``sr`` as an int if it is a whole number of Hz in
    [:data:`MIN_SAMPLE_RATE`, :data:`MAX_SAMPLE_RATE`], else :class:`InputError`."""
    if isinstance(sr, bool) or not isinstance(sr, int | np.integer | float) or sr != int(sr):
        raise InputError(f"{what} {sr!r}: expected a whole number of Hz")
    if not MIN_SAMPLE_RATE <= int(sr) <= MAX_SAMPLE_RATE:
        raise InputError(f"{what} {int(sr)} Hz: outside {MIN_SAMPLE_RATE}..{MAX_SAMPLE_RATE} Hz")
    return int(sr)


def feature_settings(meta: dict) -> dict:
    """Acoustic feature settings of a network checkpoint's meta (its ``features`` dict)."""
    features = meta.get("features") or {}
    if not isinstance(features, dict):
        raise InputError(f"network metadata 'features' is {features!r}, expected a dict")
    settings = {k: features[k] for k in FEATURE_KEYS if features.get(k) is not None}
    settings.setdefault("window_s", 1 / 30)
    return settings


def _check_network(model: SequenceRegressor, meta: dict, where: str, causal: bool) -> None:
    if model.n_in != acoustic.FEATURE_DIM:
        raise InputError(
            f"{where}: network takes {model.n_in} inputs, not the {acoustic.FEATURE_DIM} "
            "acoustic features (a phoneme-input network cannot be driven by speech alone)"
        )
    kind = meta.get("input")
    if kind not in (None, "acoustic", "robust"):
        raise InputError(f"{where}: network input is {kind!r}, expected 'acoustic' or 'robust'")
    if causal and not model.causal:
        raise InputError(f"{where}: the causal network has layout {model.arch!r} (B layer)")


def file_sha256(path: str | os.PathLike) -> str:
    """Hex SHA-256 of a file's bytes (read in 1 MiB pieces)."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _is_number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _check_manifest(manifest, where: Path) -> dict:
    """Validate every field of a ``model.json`` by type and range; :class:`InputError` naming
    the field otherwise. Returns the manifest."""
    if not isinstance(manifest, dict) or manifest.get("format") != BUNDLE_FORMAT:
        raise InputError(f"model {where}: not a {BUNDLE_FORMAT} manifest")
    if manifest.get("version") != BUNDLE_VERSION:
        raise InputError(
            f"model {where}: bundle version {manifest.get('version')!r}, this version of "
            f"talkinghead reads version {BUNDLE_VERSION}; export the model again"
        )

    def bad(key, expected):
        raise InputError(f"model {where}: '{key}' is {manifest.get(key)!r}, expected {expected}")

    names = []
    for key, optional in (("network", False), ("aam", False), ("causal", True)):
        value = manifest.get(key)
        if value is None and optional:
            continue
        if not isinstance(value, str) or not value or Path(value).name != value:
            bad(key, "the name of a file in the bundle folder")
        names.append(value)
    digests = manifest.get("sha256")
    if not isinstance(digests, dict):
        bad("sha256", "a dict of file name -> SHA-256")
    for name in names:
        value = digests.get(name)
        if not isinstance(value, str) or len(value) != 64 or set(value) - set("0123456789abcdef"):
            raise InputError(f"model {where}: 'sha256' has no valid SHA-256 for {name}")
    try:
        check_sample_rate(manifest.get("sample_rate"))
    except InputError:
        bad("sample_rate", f"a whole number of Hz in {MIN_SAMPLE_RATE}..{MAX_SAMPLE_RATE}")
    fps = manifest.get("fps")
    if not _is_number(fps) or not 0 < fps <= 240:
        bad("fps", "a frame rate in (0, 240]")
    for key in ("corpus", "network_name", "chosen_on"):
        if key in manifest and not isinstance(manifest[key], str):
            bad(key, "a string")
    corr = manifest.get("corr")
    if corr is not None and (not _is_number(corr) or not -1 <= corr <= 1):
        bad("corr", "null or a correlation in [-1, 1]")
    scores = manifest.get("validation_corr", {})
    if not isinstance(scores, dict) or not all(
        v is None or (_is_number(v) and -1 <= v <= 1) for v in scores.values()
    ):
        bad("validation_corr", "a dict of network name -> null or a correlation in [-1, 1]")
    return manifest


def _checked_file(folder: Path, manifest: dict, key: str) -> Path:
    """The bundle file ``manifest[key]``, its SHA-256 checked against the manifest."""
    path = folder / manifest[key]
    if not path.is_file():
        raise InputError(f"model {folder}: {path}: no such file (named by model.json '{key}')")
    if file_sha256(path) != manifest["sha256"][manifest[key]]:
        raise InputError(
            f"model {folder}: {path} is damaged or was replaced (its SHA-256 differs from "
            "model.json's); export the model again"
        )
    return path


def load_bundle(path: str | os.PathLike | None = None) -> Bundle:
    """Read and validate a model bundle folder (or its ``model.json``); default
    :func:`default_model_dir`. Every file's SHA-256 is checked against the manifest and no
    file can run code (checkpoints: ``weights_only``; the AAM: arrays only). A missing,
    damaged or incompatible bundle or file raises :class:`InputError` naming the path."""
    path = Path(path) if path is not None else default_model_dir()
    folder = path.parent if path.name == BUNDLE_MANIFEST and path.is_file() else path
    manifest_path = folder / BUNDLE_MANIFEST
    if not folder.exists():
        raise InputError(f"model {folder}: no such folder; {_missing_bundle_hint()}")
    if not manifest_path.is_file():
        raise InputError(
            f"model {folder}: no {BUNDLE_MANIFEST} (not a model bundle); {_missing_bundle_hint()}"
        )
    try:
        manifest = json.loads(manifest_path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"model {manifest_path}: unreadable or corrupt ({exc})") from exc
    _check_manifest(manifest, manifest_path)
    network, network_meta = load_checkpoint(_checked_file(folder, manifest, "network"))
    _check_network(network, network_meta, str(folder / manifest["network"]), causal=False)
    causal = causal_meta = None
    if manifest.get("causal"):
        causal, causal_meta = load_checkpoint(_checked_file(folder, manifest, "causal"))
        _check_network(causal, causal_meta, str(folder / manifest["causal"]), causal=True)
        if feature_settings(causal_meta) != feature_settings(network_meta) or causal_meta.get(
            "fps", 60.0
        ) != network_meta.get("fps", 60.0):
            raise InputError(
                f"model {folder}: the two networks use different feature settings or frame rates"
            )
    face = aam_module.load_model(_checked_file(folder, manifest, "aam"))
    if face.n_code != network.n_out:
        raise InputError(
            f"model {folder}: the AAM has {face.n_code}-dim codes, the network predicts "
            f"{network.n_out}"
        )
    bundle = Bundle(folder, manifest, network, network_meta, face, causal, causal_meta)
    acoustic_check = feature_settings(network_meta)
    if acoustic_check.get("f0_max", 400.0) >= min(bundle.sample_rate, acoustic.F0_MAX_SR) / 2:
        raise InputError(f"model {folder}: f0_max is not below the Nyquist rate")
    return bundle


def write_bundle(
    folder: str | os.PathLike,
    network: tuple[SequenceRegressor, dict],
    face: aam_module.FaceModel,
    causal: tuple[SequenceRegressor, dict] | None = None,
    **info,
) -> Path:
    """Write a bundle folder from in-memory models (tests, benchmarks): checkpoints, AAM and
    ``model.json`` (:func:`write_bundle_manifest`); ``info`` adds manifest keys (``corpus``,
    ``network_name``, ``corr``, ``sample_rate``, ``fps``; the last two default to the network
    meta's, else 44.1 kHz and 60 fps). Returns the folder."""
    folder = Path(folder)
    save_checkpoint(folder / BUNDLE_FILES["network"], *network)
    if causal is not None:
        save_checkpoint(folder / BUNDLE_FILES["causal"], *causal)
    aam_module.save_model(face, folder / BUNDLE_FILES["aam"])
    info.setdefault("fps", float(network[1].get("fps") or 60.0))
    info.setdefault("sample_rate", _sample_rate({}, network[1]))
    write_bundle_manifest(folder, causal is not None, **info)
    return folder


def export_bundle(
    folder: str | os.PathLike,
    network: str | os.PathLike,
    aam: str | os.PathLike,
    causal: str | os.PathLike | None = None,
    *,
    sample_rate: int,
    fps: float,
    **info,
) -> Path:
    """The workflow's export: copy a network checkpoint, the AAM model file and (optionally)
    the causal checkpoint into ``folder`` (each all or nothing), then write ``model.json``
    with the corpus's ``sample_rate`` and ``fps`` and ``info``; the bundle is loaded back as a
    check. Returns the manifest's path."""
    folder = Path(folder)
    sources = {"network": network, "aam": aam, **({"causal": causal} if causal else {})}
    for key, source in sources.items():
        with atomic_output(folder / BUNDLE_FILES[key], "model file") as tmp:
            shutil.copyfile(source, tmp)
    path = write_bundle_manifest(
        folder, causal is not None, sample_rate=sample_rate, fps=fps, **info
    )
    load_bundle(folder)
    return path


def write_bundle_manifest(folder: str | os.PathLike, has_causal: bool, **info) -> Path:
    """Write ``model.json`` for a folder holding ``network.pt``, ``aam.npz`` (and, with
    ``has_causal``, ``causal.pt``), with each file's SHA-256; ``info`` adds manifest keys and
    must give ``sample_rate`` and ``fps``. The manifest is validated before it is written.
    Returns its path."""
    folder = Path(folder)
    files = {k: v for k, v in BUNDLE_FILES.items() if has_causal or k != "causal"}
    manifest = {
        "format": BUNDLE_FORMAT,
        "version": BUNDLE_VERSION,
        **{key: files.get(key) for key in BUNDLE_FILES},
        "sha256": {name: file_sha256(folder / name) for name in files.values()},
        "corpus": "",
        "network_name": "",
        "corr": None,
        **info,
    }
    path = folder / BUNDLE_MANIFEST
    _check_manifest(json.loads(json.dumps(manifest)), path)
    write_text_atomic(path, json.dumps(manifest, indent=1))
    return path


# --------------------------------------------------------------------------------------
# Features in blocks with context
# --------------------------------------------------------------------------------------


def _f0_window(sr: int, settings: dict) -> int:
    """Largest SWIPE' window in samples at the F0 analysis rate."""
    f0_sr = acoustic.f0_analysis_rate(sr, settings.get("f0_method", "swipe"))
    return int(2 ** round(math.log2(8.0 * f0_sr / float(settings.get("f0_min", 60.0)))))


def f0_context_s(sr: int, settings: dict) -> float:
    """Seconds of signal either side of a frame centre its F0 depends on: the largest SWIPE'
    window, one F0 hop and a resampler margin (133 ms at 60 Hz)."""
    f0_sr = acoustic.f0_analysis_rate(sr, settings.get("f0_method", "swipe"))
    return _f0_window(sr, settings) / f0_sr + acoustic.F0_HOP_S + RESAMPLER_MARGIN_S


def f0_alignment(sr: int, settings: dict) -> int:
    """Stretches of signal must start at a multiple of this many samples (at ``sr``) for F0 to
    equal the whole-signal analysis: the F0 hop and half the largest SWIPE' window on the F0
    analysis grid, and a whole step of the polyphase resampler to 16 kHz."""
    f0_sr = acoustic.f0_analysis_rate(sr, settings.get("f0_method", "swipe"))
    hop = max(1, int(round(acoustic.F0_HOP_S * f0_sr)))
    grid = math.lcm(hop, _f0_window(sr, settings) // 2)
    if f0_sr == sr:
        return grid
    g = math.gcd(int(sr), f0_sr)
    up, down = f0_sr // g, int(sr) // g
    return down * grid // math.gcd(grid, up)


@dataclass
class FeatureContext:
    """What a block of feature rows needs around it, in samples and frames at ``sr``."""

    sr: int
    fps: float
    settings: dict
    n_win: int = 0
    rows: int = 0  # feature rows either side a row's deltas need (lookahead_frames)
    f0_samples: int = 0  # samples either side of a frame centre its F0 needs
    align: int = 1  # segment starts are multiples of this

    def __post_init__(self):
        window_s = float(self.settings.get("window_s", 1 / 30))
        self.n_win = acoustic.window_length(self.sr, window_s)
        self.rows = acoustic.lookahead_frames(int(self.settings.get("delta_window", 2)))
        self.f0_samples = int(math.ceil(f0_context_s(self.sr, self.settings) * self.sr))
        self.align = f0_alignment(self.sr, self.settings)

    def window_start(self, frame: int) -> int:
        """First sample of frame ``frame``'s analysis window (may be negative)."""
        t = (frame + 0.5) / self.fps
        return int(math.floor(t * self.sr - self.n_win / 2 + 0.5 + 1e-6))

    def centre(self, frame: int) -> float:
        return (frame + 0.5) / self.fps * self.sr

    def segment_start(self, first: int) -> int:
        """Aligned first sample of a stretch that gives exact rows from frame ``first`` on."""
        need = min(
            self.window_start(max(first - self.rows, 0)), self.centre(first) - self.f0_samples
        )
        return max(0, int(math.floor(need / self.align)) * self.align)

    def samples_needed(self, last: int, exact_f0: bool = True) -> int:
        """Samples (from 0) that must exist for rows up to frame ``last`` to be final."""
        need = self.window_start(last + self.rows) + self.n_win
        if exact_f0:
            need = max(need, int(math.ceil(self.centre(last) + self.f0_samples)))
        return need


def segment_features(
    segment: np.ndarray,
    seg_start: int,
    first: int,
    last: int,
    n_frames: int | None,
    ctx: FeatureContext,
    include_f0: bool = True,
) -> np.ndarray:
    """Rows ``first..last`` (inclusive) of the features of a signal, from the stretch
    ``segment`` that starts at sample ``seg_start`` of it. ``n_frames``: the signal's total
    frame count when ``segment`` reaches its end (edge rows replicated there, as offline),
    else None. ``(last - first + 1, 40)`` float32 (F0 column 0 with ``include_f0=False``)."""
    lo = max(0, first - ctx.rows)
    hi = last + ctx.rows if n_frames is None else min(n_frames - 1, last + ctx.rows)
    times = (np.arange(lo, hi + 1, dtype=np.float64) + 0.5) / ctx.fps - seg_start / ctx.sr
    seg = segment
    if seg.size < ctx.n_win:  # shorter than one window (only at the very end): zero-pad
        seg = np.concatenate([seg, np.zeros(ctx.n_win - seg.size, seg.dtype)])
    rows = acoustic.acoustic_features(
        seg, ctx.sr, times, include_f0=include_f0, normalise=False, **ctx.settings
    )
    return rows[first - lo : last - lo + 1]


def feature_normaliser(settings: dict, fps: float) -> Callable[[np.ndarray], np.ndarray] | None:
    """The causal running normalisation the settings' feature set applies to joined local rows
    (:class:`talkinghead.acoustic.RunningNorm` for the robust set, a fresh state), or None."""
    if settings.get("variant", "paper") != "robust":
        return None
    return acoustic.RunningNorm(fps)


def blockwise_features(
    signal: np.ndarray,
    sr: int,
    n_frames: int,
    fps: float,
    settings: dict,
    block_frames: int = BLOCK_FRAMES,
    progress: Callable[[int], None] | None = None,
) -> np.ndarray:
    """:func:`talkinghead.acoustic.acoustic_features` of frames ``0..n_frames-1`` computed in
    blocks of ``block_frames`` rows, each from the stretch of signal its rows need: ``(F, 40)``
    float32 (the robust set normalised over the whole sequence, :func:`feature_normaliser`).
    ``progress(rows_done)`` is called after each block."""
    ctx = FeatureContext(int(sr), float(fps), dict(settings))
    norm = feature_normaliser(ctx.settings, ctx.fps)
    out = np.empty((n_frames, acoustic.FEATURE_DIM), np.float32)
    for first in range(0, n_frames, block_frames):
        last = min(first + block_frames, n_frames) - 1
        start = ctx.segment_start(first)
        end = signal.size if last + ctx.rows >= n_frames - 1 else ctx.samples_needed(last)
        final = end >= signal.size
        seg = signal[start : min(end, signal.size)]
        rows = segment_features(seg, start, first, last, n_frames if final else None, ctx)
        out[first : last + 1] = rows if norm is None else norm(rows)
        if progress is not None:
            progress(last + 1)
    return out


# --------------------------------------------------------------------------------------
# Codes
# --------------------------------------------------------------------------------------


def run_network(model: SequenceRegressor, meta: dict, features: np.ndarray) -> np.ndarray:
    """Codes ``(F, 16)`` float32 in AAM units from raw features ``(F, 40)`` (whole sequence)."""
    x = meta["input_stats"].apply(features)
    model.eval()
    with torch.inference_mode():
        param = next(model.parameters())
        y = model(torch.as_tensor(x, dtype=param.dtype).unsqueeze(0)).squeeze(0).numpy()
    return meta["code_stats"].invert(y).astype(np.float32)


def frame_times(n_frames: int, fps: float) -> np.ndarray:
    """Frame centres ``(i + 0.5) / fps`` in seconds, ``(F,)``."""
    return (np.arange(n_frames, dtype=np.float64) + 0.5) / float(fps)


def resample_codes(codes: np.ndarray, fps_in: float, fps_out: float, n_out: int) -> np.ndarray:
    """Codes at ``fps_out``: each output frame centre ``(j + 0.5) / fps_out`` gets the linear
    interpolation of the two input frames around it (the first/last code beyond the ends).
    ``(n_out, D)`` float32."""
    codes = np.asarray(codes, dtype=np.float64)
    if fps_in == fps_out and n_out == len(codes):
        return codes.astype(np.float32)
    t_in, t_out = frame_times(len(codes), fps_in), frame_times(n_out, fps_out)
    out = np.empty((n_out, codes.shape[1]), np.float32)
    for d in range(codes.shape[1]):
        out[:, d] = np.interp(t_out, t_in, codes[:, d])
    return out


def _pad_to_window(signal: np.ndarray, sr: int, settings: dict) -> np.ndarray:
    n_win = acoustic.window_length(sr, float(settings.get("window_s", 1 / 30)))
    if signal.size >= n_win:
        return signal
    return np.concatenate([signal, np.zeros(n_win - signal.size, np.float32)])


def predict_codes(
    bundle: Bundle,
    signal: np.ndarray,
    sr: int,
    *,
    causal: bool = False,
    progress: Callable[[int], None] | None = None,
    timings: dict | None = None,
) -> np.ndarray:
    """Codes ``(F, 16)`` at the network's frame rate for mono ``signal`` at ``sr`` (resampled
    to the bundle's rate if needed); F = frames whose start lies inside the signal."""
    from talkinghead.audio import resample

    if sr != bundle.sample_rate:
        signal, sr = resample(signal, sr, bundle.sample_rate), bundle.sample_rate
    model, meta = bundle.network_for(causal)
    settings = feature_settings(meta)
    n_frames = max(1, acoustic.n_frames_for(signal.size, sr, bundle.fps))
    signal = _pad_to_window(np.asarray(signal, np.float32), sr, settings)
    t0 = time.perf_counter()
    features = blockwise_features(signal, sr, n_frames, bundle.fps, settings, progress=progress)
    t1 = time.perf_counter()
    codes = run_network(model, meta, features)
    if timings is not None:
        timings["features"] = t1 - t0
        timings["network"] = time.perf_counter() - t1
    return codes


# --------------------------------------------------------------------------------------
# Output files
# --------------------------------------------------------------------------------------


def code_names(face: aam_module.FaceModel | None = None, n_shape: int = 8, n_app: int = 8):
    """Column names of a code: ``p1..p8`` (shape), ``a1..a8`` (appearance)."""
    if face is not None:
        n_shape, n_app = face.n_shape, face.n_appearance
    return [f"p{i}" for i in range(1, n_shape + 1)] + [f"a{i}" for i in range(1, n_app + 1)]


def _check_table_path(path: Path, what: str) -> str:
    suffix = path.suffix.lower()
    if suffix not in (".csv", ".npz"):
        raise InputError(f"{what} file {path}: use a .csv or .npz name")
    return suffix


def write_codes(
    path: str | os.PathLike,
    codes: np.ndarray,
    fps: float,
    names: list[str] | None = None,
) -> Path:
    """Write the code sequence with time stamps. CSV: header ``frame,time,p1..p8,a1..a8``, one
    row a frame; NPZ: ``codes`` (F, 16) float32, ``times`` (F,) s, ``fps``, ``names``."""
    path = Path(path)
    suffix = _check_table_path(path, "codes")
    codes = np.asarray(codes, np.float32)
    names = names or code_names(
        n_shape=codes.shape[1] // 2, n_app=codes.shape[1] - codes.shape[1] // 2
    )
    times = frame_times(len(codes), fps)
    with atomic_output(path, "codes file") as tmp:
        if suffix == ".npz":
            with open(tmp, "wb") as f:
                np.savez(f, codes=codes, times=times, fps=np.float64(fps), names=np.array(names))
        else:
            with open(tmp, "w", newline="") as f:
                writer = csv.writer(f)
                writer.writerow(["frame", "time", *names])
                for i, row in enumerate(codes):
                    writer.writerow([i, f"{times[i]:.6f}", *(f"{v:.6g}" for v in row)])
    return path


def write_landmarks(
    path: str | os.PathLike, landmarks: np.ndarray, fps: float, frame_size: tuple[int, int]
) -> Path:
    """Write 68-point landmarks per frame (x, y pixels, 0-based, in a frame of ``frame_size``
    (H, W)). CSV: ``frame,time,x0,y0,...,x67,y67``; NPZ: ``landmarks`` (F, 68, 2) float32,
    ``times``, ``fps``, ``frame_size`` (H, W)."""
    path = Path(path)
    suffix = _check_table_path(path, "landmarks")
    landmarks = np.asarray(landmarks, np.float32)
    times = frame_times(len(landmarks), fps)
    with atomic_output(path, "landmarks file") as tmp:
        if suffix == ".npz":
            with open(tmp, "wb") as f:
                np.savez(
                    f,
                    landmarks=landmarks,
                    times=times,
                    fps=np.float64(fps),
                    frame_size=np.array(frame_size, np.int64),
                )
        else:
            header = ["frame", "time"]
            header += [f"{c}{k}" for k in range(landmarks.shape[1]) for c in "xy"]
            with open(tmp, "w", newline="") as f:
                writer = csv.writer(f)
                writer.writerow(header)
                for i, pts in enumerate(landmarks):
                    writer.writerow([i, f"{times[i]:.6f}", *(f"{v:.3f}" for v in pts.ravel())])
    return path


def read_codes(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """``(codes (F, D), times (F,))`` from a file written by :func:`write_codes`."""
    path = Path(path)
    if path.suffix.lower() == ".npz":
        with np.load(path) as data:
            return data["codes"], data["times"]
    table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return table[:, 2:].astype(np.float32), table[:, 1]


# --------------------------------------------------------------------------------------
# Progress and the whole command
# --------------------------------------------------------------------------------------


class Progress:
    """A one-line progress bar on a stream (stderr), drawn only when it is a terminal."""

    def __init__(self, label: str, total: int, stream=None, enabled: bool | None = None):
        self.stream = stream if stream is not None else sys.stderr
        isatty = getattr(self.stream, "isatty", lambda: False)()
        self.enabled = isatty if enabled is None else enabled
        self.label, self.total, self.last_draw, self.done = label, max(int(total), 1), 0.0, 0

    def update(self, done: int) -> None:
        self.done = done
        now = time.perf_counter()
        if not self.enabled or (now - self.last_draw < 0.1 and done < self.total):
            return
        self.last_draw = now
        frac = min(done / self.total, 1.0)
        bar = "#" * int(30 * frac)
        self.stream.write(f"\r{self.label:<10} [{bar:<30}] {100 * frac:5.1f}% {done}/{self.total}")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.update(self.total)
            self.stream.write("\n")
            self.stream.flush()


def _timed(frames: Iterable[np.ndarray], spent: list[float], progress: Progress | None):
    """Yield from ``frames``, adding the time spent producing them to ``spent[0]``."""
    iterator = iter(frames)
    count = 0
    while True:
        t0 = time.perf_counter()
        try:
            frame = next(iterator)
        except StopIteration:
            spent[0] += time.perf_counter() - t0
            return
        spent[0] += time.perf_counter() - t0
        count += 1
        if progress is not None:
            progress.update(count)
        yield frame


def parse_size(text: str) -> tuple[int, int]:
    """``"WxH"`` -> ``(H, W)`` (even, 16..4096 pixels), as the decoder's ``frame_size``."""
    try:
        w_text, h_text = text.lower().split("x")
        width, height = int(w_text), int(h_text)
    except ValueError:
        raise InputError(f"size {text!r}: expected WIDTHxHEIGHT, e.g. 320x256") from None
    if not (16 <= width <= 4096 and 16 <= height <= 4096) or width % 2 or height % 2:
        raise InputError(f"size {text!r}: width and height must be even, 16..4096 pixels")
    return height, width


@dataclass
class SynthesisResult:
    """What :func:`synthesize` made: the codes at the output rate and where things went."""

    codes: np.ndarray  # (F, 16) at fps
    fps: float
    frame_size: tuple[int, int]  # (H, W)
    duration_s: float  # of the input audio
    outputs: dict = field(default_factory=dict)  # "video"/"codes"/"landmarks" -> Path
    timings: dict = field(default_factory=dict)  # seconds: load, features, network, decode, encode

    @property
    def n_frames(self) -> int:
        return len(self.codes)


def _streams_without_audio(path: str | os.PathLike) -> bool:
    """True when ffmpeg sees media streams in the file but none of them is audio."""
    import subprocess

    from talkinghead.audio import ffmpeg_exe

    try:
        proc = subprocess.run(
            [ffmpeg_exe(), "-hide_banner", "-nostdin", "-i", str(path)],
            capture_output=True,
            timeout=30,
        )
    except (OSError, subprocess.SubprocessError):
        return False
    text = proc.stderr.decode(errors="replace")
    return "Stream #" in text and "Audio:" not in text


def check_signal(signal: np.ndarray, sr: int, where: str, max_duration_s: float | None) -> None:
    """Refuse audio that cannot be speech: NaN or infinite samples, magnitudes above
    :data:`MAX_ABS_SAMPLE`, more than ``max_duration_s`` seconds, a rate outside the limits."""
    check_sample_rate(sr, f"{where}: sample rate")
    if max_duration_s is not None and signal.size / sr > max_duration_s:
        raise InputError(
            f"{where}: {signal.size / sr:.1f} s of audio exceeds the limit of {max_duration_s:g} s"
        )
    if signal.size == 0:
        return
    low, high = float(signal.min()), float(signal.max())  # (NaN propagates; no copies)
    if not (math.isfinite(low) and math.isfinite(high)):
        raise InputError(f"{where}: the audio holds NaN or infinite samples")
    peak = max(-low, high)
    if peak > MAX_ABS_SAMPLE:
        raise InputError(
            f"{where}: sample values up to {peak:.3g}, far outside [-1, 1] (limit "
            f"{MAX_ABS_SAMPLE:g}); not a recording"
        )


def load_speech(
    path: str | os.PathLike,
    sr: int,
    *,
    max_duration_s: float | None = MAX_DURATION_S,
    allow_truncated: bool = False,
) -> np.ndarray:
    """Mono float32 speech of any readable file at ``sr`` Hz; no audio / silence-only files are
    fine, an empty, unreadable, truncated (unless ``allow_truncated``), too long or
    non-finite one raises :class:`InputError` (:func:`check_signal`)."""
    try:
        signal, _ = load_audio(  # (the file's own rate is checked from its header)
            path, sr=sr, max_duration_s=max_duration_s, allow_truncated=allow_truncated
        )
    except InputError as exc:
        if _streams_without_audio(path):
            raise InputError(f"{path}: the file has no audio track (only video)") from exc
        raise
    signal = to_mono(signal)
    check_signal(signal, sr, str(path), max_duration_s)
    return signal


def synthesize(
    audio: str | os.PathLike | tuple[np.ndarray, int],
    bundle: Bundle,
    *,
    video: str | os.PathLike | None = None,
    fps: float | None = None,
    frame_size: tuple[int, int] | None = None,
    codes_path: str | os.PathLike | None = None,
    landmarks_path: str | os.PathLike | None = None,
    causal: bool = False,
    progress: bool | None = None,
    stream=None,
    max_duration_s: float | None = MAX_DURATION_S,
    allow_truncated: bool = False,
) -> SynthesisResult:
    """Turn a recording (a file, or ``(signal, sr)``) into codes and, if asked, an MP4/AVI
    talking head with the input's sound, a code table and a landmark table.

    ``fps``: output frame rate (default: the network's; others resample the codes in time).
    ``frame_size``: ``(H, W)`` of the video and landmarks (default: the AAM's training size).
    ``progress``: draw progress bars on ``stream`` (stderr); ``None``: only on a terminal.
    ``max_duration_s``: refuse longer recordings (:func:`check_signal`); ``allow_truncated``:
    accept a WAV/FLAC shorter than its header says (:func:`talkinghead.audio.load_audio`).
    The outputs are checked writable before any work; every output is
    written all or nothing (:func:`talkinghead.io.atomic_output`): a failure leaves none.
    """
    timings: dict = {}
    t0 = time.perf_counter()
    wanted = {"video": video, "codes": codes_path, "landmarks": landmarks_path}
    wanted = {k: Path(v) for k, v in wanted.items() if v is not None}
    check_outputs(wanted)
    if isinstance(audio, tuple):
        signal, sr = audio
        signal = to_mono(np.asarray(signal, np.float32))
        if signal.size == 0:
            raise InputError("the audio is empty")
        check_signal(signal, sr, "the audio", max_duration_s)
        if sr != bundle.sample_rate:
            from talkinghead.audio import resample

            signal = resample(signal, int(sr), bundle.sample_rate)
    else:
        signal = load_speech(
            audio,
            bundle.sample_rate,
            max_duration_s=max_duration_s,
            allow_truncated=allow_truncated,
        )
    sr = bundle.sample_rate
    timings["load"] = time.perf_counter() - t0
    out_fps = float(fps) if fps is not None else bundle.fps
    if not (0 < out_fps <= 240):
        raise InputError(f"fps={fps!r}: expected a frame rate in (0, 240]")
    size = tuple(frame_size) if frame_size is not None else tuple(bundle.aam.frame_size)
    n_net = max(1, acoustic.n_frames_for(signal.size, sr, bundle.fps))
    bar = Progress("features", n_net, stream, progress)
    codes = predict_codes(bundle, signal, sr, causal=causal, progress=bar.update, timings=timings)
    bar.close()
    n_out = max(1, acoustic.n_frames_for(signal.size, sr, out_fps))
    codes = resample_codes(codes, bundle.fps, out_fps, n_out)
    result = SynthesisResult(codes, out_fps, size, signal.size / sr, timings=timings)
    with all_or_nothing(wanted) as tmp:  # the outputs appear together, or none does
        if "codes" in tmp:
            write_codes(tmp["codes"], codes, out_fps, code_names(bundle.aam))
        if "landmarks" in tmp:
            shapes = aam_module.decode_landmarks(bundle.aam, codes, frame_size=size)
            write_landmarks(tmp["landmarks"], shapes, out_fps, size)
        if "video" in tmp:
            from talkinghead.video import write_video

            spent = [0.0]
            bar = Progress("video", n_out, stream, progress)
            # straight into the encoder's pixel format when it can take it: no colour conversion
            even = size[0] % 2 == 0 and size[1] % 2 == 0
            mp4 = wanted["video"].suffix.lower() == ".mp4"
            pixel_format = "yuv420p" if even and mp4 else "rgb24"
            frames = aam_module.iter_decode(
                bundle.aam, codes, frame_size=size, pixel_format=pixel_format
            )
            t1 = time.perf_counter()
            write_video(
                tmp["video"],
                _timed(frames, spent, bar),
                out_fps,
                audio=(signal, sr),
                quality="fast",
            )
            bar.close()
            timings["decode"] = spent[0]
            timings["encode"] = time.perf_counter() - t1 - spent[0]
    result.outputs.update(wanted)
    timings["total"] = time.perf_counter() - t0
    return result


def check_outputs(paths: dict) -> None:
    """Before any work: every output (name -> path) can be written, and no two are the same
    file; :class:`InputError` naming the first that cannot."""
    seen: dict = {}
    for name, path in paths.items():
        check_writable(path, f"{name} file")
        key = os.path.abspath(path)
        if key in seen:
            raise InputError(f"{path}: given as both the {seen[key]} and the {name} file")
        seen[key] = name


@contextmanager
def all_or_nothing(paths: dict):
    """Yield name -> temporary path for each output (name -> path); when the block ends
    without an error all are renamed into place, else all are removed
    (:func:`talkinghead.io.atomic_output`)."""
    with ExitStack() as stack:
        yield {
            name: stack.enter_context(atomic_output(path, f"{name} file"))
            for name, path in paths.items()
        }


def iter_chunks(signal: np.ndarray, chunk: int) -> Iterator[np.ndarray]:
    """Consecutive pieces of ``chunk`` samples (the last may be shorter)."""
    for start in range(0, signal.size, chunk):
        yield signal[start : start + chunk]
