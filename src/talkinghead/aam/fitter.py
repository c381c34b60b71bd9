"""Fitting the AAM to a frame: project-out inverse-compositional Lucas-Kanade in numpy.

The fitter's precomputed arrays per scale (:class:`Level`), the fit of one frame
(:func:`fit_frame`, :class:`FitResult`) and menpofit's stock fitter for comparison.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from talkinghead.aam.geometry import apply_similarity, rms_radius, similarity_align
from talkinghead.aam.model import (
    DEFAULTS,
    FaceModel,
    as_menpo_image,
    reference_texture,
)
from talkinghead.errors import InputError
from talkinghead.landmarks import N_POINTS


@dataclass
class Level:
    """Precomputed arrays of one scale of the fitter (reference frame of that scale)."""

    octave: int  # the frame is halved this many times (cv2.pyrDown) before sampling
    ref_points: np.ndarray  # (68, 2) x, y in the level's reference frame
    ref_size: tuple[int, int]  # (H, W) of the reference frame
    pixels: np.ndarray  # (N, 2) x, y of the masked pixels of the reference frame
    vertices: np.ndarray  # (N, 3) vertex indices of each pixel's triangle
    bary: np.ndarray  # (N, 3) barycentric weights
    mean: np.ndarray  # (N, C) mean appearance, values in [0, 1]
    components: np.ndarray  # (K, N, C) orthonormal appearance components
    eigenvalues: np.ndarray  # (K,)
    basis: np.ndarray  # (P, 68, 2) similarity + shape increments in the reference frame
    update: np.ndarray  # (P, N*C) H^-1 SD_po^T, the Gauss-Newton step operator
    update_rigid: np.ndarray  # (P, N*C) the same for the 4 similarity parameters only
    stacked: np.ndarray  # (P + M, N*C) update over project_out^T: both products in one
    project_out: np.ndarray  # (N*C, M) orthonormal basis of span{mean, 1 per channel, components}
    vertex_triangles: np.ndarray  # (68, T) incidence / count: averages triangle maps at vertices
    ref_inverse: np.ndarray  # (T, 2, 2) inverse edge matrices of the reference triangles
    warp_matrix: Any = None  # (N, 68) sparse barycentric weights: positions = W @ shape
    grid_rows: int = 0
    #: (68 * 2, 68) the vertex-averaged triangle maps as a linear map of the shape: row
    #: ``2 v + j``, column ``u``: ``at_vertex[v, i, j] = sum_u vertex_maps[2 v + j, u] shape[u, i]``
    vertex_maps: np.ndarray | None = None


def fitter_levels(model: FaceModel) -> list[Level]:
    """The fitter's precomputed arrays of ``model``, coarse to fine (built on first use and
    cached on the model)."""
    if "levels" not in model.cache:
        model.cache["levels"] = [build_level(model, j) for j in range(len(model.scales))]
    return model.cache["levels"]


def _orthonormal(columns: np.ndarray) -> np.ndarray:
    q, r = np.linalg.qr(columns)
    keep = np.abs(np.diag(r)) > 1e-10 * max(1.0, float(np.abs(np.diag(r)).max()))
    return q[:, keep]


def build_level(model: FaceModel, j: int) -> Level:
    from scipy import ndimage, sparse

    ref_points, mask, pixels, mean, components, eigenvalues = reference_texture(model, j)
    tris = model.triangles
    n_pix, n_channels = mean.shape
    k = len(eigenvalues)

    # the triangle of every reference pixel (the most-inside one) and its barycentrics
    r0 = ref_points[tris[:, 0]]
    edges = np.stack([ref_points[tris[:, 1]] - r0, ref_points[tris[:, 2]] - r0], axis=-1)
    ref_inverse = np.linalg.inv(edges)  # (T, 2, 2)
    rel_x = pixels[:, 0, None] - r0[None, :, 0]  # (N, T)
    rel_y = pixels[:, 1, None] - r0[None, :, 1]
    beta = ref_inverse[:, 0, 0] * rel_x + ref_inverse[:, 0, 1] * rel_y
    gamma = ref_inverse[:, 1, 0] * rel_x + ref_inverse[:, 1, 1] * rel_y
    alpha = 1.0 - (beta + gamma)
    best = np.argmax(np.minimum(alpha, np.minimum(beta, gamma)), axis=1)
    rows = np.arange(len(pixels))
    bary = np.stack([alpha[rows, best], beta[rows, best], gamma[rows, best]], 1)
    vertices = tris[best]

    # octave of the frame pyramid whose resolution matches this reference frame
    face = apply_similarity(model.mean_pose, model.mean_shape)
    rho = rms_radius(face) / rms_radius(ref_points)
    octave = int(np.clip(np.round(np.log2(max(rho, 1e-6))), 0, 3))

    # increments: the similarity at the reference shape, then the shape components
    centred = ref_points - ref_points.mean(axis=0)
    sim = np.stack(
        [
            centred,
            np.stack([-centred[:, 1], centred[:, 0]], 1),
            np.tile([1.0, 0.0], (N_POINTS, 1)),
            np.tile([0.0, 1.0], (N_POINTS, 1)),
        ]
    ).reshape(4, -1)
    sim = _orthonormal(sim.T).T.reshape(-1, N_POINTS, 2)
    s0, comps, _ = model.shape_arrays()
    a, b, _, _ = similarity_align(s0, ref_points)
    linear = np.array([[a, -b], [b, a]])
    basis = np.concatenate([sim, comps @ linear.T])  # (P, 68, 2)

    # steepest-descent images of the mean appearance
    image = np.zeros(mask.shape + (n_channels,))
    image[mask] = mean
    _, nearest = ndimage.distance_transform_edt(~mask, return_indices=True)
    image = image[nearest[0], nearest[1]]
    grad_y, grad_x = np.gradient(image, axis=(0, 1))
    gx, gy = grad_x[mask], grad_y[mask]  # (N, C)
    warp_matrix = sparse.csr_matrix(
        (bary.ravel(), (np.repeat(np.arange(n_pix), 3), vertices.ravel())), shape=(n_pix, N_POINTS)
    )
    n_basis = len(basis)
    d_warp = warp_matrix @ basis.transpose(1, 0, 2).reshape(N_POINTS, -1)  # (N, P * 2)
    d_warp = d_warp.reshape(n_pix, n_basis, 2)
    steepest = gx[:, :, None] * d_warp[:, None, :, 0] + gy[:, :, None] * d_warp[:, None, :, 1]
    steepest = steepest.reshape(n_pix * n_channels, -1)
    offsets = np.zeros((n_pix, n_channels, n_channels))
    offsets[:, np.arange(n_channels), np.arange(n_channels)] = 1.0
    project_out = _orthonormal(
        np.concatenate(
            [
                mean.reshape(-1, 1),
                offsets.reshape(n_pix * n_channels, n_channels),
                components.reshape(k, -1).T,
            ],
            axis=1,
        )
    )
    steepest -= project_out @ (project_out.T @ steepest)
    update = np.linalg.solve(steepest.T @ steepest, steepest.T)
    n_sim = len(sim)
    update_rigid = np.zeros_like(update)
    rigid = steepest[:, :n_sim]
    update_rigid[:n_sim] = np.linalg.solve(rigid.T @ rigid, rigid.T)

    incidence = np.zeros((N_POINTS, len(tris)))
    incidence[tris, np.arange(len(tris))[:, None]] = 1.0
    incidence /= np.maximum(incidence.sum(axis=1, keepdims=True), 1.0)
    # maps[t, i, j] = sum_k (shape[tri[t, k + 1], i] - shape[tri[t, 0], i]) ref_inverse[t, k, j]
    per_triangle = np.zeros((len(tris), 2, N_POINTS))  # (T, j, u)
    t_index = np.arange(len(tris))
    for k in range(2):
        np.add.at(per_triangle, (t_index, slice(None), tris[:, k + 1]), ref_inverse[:, k, :])
        np.add.at(per_triangle, (t_index, slice(None), tris[:, 0]), -ref_inverse[:, k, :])
    vertex_maps = (incidence @ per_triangle.reshape(len(tris), -1)).reshape(2 * N_POINTS, N_POINTS)
    return Level(
        octave=octave,
        ref_points=ref_points,
        ref_size=mask.shape,
        pixels=pixels,
        vertices=vertices,
        bary=bary,
        mean=mean,
        components=np.ascontiguousarray(components, dtype=np.float32),
        eigenvalues=eigenvalues,
        basis=basis,
        update=np.ascontiguousarray(update, dtype=np.float32),
        update_rigid=np.ascontiguousarray(update_rigid, dtype=np.float32),
        stacked=np.ascontiguousarray(np.concatenate([update, project_out.T]), dtype=np.float32),
        project_out=np.ascontiguousarray(project_out, dtype=np.float32),
        vertex_triangles=incidence,
        ref_inverse=ref_inverse,
        warp_matrix=warp_matrix,
        grid_rows=-(-n_pix // _GRID_WIDTH),
        vertex_maps=vertex_maps,
    )


def pyramid(frame: np.ndarray, levels: list[Level]) -> list[np.ndarray]:
    image = np.asarray(frame, dtype=np.float32) * np.float32(1.0 / 255.0)
    out = [image]
    for _ in range(max(level.octave for level in levels)):
        out.append(cv2.pyrDown(out[-1]))
    return out


_GRID_WIDTH = 256  # cv2.remap needs maps narrower than 32767: sample in rows of this width


def sample(image: np.ndarray, level: Level, shape: np.ndarray) -> np.ndarray:
    """Pixel values ``(N, C)`` of ``image`` at the reference pixels warped onto ``shape``."""
    n = len(level.pixels)
    grid = np.zeros((level.grid_rows * _GRID_WIDTH, 2), np.float32)
    grid[:n, 0] = level.warp_matrix @ shape[:, 0]  # one vector at a time: scipy's sparse
    grid[:n, 1] = level.warp_matrix @ shape[:, 1]  # product of a matrix is several times slower
    grid = grid.reshape(level.grid_rows, _GRID_WIDTH, 2)
    values = cv2.remap(image, grid, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return values.reshape(level.grid_rows * _GRID_WIDTH, -1)[:n]


def fit_error(level: Level, values: np.ndarray) -> float:
    """Share of the warped face the model cannot explain: ``|(I - P) v| / |v - mean(v)|``.

    ``P`` projects onto the mean appearance, per-channel offsets and the appearance
    components, so the error is in [0, 1], insensitive to gain and bias: about 0.1
    on a good fit, near 1 on a frame without the face (1 for a blank frame).
    """
    v = values.reshape(-1)
    spread = v - v.mean()
    denom = float(np.dot(spread, spread))
    if denom < (1e-3) ** 2 * len(v):  # flatter than a quarter grey level: no face
        return 1.0
    q = level.project_out
    resid = v - q @ (q.T @ v)
    return float(min(1.0, np.sqrt(float(np.dot(resid, resid)) / denom)))


@dataclass
class FitResult:
    """One frame's fit: shape ``(68, 2)`` in the frame, pose ``(4,)``, std-unit weights.

    ``error`` is the share of the warped face the model cannot explain,
    ``|(I - P) v| / |v - mean(v)|`` with ``P`` the projection onto the mean
    appearance, per-channel offsets and the appearance components: in [0, 1],
    insensitive to gain and bias, about 0.1 on a good fit and near 1 without a face.
    """

    shape: np.ndarray
    pose: np.ndarray
    shape_weights: np.ndarray  # (n_shape,) in std units
    appearance_weights: np.ndarray  # (n_appearance,) in std units
    error: float
    n_iters: int

    @property
    def code(self) -> np.ndarray:
        return np.concatenate([self.shape_weights, self.appearance_weights]).astype(np.float32)


def _shape_ops(model: FaceModel) -> tuple:
    """The shape model's constants of :func:`_project_shape` (cached on the model): ``(mean
    (68, 2), its centroid (2,), mean - centroid (68, 2), its squared norm, components
    (S, 68 * 2))``."""
    if "shape_ops" not in model.cache:
        s0, comps, _ = model.shape_arrays()
        centroid = s0.mean(axis=0)
        centred = s0 - centroid
        model.cache["shape_ops"] = (
            s0,
            centroid,
            centred,
            float(np.sum(centred * centred)),
            np.ascontiguousarray(comps.reshape(len(comps), -1)),
        )
    return model.cache["shape_ops"]


def _project_shape(ops: tuple, shape: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`~talkinghead.aam.model.project_shape` on the constants of :func:`_shape_ops`
    (the same arithmetic, fewer numpy calls): ``(pose (4,), raw weights (S,))``."""
    s0, ms, s, norm, comps = ops
    mt = np.add.reduce(shape, axis=0) / len(shape)
    t = shape - mt
    a = float(np.sum(s * t)) / norm
    b = float(np.sum(s[:, 0] * t[:, 1] - s[:, 1] * t[:, 0])) / norm
    tx = mt[0] - (a * ms[0] - b * ms[1])
    ty = mt[1] - (b * ms[0] + a * ms[1])
    d = a * a + b * b
    ia, ib = a / d, -b / d
    itx, ity = -(ia * tx - ib * ty), -(ib * tx + ia * ty)
    x, y = shape[:, 0], shape[:, 1]
    local = np.empty_like(shape)
    local[:, 0] = ia * x - ib * y + itx
    local[:, 1] = ib * x + ia * y + ity
    return np.array([a, b, tx, ty]), comps @ (local - s0).reshape(-1)


def _model_shape(ops: tuple, pose: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """:func:`~talkinghead.aam.model.model_shape` on the constants of :func:`_shape_ops`:
    ``(68, 2)`` in the frame."""
    a, b, tx, ty = pose
    local = ops[0] + (weights @ ops[4]).reshape(N_POINTS, 2)
    x, y = local[:, 0], local[:, 1]
    out = np.empty_like(local)
    out[:, 0] = a * x - b * y + tx
    out[:, 1] = b * x + a * y + ty
    return out


def fit_frame(
    model: FaceModel,
    frame: np.ndarray,
    initial_shape: np.ndarray,
    *,
    max_iters: int | Sequence[int] | None = DEFAULTS["max_iters"],
    tolerance: float = 0.02,
    rigid_iters: int = 4,
    coarse_limit_std: float = 3.0,
) -> FitResult:
    """Fit the AAM to one RGB frame from an initial ``(68, 2)`` shape (coarse to fine).

    ``max_iters``: iterations per scale (an int applies to every scale; ``None``:
    20 per coarse scale, 12 at the finest); a scale stops early once no landmark
    moves more than ``tolerance`` pixels of that scale.
    The first ``rigid_iters`` iterations of the coarsest scale move the pose only,
    and shape weights are kept within ``coarse_limit_std`` standard deviations on
    every scale but the last, so that the shape does not absorb a pose error. Each
    scale ends at the shape it visited that the model explained best.
    """
    levels = fitter_levels(model)
    if max_iters is None:
        iters = [20] * (len(levels) - 1) + [12]
    elif np.isscalar(max_iters):
        iters = [int(max_iters)] * len(levels)
    else:
        iters = [int(v) for v in max_iters]
    if len(iters) != len(levels):
        raise InputError(f"max_iters needs one value per scale ({len(levels)}), got {max_iters}")
    images = pyramid(frame, levels)
    ops = _shape_ops(model)
    pose, weights = _project_shape(ops, np.asarray(initial_shape, dtype=float))
    shape = _model_shape(ops, pose, weights)
    _, _, shape_eig = model.shape_arrays()
    limit = coarse_limit_std * np.sqrt(shape_eig)
    total = 0
    for j, (level, n_iter) in enumerate(zip(levels, iters, strict=True)):
        last_scale = j == len(levels) - 1
        image = images[level.octave]
        factor = 0.5**level.octave
        n_par = len(level.basis)
        basis = level.basis.reshape(n_par, -1)  # (P, 68 * 2)
        best = None  # the visited shape that the model explains best at this scale
        for it in range(n_iter + 1):
            local = shape * factor
            values = sample(image, level, local)
            error = (values - level.mean).reshape(-1)
            products = level.stacked @ error
            coef = products[n_par:].astype(np.float64)
            residual = float(np.dot(error, error)) - float(np.dot(coef, coef))
            if best is None or residual < best[0]:
                best = (residual, pose, weights, shape, values)
            if it == n_iter:
                break
            total += 1
            rigid = j == 0 and it < rigid_iters and not last_scale
            step = level.update_rigid @ error if rigid else products[:n_par]
            delta = -(step @ basis).reshape(N_POINTS, 2)  # in the reference frame
            # the triangles' reference -> frame maps averaged at each vertex, (68, j, i)
            at_vertex = (level.vertex_maps @ local).reshape(N_POINTS, 2, 2)
            move = np.sum(at_vertex * delta[:, :, None], axis=1)
            pose, weights = _project_shape(ops, (local + move) / factor)
            if not last_scale:
                weights = np.clip(weights, -limit, limit)
            shape = _model_shape(ops, pose, weights)
            if np.max(np.abs(move)) < tolerance and not rigid:
                n_iter = it + 1  # sample the converged shape once more, then stop
        _, pose, weights, shape, values = best
    final = levels[-1]
    appearance = np.tensordot(final.components, values - final.mean, axes=([1, 2], [0, 1]))
    return FitResult(
        shape=shape,
        pose=pose,
        shape_weights=weights / np.sqrt(shape_eig),
        appearance_weights=appearance / np.sqrt(final.eigenvalues),
        error=fit_error(final, values),
        n_iters=total,
    )


def sample_texture(model: FaceModel, frame: np.ndarray, shape: np.ndarray) -> np.ndarray:
    """The face of an RGB ``frame`` at a ``(68, 2)`` shape in the final scale's reference
    frame: ``(N, 3)`` float32 values in [0, 1] at the N reference pixels (what the appearance
    model is projected on)."""
    final = fitter_levels(model)[-1]
    image = pyramid(frame, [final])[final.octave]
    return sample(image, final, np.asarray(shape) * 0.5**final.octave)


def error_at_shape(model: FaceModel, frame: np.ndarray, shape: np.ndarray) -> float:
    """The fit error (see :class:`FitResult`) of ``frame`` at a given ``(68, 2)`` shape."""
    return fit_error(fitter_levels(model)[-1], sample_texture(model, frame, shape))


def stock_fitter(model: FaceModel):
    """menpofit's own ``LucasKanadeAAMFitter`` on the model (Wiberg inverse compositional),
    for comparison with :func:`fit_frame`; needs a model built in this process (a loaded one
    holds arrays only, not menpofit's objects)."""
    from menpofit.aam import LucasKanadeAAMFitter

    if model.aam is None:
        raise InputError("stock_fitter: needs the menpofit AAM of a model built by build_aam")

    return LucasKanadeAAMFitter(model.aam, n_shape=model.n_shape, n_appearance=model.n_appearance)


def fit_frame_stock(
    fitter, frame: np.ndarray, initial_shape: np.ndarray, max_iters: Sequence[int] | None = None
) -> np.ndarray:
    """Fit one frame with menpofit's fitter as its documentation shows; ``(68, 2)`` (x, y).

    ``max_iters`` per scale; ``None``: 20 per coarse scale and 12 at the finest, as
    :func:`fit_frame`.
    """
    from menpo.shape import PointCloud

    if max_iters is None:
        max_iters = [20] * (fitter.n_scales - 1) + [12]
    image = as_menpo_image(np.asarray(frame))
    init = PointCloud(np.asarray(initial_shape, dtype=float)[:, ::-1].copy())
    result = fitter.fit_from_shape(image, init, max_iters=list(max_iters))
    return result.final_shape.points[:, ::-1].copy()
