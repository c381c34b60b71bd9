"""The model bundle: what synthesis needs, as a folder of data only (paper section 2, Fig. 1).

A folder (``results/<corpus>/model/`` in the workflow) -- nothing in it can run code when
loaded -- holding

============== =============================================================================
``model.json`` ``{"format": "talkinghead-model-bundle", "version": 2, "network": "network.pt",
               "causal": "causal.pt" | null, "aam": "aam.npz", "sha256": {file: hex digest},
               "sample_rate": Hz, "fps": frames/s, "corpus": ..., "network_name": ...,
               "corr": ..., "acoustic": {...}, "n_shape": S, "n_appearance": A}``; sample rate
               and frame rate are the training corpus's; ``acoustic`` (bundles written since
               issue 17; optional) the networks' :class:`~talkinghead.acoustic_settings.
               AcousticSettings` (:meth:`~talkinghead.acoustic_settings.AcousticSettings.
               as_dict`); ``n_shape`` and ``n_appearance`` (since issue 29; optional) the
               code's split: its first S dims are the AAM's shape components, the next A its
               appearance components, as the networks' checkpoints record it
``network.pt`` the acoustic network (a :func:`talkinghead.training.save_checkpoint` file,
               read with ``torch.load(weights_only=True)``)
``causal.pt``  the causal acoustic network (layout of U/F layers), optional
``aam.npz``    the AAM (:func:`talkinghead.aam.save_model`: arrays and a JSON header)
``controls.npz`` optional, named by model.json ``"controls"`` (absent in older bundles): the
               neutral and per-emotion mean codes of the training corpus that the user
               controls use (:func:`talkinghead.controls.save_control_data`; arrays only)
============== =============================================================================

:func:`load_bundle` validates every manifest field by type and range (the header with
:func:`talkinghead.io.check_header`) and checks each file's SHA-256 before reading it, so a
damaged or swapped file is one error naming it. The code's split recorded in the manifest and
in each checkpoint's meta must be the AAM's; a bundle written before the split was recorded
(no ``n_shape`` in model.json, checkpoints without it) takes its own AAM's split, which is
exact, not a guess: the AAM file is the bundle's (checked by its SHA-256).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from talkinghead import aam as aam_module
from talkinghead.acoustic import FEATURE_DIM
from talkinghead.acoustic_settings import AcousticSettings
from talkinghead.audio import MAX_SAMPLE_RATE, MIN_SAMPLE_RATE
from talkinghead.errors import InputError
from talkinghead.io import atomic_output, check_header, file_header, write_text_atomic
from talkinghead.models import SequenceRegressor
from talkinghead.networks import parse_network
from talkinghead.pitch import F0_MAX_SR
from talkinghead.training import SPLIT_KEY, code_split, load_checkpoint, save_checkpoint

BUNDLE_FORMAT = "talkinghead-model-bundle"
BUNDLE_VERSION = 2
BUNDLE_MANIFEST = "model.json"
#: The files of a bundle, by manifest key.
BUNDLE_FILES = {"network": "network.pt", "causal": "causal.pt", "aam": "aam.npz"}
#: The optional file of the controls' data (model.json names it only when present).
CONTROLS_FILE = "controls.npz"

#: Environment variable naming the default bundle folder of the command line.
MODEL_ENV = "TALKINGHEAD_MODEL"
#: Default bundle folder, relative to the current directory.
DEFAULT_MODEL_DIR = Path("results") / "synthetic" / "model"
#: Sample rate assumed when neither the bundle nor the checkpoint records one.
DEFAULT_SAMPLE_RATE = 44100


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
    controls: dict | None = None  # controls.npz (talkinghead.controls.load_control_data)

    @property
    def n_shape(self) -> int:
        """Shape components of the code (its first ``n_shape`` dims; the rest appearance):
        model.json's record, checked against the AAM's by :func:`load_bundle`."""
        return int(self.manifest.get("n_shape", self.aam.n_shape))

    @property
    def n_appearance(self) -> int:
        """Appearance components of the code (its last ``n_appearance`` dims)."""
        return int(self.manifest.get("n_appearance", self.aam.n_appearance))

    @property
    def fps(self) -> float:
        """Frame rate (frames/s) the networks were trained at (the corpus's, from model.json)."""
        return float(self.manifest["fps"])

    @property
    def sample_rate(self) -> int:
        """Audio rate (Hz) the features of the training clips were computed at."""
        return recorded_sample_rate(self.network_meta, self.manifest)

    @property
    def settings(self) -> AcousticSettings:
        """The acoustic feature settings of the networks."""
        return feature_settings(self.network_meta)

    @property
    def features(self) -> dict:
        """:attr:`settings` as a dict (keyword arguments of the feature functions)."""
        return self.settings.as_dict()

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


def recorded_sample_rate(meta: dict, manifest: dict | None = None) -> int:
    """The audio rate (Hz) a network's features were computed at: the bundle manifest's, else
    the checkpoint meta's (its ``features`` or top level), else :data:`DEFAULT_SAMPLE_RATE`."""
    for source in (manifest or {}, meta.get("features") or {}, meta):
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


def feature_settings(meta: dict) -> AcousticSettings:
    """Acoustic feature settings of a network checkpoint's meta (its ``features`` dict; keys
    that are not settings are ignored)."""
    features = meta.get("features") or {}
    if not isinstance(features, dict):
        raise InputError(f"network metadata 'features' is {features!r}, expected a dict")
    return AcousticSettings.from_config(features, strict=False)


def _check_network(model: SequenceRegressor, meta: dict, where: str, causal: bool) -> None:
    if model.n_in != FEATURE_DIM:
        raise InputError(
            f"{where}: network takes {model.n_in} inputs, not the {FEATURE_DIM} "
            "acoustic features (a phoneme-input network cannot be driven by speech alone)"
        )
    kind = meta.get("input")
    if kind not in (None, "acoustic", "robust"):
        raise InputError(f"{where}: network input is {kind!r}, expected 'acoustic' or 'robust'")
    if causal and not model.causal:
        raise InputError(f"{where}: the causal network has layout {model.arch!r} (B layer)")
    for name, tensor in model.state_dict().items():
        if not torch.isfinite(tensor).all():
            raise InputError(
                f"{where}: weight {name!r} holds NaN or infinite values (a diverged or damaged "
                "network); export the model again"
            )
    fps = meta.get("fps")
    if fps is not None and (not _is_number(fps) or not 0 < fps <= 240):
        raise InputError(
            f"{where}: its metadata 'fps' is {fps!r}, expected a frame rate in (0, 240]"
        )


def _check_roles(folder: Path, manifest: dict, metas: dict[str, tuple]) -> None:
    """Each checkpoint against its role and the manifest: the network ``network_name`` names
    (its layout, input and seed), and the rates the features and frames were computed at."""
    name = manifest.get("network_name")
    if name:
        model, meta = metas["network"]
        inp, layout, seed = parse_network(name)
        recorded = (model.arch, meta.get("input", inp), meta.get("seed", seed))
        if recorded != (layout, inp, seed):
            raise InputError(
                f"model {folder}: {manifest['network']} holds a {recorded[0]} network (input "
                f"{recorded[1]}, seed {recorded[2]}), but model.json's 'network_name' is {name!r}: "
                "the file does not match its role; export the model again"
            )
    for key, (_model, meta) in metas.items():
        where = f"model {folder}: model.json"
        rate = (meta.get("features") or {}).get("sample_rate") or meta.get("sample_rate")
        if rate and int(rate) != int(manifest["sample_rate"]):
            raise InputError(
                f"{where} 'sample_rate' is {manifest['sample_rate']} Hz, but {manifest[key]} was "
                f"trained on features at {int(rate)} Hz (its metadata); export the model again"
            )
        fps = meta.get("fps")
        if fps and float(fps) != float(manifest["fps"]):
            raise InputError(
                f"{where} 'fps' is {manifest['fps']:g}, but {manifest[key]} was trained at "
                f"{float(fps):g} frames/s (its metadata); export the model again"
            )


def _check_split(folder: Path, manifest: dict, face: aam_module.FaceModel, metas: dict) -> None:
    """The code's split recorded by model.json and by each checkpoint (where they record it)
    against the AAM's (``face``)."""
    split = (face.n_shape, face.n_appearance)
    recorded = {"model.json": (manifest.get("n_shape"), manifest.get("n_appearance"))}
    for key, (model, meta) in metas.items():
        if SPLIT_KEY in meta:
            recorded[manifest[key]] = (meta[SPLIT_KEY], model.n_out - meta[SPLIT_KEY])
    for where, value in recorded.items():
        if value[0] is not None and tuple(value) != split:
            raise InputError(
                f"model {folder}: {where} records codes of {value[0]} shape + {value[1]} "
                f"appearance components, but its AAM has {split[0]} + {split[1]}; export the "
                "model again"
            )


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
    remedy = "export the model again"
    check_header(manifest, BUNDLE_FORMAT, BUNDLE_VERSION, f"model {where}", remedy)

    def bad(key, expected):
        raise InputError(f"model {where}: '{key}' is {manifest.get(key)!r}, expected {expected}")

    names = []
    for key, optional in (("network", False), ("aam", False), ("causal", True), ("controls", True)):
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
    for key in ("n_shape", "n_appearance"):
        value = manifest.get(key, 1)
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            bad(key, "a whole number of components >= 1")
    if ("n_shape" in manifest) != ("n_appearance" in manifest):
        raise InputError(f"model {where}: 'n_shape' and 'n_appearance' come together")
    if "acoustic" in manifest:
        if not isinstance(manifest["acoustic"], dict):
            bad("acoustic", "a dict of acoustic settings")
        try:
            AcousticSettings.from_config(manifest["acoustic"])
        except (InputError, TypeError) as exc:
            raise InputError(f"model {where}: 'acoustic': {exc}") from None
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
    metas = {"network": (network, network_meta)}
    causal = causal_meta = None
    if manifest.get("causal"):
        causal, causal_meta = load_checkpoint(_checked_file(folder, manifest, "causal"))
        _check_network(causal, causal_meta, str(folder / manifest["causal"]), causal=True)
        metas["causal"] = (causal, causal_meta)
    _check_roles(folder, manifest, metas)
    if causal is not None:
        if feature_settings(causal_meta) != feature_settings(network_meta):
            raise InputError(
                f"model {folder}: {manifest['causal']} and {manifest['network']} were trained on "
                "different acoustic feature settings (their metadata 'features'); export the "
                "model again"
            )
    face = aam_module.load_model(_checked_file(folder, manifest, "aam"))
    if face.n_code != network.n_out:
        raise InputError(
            f"model {folder}: the AAM has {face.n_code}-dim codes, the network predicts "
            f"{network.n_out}"
        )
    _check_split(folder, manifest, face, metas)
    controls = None
    if manifest.get("controls"):
        from talkinghead.controls import load_control_data

        controls = load_control_data(_checked_file(folder, manifest, "controls"), face.n_code)
    bundle = Bundle(folder, manifest, network, network_meta, face, causal, causal_meta, controls)
    settings = feature_settings(network_meta)
    if "acoustic" in manifest and AcousticSettings.from_config(manifest["acoustic"]) != settings:
        raise InputError(
            f"model {folder}: model.json's 'acoustic' settings differ from the network's; "
            "export the model again"
        )
    if settings.f0_max >= min(bundle.sample_rate, F0_MAX_SR) / 2:
        raise InputError(f"model {folder}: f0_max is not below the Nyquist rate")
    return bundle


def write_bundle(
    folder: str | os.PathLike,
    network: tuple[SequenceRegressor, dict],
    face: aam_module.FaceModel,
    causal: tuple[SequenceRegressor, dict] | None = None,
    controls: dict | None = None,
    **info,
) -> Path:
    """Write a bundle folder from in-memory models (tests, benchmarks): checkpoints, AAM,
    ``controls`` (optional: :func:`talkinghead.controls.control_data_from_codes`) and
    ``model.json`` (:func:`write_bundle_manifest`); ``info`` adds manifest keys (``corpus``,
    ``network_name``, ``corr``, ``sample_rate``, ``fps``, ``acoustic``; the last three default
    to the network meta's, else 44.1 kHz and 60 fps). Returns the folder."""
    folder = Path(folder)
    save_checkpoint(folder / BUNDLE_FILES["network"], *network)
    if causal is not None:
        save_checkpoint(folder / BUNDLE_FILES["causal"], *causal)
    aam_module.save_model(face, folder / BUNDLE_FILES["aam"])
    if controls is not None:
        from talkinghead.controls import save_control_data

        save_control_data(folder / CONTROLS_FILE, controls)
        info["has_controls"] = True
    info.setdefault("fps", float(network[1].get("fps") or 60.0))
    info.setdefault("sample_rate", recorded_sample_rate(network[1]))
    info.update(n_shape=face.n_shape, n_appearance=face.n_appearance)
    info.setdefault("acoustic", feature_settings(network[1]).as_dict())
    write_bundle_manifest(folder, causal is not None, **info)
    return folder


def export_bundle(
    folder: str | os.PathLike,
    network: str | os.PathLike,
    aam: str | os.PathLike,
    causal: str | os.PathLike | None = None,
    *,
    controls: str | os.PathLike | None = None,
    sample_rate: int,
    fps: float,
    **info,
) -> Path:
    """The workflow's export: copy a network checkpoint, the AAM model file and (optionally)
    the causal checkpoint into ``folder`` (each all or nothing), then write ``model.json``
    with the corpus's ``sample_rate`` and ``fps``, the network's acoustic settings, the code's
    split its checkpoint records (:func:`talkinghead.training.code_split`; a checkpoint
    without it raises :class:`InputError`) and ``info``; the bundle is loaded back as a check.
    Returns the manifest's path."""
    folder = Path(folder)
    meta = load_checkpoint(network)[1]
    n_shape, n_appearance = code_split(meta, f"checkpoint {network}")
    sources = {"network": network, "aam": aam, **({"causal": causal} if causal else {})}
    if controls:
        sources["controls"] = controls
        info["has_controls"] = True
    for key, source in sources.items():
        name = BUNDLE_FILES.get(key, CONTROLS_FILE)
        with atomic_output(folder / name, "model file") as tmp:
            shutil.copyfile(source, tmp)
    info.setdefault("acoustic", feature_settings(meta).as_dict())
    info.update(n_shape=n_shape, n_appearance=n_appearance)
    path = write_bundle_manifest(
        folder, causal is not None, sample_rate=sample_rate, fps=fps, **info
    )
    load_bundle(folder)
    return path


def write_bundle_manifest(
    folder: str | os.PathLike, has_causal: bool, has_controls: bool = False, **info
) -> Path:
    """Write ``model.json`` for a folder holding ``network.pt``, ``aam.npz`` (and, with
    ``has_causal``, ``causal.pt``; with ``has_controls``, ``controls.npz``, named by a
    ``"controls"`` key only then), with each file's SHA-256; ``info`` adds manifest keys and
    must give ``sample_rate``, ``fps``, ``n_shape`` and ``n_appearance``. The manifest is
    validated before it is written. Returns its path."""
    folder = Path(folder)
    missing = [k for k in ("sample_rate", "fps", "n_shape", "n_appearance") if k not in info]
    if missing:
        raise InputError(f"model {folder}: the manifest needs {', '.join(missing)}")
    files = {k: v for k, v in BUNDLE_FILES.items() if has_causal or k != "causal"}
    extra = {"controls": CONTROLS_FILE} if has_controls else {}
    files.update(extra)
    manifest = {
        **file_header(BUNDLE_FORMAT, BUNDLE_VERSION),
        **{key: files.get(key) for key in BUNDLE_FILES},
        **extra,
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
