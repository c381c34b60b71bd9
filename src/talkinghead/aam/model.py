"""The AAM's model type :class:`FaceModel`: its arrays, its file format and its reference
texture, the shape model's projections and the pose of landmarks (no fitting here).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from talkinghead.aam.geometry import apply_similarity, delaunay, invert_similarity, similarity_align
from talkinghead.errors import InputError
from talkinghead.landmarks import N_POINTS

FORMAT_NAME = "talkinghead-aam"
FORMAT_VERSION = 2  # 2: arrays in an .npz (1 was a pickle)

#: Defaults of the model and the encoder (the workflow config exposes them).
DEFAULTS: dict[str, Any] = {
    "n_shape": 8,
    "n_appearance": 8,
    "scales": (0.5, 1.0),
    "diagonal": None,
    "max_iters": None,  # None: 20 per coarse scale, 12 at the finest
    "fail_threshold": None,  # None: the model's threshold learned at build time
    "max_shape_std": 6.0,
    "detector_frames": 200,
    "batch_size": 100,  # faces per incremental step of the AAM build
    "working_components": 100,  # appearance components kept between the build's steps
}


@dataclass
class FaceModel:
    """A built AAM with everything needed to encode and decode frames, as plain arrays.

    The shape model is the final scale's (pose removed); the texture model has one entry per
    scale of ``scales`` (coarse to fine), each in its own reference frame. Points are ``(x, y)``
    pixels. ``aam`` is menpofit's :class:`HolisticAAM` the arrays were taken from, on a model
    built in this process only (:func:`stock_fitter` needs it); it is never saved.
    """

    frame_size: tuple[int, int]  # (H, W) of the training frames
    mean_pose: np.ndarray  # (4,) similarity (a, b, tx, ty): model mean shape -> frame
    background: np.ndarray  # (H, W, 3) uint8 mean of the training frames outside the face
    box_to_shape: np.ndarray  # (3,) face-box -> initial shape: centre offset (dx, dy), size
    fail_threshold: float  # fit error above which a frame counts as lost
    variance: dict  # fraction of variance kept: {"shape": ..., "appearance": ...}
    scales: tuple[float, ...]  # pyramid scales, ascending, ending with 1.0
    shape_mean: np.ndarray  # (68, 2) mean shape (model frame, pose removed)
    shape_components: np.ndarray  # (S, 68, 2) orthonormal shape components
    shape_eigenvalues: np.ndarray  # (S,)
    triangles: np.ndarray  # (T, 3) int64 triangulation of the 68 points
    texture_points: list  # per scale: (68, 2) the reference shape in the reference frame
    texture_masks: list  # per scale: (Hr, Wr) bool, the face pixels of the reference frame
    texture_means: list  # per scale: (N, C) float32 mean texture in [0, 1] (N = mask pixels)
    texture_components: list  # per scale: (K, N, C) orthonormal texture components
    texture_eigenvalues: list  # per scale: (K,)
    info: dict = field(default_factory=dict)  # build facts: n_frames, detector rate, errors
    plate: np.ndarray | None = None  # (H, W, 3) uint8: the training frame nearest the mean
    plate_shape: np.ndarray | None = None  # (68, 2) (x, y): its landmarks
    aam: Any = field(default=None, repr=False, compare=False)  # menpofit's, fresh builds only
    #: derived arrays of the fitter and the decoder, built on first use (not saved; a copy made
    #: with :func:`dataclasses.replace` starts with an empty one)
    cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def n_shape(self) -> int:
        return int(len(self.shape_eigenvalues))

    @property
    def n_appearance(self) -> int:
        return int(len(self.texture_eigenvalues[-1]))

    @property
    def n_code(self) -> int:
        return self.n_shape + self.n_appearance

    def shape_arrays(self):
        return self.shape_mean, self.shape_components, self.shape_eigenvalues

    @property
    def mean_shape(self) -> np.ndarray:
        """``(68, 2)`` mean shape of the shape model (model frame, pose removed)."""
        return self.shape_mean


def menpofit_arrays(aam) -> dict:
    """The :class:`FaceModel` fields of a (trimmed) menpofit :class:`HolisticAAM`: the final
    scale's shape model and every scale's texture model as plain arrays, ``(x, y)`` points.
    The one place menpofit's objects are turned into what the model keeps and saves."""
    pca = aam.shape_models[-1].model
    n_shape = int(pca.n_active_components)
    comps = pca.components[:n_shape].reshape(-1, N_POINTS, 2)[..., ::-1]
    out = {
        "scales": tuple(float(s) for s in aam.scales),
        "shape_mean": pca.mean().points[:, ::-1].astype(float),
        "shape_components": np.ascontiguousarray(comps, dtype=float),
        "shape_eigenvalues": np.asarray(pca.eigenvalues[:n_shape], dtype=float),
        "texture_points": [],
        "texture_masks": [],
        "texture_means": [],
        "texture_components": [],
        "texture_eigenvalues": [],
    }
    for am in aam.appearance_models:
        template = am.mean()
        mask = np.asarray(template.mask.mask, dtype=bool)
        n_channels, n_pix = template.pixels.shape[0], int(mask.sum())
        k = int(am.n_active_components)
        components = am.components[:k].reshape(k, n_channels, n_pix).transpose(0, 2, 1)
        out["texture_points"].append(template.landmarks["source"].points[:, ::-1].astype(float))
        out["texture_masks"].append(mask)
        out["texture_means"].append(template.pixels[:, mask].T.astype(np.float32))
        out["texture_components"].append(np.ascontiguousarray(components))
        out["texture_eigenvalues"].append(np.asarray(am.eigenvalues[:k], dtype=float))
    source = aam.appearance_models[-1].mean().landmarks["source"]
    tri = getattr(source, "trilist", None)
    if tri is None:
        tri = delaunay(source.points[:, ::-1])
    out["triangles"] = np.asarray(tri, dtype=np.int64)
    return out


def as_menpo_image(frame: np.ndarray, shape: np.ndarray | None = None, group: str = "PTS"):
    from menpo.image import Image
    from menpo.shape import PointCloud

    pixels = np.ascontiguousarray(np.moveaxis(frame, -1, 0), dtype=np.float32) / np.float32(255)
    image = Image(pixels, copy=False)
    if shape is not None:
        image.landmarks[group] = PointCloud(np.asarray(shape, dtype=float)[:, ::-1].copy())
    return image


def reference_texture(model: FaceModel, j: int):
    """The texture model of scale ``j`` in its reference frame: ``(ref_points (68, 2), mask
    (Hr, Wr) bool, pixels (N, 2) x, y of the mask, mean (N, C) float32 in [0, 1], components
    (K, N, C), eigenvalues (K,))`` -- all the decoder needs, without the fitter's operators."""
    mask = model.texture_masks[j]
    ys, xs = np.nonzero(mask)
    pixels = np.stack([xs, ys], axis=1).astype(float)
    return (
        model.texture_points[j],
        mask,
        pixels,
        model.texture_means[j],
        model.texture_components[j],
        model.texture_eigenvalues[j],
    )


def pose_of_landmarks(model: FaceModel, shapes: np.ndarray) -> np.ndarray:
    """Similarity ``(F, 4)`` ``(a, b, tx, ty)`` taking the model's mean shape onto each shape."""
    shapes = np.asarray(shapes, dtype=float).reshape(-1, N_POINTS, 2)
    mean = model.mean_shape
    return np.array([similarity_align(mean, s) for s in shapes])


def shape_from_box(model: FaceModel, box: np.ndarray) -> np.ndarray:
    """Initial ``(68, 2)`` shape for a detector box ``(x, y, w, h)``: the mean-pose mean shape
    moved and scaled into the box by the relation learned at build time."""
    x, y, w, h = np.asarray(box, dtype=float)
    dx, dy, size = model.box_to_shape
    shape = apply_similarity(model.mean_pose, model.mean_shape)
    centre = shape.mean(axis=0)
    radius = np.sqrt(np.mean(np.sum((shape - centre) ** 2, axis=1)))
    target = np.array([x + w / 2 + dx * w, y + h / 2 + dy * w])
    return target + (shape - centre) * (size * w / radius)


def project_shape(model: FaceModel, shape: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Closest model shape: ``(pose (4,), weights (n_shape,))`` raw (not std) weights."""
    s0, comps, _ = model.shape_arrays()
    pose = similarity_align(s0, shape)
    local = apply_similarity(invert_similarity(pose), shape)
    weights = np.tensordot(comps, local - s0, axes=([1, 2], [0, 1]))
    return pose, weights


def model_shape(model: FaceModel, pose: np.ndarray, weights: np.ndarray) -> np.ndarray:
    s0, comps, _ = model.shape_arrays()
    return apply_similarity(pose, s0 + np.tensordot(weights, comps, axes=1))


#: FaceModel fields written by :func:`save_model`: arrays (and lists of arrays) go to the
#: ``.npz`` as arrays, everything else (numbers, tuples, dicts) to its JSON header. Adding a
#: field to the model and its name here is all a new saved field needs.
_SAVED_FIELDS = (
    "frame_size",
    "mean_pose",
    "background",
    "plate",
    "plate_shape",
    "box_to_shape",
    "fail_threshold",
    "variance",
    "info",
    "scales",
    "shape_mean",
    "shape_components",
    "shape_eigenvalues",
    "triangles",
    "texture_points",
    "texture_masks",
    "texture_means",
    "texture_components",
    "texture_eigenvalues",
)
_HEADER = "__header__"


def save_model(model: FaceModel, path: str | os.PathLike) -> None:
    """Write the model as data only: an ``.npz`` of its arrays with a JSON header (format,
    version, the scalar fields), readable with ``allow_pickle=False``; all or nothing."""
    import json

    from talkinghead.io import file_header, plain_value, write_npz

    arrays, scalars, lists = {}, {}, {}
    for name in _SAVED_FIELDS:
        value = getattr(model, name)
        if isinstance(value, np.ndarray):
            arrays[name] = value
        elif isinstance(value, list | tuple) and value and isinstance(value[0], np.ndarray):
            lists[name] = len(value)
            arrays.update({f"{name}.{i}": v for i, v in enumerate(value)})
        else:
            scalars[name] = plain_value(value, f"AAM model field {name}")
    header = file_header(FORMAT_NAME, FORMAT_VERSION, lists=lists, **scalars)
    write_npz(path, {_HEADER: np.array(json.dumps(header)), **arrays}, compress=False)


def load_model(path: str | os.PathLike) -> FaceModel:
    """Read a model written by :func:`save_model` (no code can run: ``allow_pickle=False``).

    Raises :class:`InputError` naming the file if it is missing, not a model file, corrupt,
    inconsistent, or of another format version (rebuild the model then).
    """
    import json

    from talkinghead.io import check_header

    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such AAM model file")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
        header = json.loads(str(arrays.pop(_HEADER)))
    except Exception as exc:  # a damaged zip or array raises many types
        raise InputError(
            f"{path}: not a readable AAM model file ({type(exc).__name__}: {str(exc)[:80]})"
        ) from exc
    check_header(header, FORMAT_NAME, FORMAT_VERSION, str(path), "rebuild the model")
    lists = header.get("lists") if isinstance(header.get("lists"), dict) else {}
    fields, missing = {}, []
    for name in _SAVED_FIELDS:
        if name in arrays:
            fields[name] = arrays[name]
        elif isinstance(lists.get(name), int):
            keys = [f"{name}.{i}" for i in range(lists[name])]
            if not all(k in arrays for k in keys):
                missing.append(name)
                continue
            fields[name] = [arrays[k] for k in keys]
        elif name in header:
            fields[name] = header[name]
        else:
            missing.append(name)
    if missing:
        raise InputError(f"{path}: AAM model file lacks {', '.join(missing)}")
    try:
        fields["frame_size"] = tuple(int(v) for v in fields["frame_size"])
        fields["scales"] = tuple(float(v) for v in fields["scales"])
        fields["fail_threshold"] = float(fields["fail_threshold"])
        model = FaceModel(**fields)
        _check_model(model)
    except (TypeError, ValueError, IndexError, InputError) as exc:
        raise InputError(f"{path}: inconsistent AAM model file ({exc})") from exc
    return model


def _check_model(model: FaceModel) -> None:
    """Raise :class:`InputError` (or ValueError) if the arrays of a model do not fit together."""
    height, width = model.frame_size
    if not (8 <= height <= 8192 and 8 <= width <= 8192):
        raise InputError(f"frame size {model.frame_size} out of range")

    def need(name, value, shape, kind="f"):
        value = np.asarray(value)
        ok = value.ndim == len(shape) and all(
            s is None or s == v for s, v in zip(shape, value.shape, strict=True)
        )
        if not ok or value.dtype.kind not in kind or (kind == "f" and not np.isfinite(value).all()):
            raise InputError(f"{name}: expected {kind!r} array of shape {shape}, got "
                             f"{value.dtype} {value.shape}")  # fmt: skip
        return value

    need("mean_pose", model.mean_pose, (4,))
    need("box_to_shape", model.box_to_shape, (3,))
    need("background", model.background, (height, width, 3), "u")
    need("shape_mean", model.shape_mean, (N_POINTS, 2))
    n_shape = len(need("shape_eigenvalues", model.shape_eigenvalues, (None,)))
    need("shape_components", model.shape_components, (n_shape, N_POINTS, 2))
    tris = need("triangles", model.triangles, (None, 3), "iu")
    if tris.size == 0 or tris.min() < 0 or tris.max() >= N_POINTS:
        raise InputError("triangles: vertex indices outside 0..67")
    n_scales = len(model.scales)
    if n_scales == 0 or list(model.scales) != sorted(model.scales) or model.scales[-1] != 1.0:
        raise InputError(f"scales {model.scales}: expected ascending, ending with 1.0")
    for name in ("texture_points", "texture_masks", "texture_means", "texture_components",
                 "texture_eigenvalues"):  # fmt: skip
        if len(getattr(model, name)) != n_scales:
            raise InputError(f"{name}: {len(getattr(model, name))} entries for {n_scales} scales")
    for j in range(n_scales):
        need(f"texture_points[{j}]", model.texture_points[j], (N_POINTS, 2))
        mask = need(f"texture_masks[{j}]", model.texture_masks[j], (None, None), "b")
        mean = need(f"texture_means[{j}]", model.texture_means[j], (int(mask.sum()), None))
        k = len(need(f"texture_eigenvalues[{j}]", model.texture_eigenvalues[j], (None,)))
        need(f"texture_components[{j}]", model.texture_components[j], (k, len(mean), mean.shape[1]))
    if min(model.shape_eigenvalues.min(initial=1.0), model.texture_eigenvalues[-1].min()) <= 0:
        raise InputError("eigenvalues must be positive")
    if not isinstance(model.variance, dict) or not isinstance(model.info, dict):
        raise InputError("variance and info must be dicts")
