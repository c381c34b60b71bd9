"""The whole frame around a decoded face: a sharp plate that moves with the face, no seam.

The AAM (:mod:`talkinghead.aam`) models the face inside the 68 landmarks only. To show a whole
talking head the decoder draws that face onto a *plate*: one real training frame of the speaker
(the one whose landmarks lie nearest the mean shape at the mean pose, :func:`plate_index`),
never an average of frames, so hair, ears, neck and clothes stay sharp.

The plate moves with the face. The 68 points are extended by *anchors* placed by a fixed rule
from the 68 points alone (:func:`anchor_offsets`, :func:`anchor_points`): a forehead line above
the brows and a head-and-neck ring, both fixed offsets in the frame of the model's mean shape,
carried by the least-squares similarity that takes the mean shape onto the 68 points (so they
follow the pose exactly and do not jitter with the expression), and points on the image border
that never move (:func:`border_points`). The plate is warped piecewise affinely from its own
extended shape to the decoded one over one triangulation of the plate's extended points
(:func:`extended_triangles`), so forehead, hair and jaw region follow the decoded shape and the
pose while the border stays still. The anchors are never encoded: the code stays the AAM's
8 + 8 numbers.

No seam: the face is blended into the warped plate with a feathered alpha that rises smoothly
from 0 on the face's hull to 1 a few pixels inside it (:func:`feather`, a smoothstep of the
distance from the hull), and the face's colour is matched to the plate there: a per-channel
offset measured on that band (:func:`band_mean`), applied in full at the hull and fading out as
alpha reaches 1, so the face's own colour (the appearance code's) holds inside the band. Mouth
interior and teeth come from the appearance model as before.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import Delaunay

from talkinghead.errors import InputError

#: Forehead line: this many face heights (brow centre to chin) above each brow point.
FOREHEAD_RISE = 0.25
#: Head-and-neck ring: ellipse about the face centre moved :data:`RING_DROP` face heights
#: towards the chin, semi-axes :data:`RING_AXES` (jaw widths, face heights): about 0.4 face
#: heights below the chin, 0.25 jaw widths beside the cheeks -- room for the jaw to open.
RING_AXES = (0.70, 0.95)
RING_DROP = 0.12
RING_POINTS = 20
#: Border points per side of the frame (corners included once).
BORDER_PER_SIDE = 4
#: Anchors closer than this (pixels) to the frame edge in the plate are left out.
EDGE_MARGIN = 3.0


def plate_index(shapes: np.ndarray, target: np.ndarray) -> int:
    """Index of the shape in ``shapes`` ``(F, 68, 2)`` nearest ``target`` ``(68, 2)`` (RMS of
    point distances, pixels): with ``target`` the mean shape at the mean pose, the frame nearest
    the mean shape and pose. Chosen from the shapes alone, so any frame source gives the same."""
    shapes = np.asarray(shapes, dtype=float)
    if shapes.ndim != 3 or shapes.shape[1:] != np.shape(target) or len(shapes) == 0:
        raise InputError(f"shapes must be (F, {len(target)}, 2), got {shapes.shape}")
    rms = np.sqrt(np.mean(np.sum((shapes - target) ** 2, axis=-1), axis=-1))
    return int(np.argmin(rms))


def anchor_offsets(reference: np.ndarray) -> np.ndarray:
    """Anchor points ``(K, 2)`` outside the face, in the frame of ``reference`` ``(68, 2)`` (the
    model's mean shape): the forehead line (10 points, :data:`FOREHEAD_RISE` face heights above
    the brow points 17-26) and the head-and-neck ring (:data:`RING_POINTS` points on an ellipse
    about the face centre, see :data:`RING_AXES`, aligned with the face's own axes)."""
    ref = np.asarray(reference, dtype=float)
    brow_mid = ref[17:27].mean(axis=0)
    chin = ref[8]
    up = brow_mid - chin
    height = float(np.hypot(*up))
    up /= height
    right = np.array([-up[1], up[0]])
    if np.dot(right, ref[16] - ref[0]) < 0:  # point from the face's right side to its left
        right = -right
    width = float(np.hypot(*(ref[16] - ref[0])))
    forehead = ref[17:27] + FOREHEAD_RISE * height * up
    centre = ref.mean(axis=0) - RING_DROP * height * up
    angles = np.linspace(0.0, 2 * np.pi, RING_POINTS, endpoint=False)
    ring = (
        centre
        + np.cos(angles)[:, None] * RING_AXES[0] * width * right
        + np.sin(angles)[:, None] * RING_AXES[1] * height * up
    )
    return np.concatenate([forehead, ring])


def anchor_points(shapes: np.ndarray, reference: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Anchors ``(..., K, 2)`` of 68-point ``shapes`` ``(..., 68, 2)``: ``offsets`` ``(K, 2)``
    (:func:`anchor_offsets` of ``reference``) moved by the least-squares similarity taking
    ``reference`` onto each shape (:func:`talkinghead.aam.similarity_align`, batched). A
    similarity of a shape moves its anchors by exactly that similarity."""
    shapes = np.asarray(shapes, dtype=float)
    ref = np.asarray(reference, dtype=float)
    ref_mean = ref.mean(axis=0)
    s = ref - ref_mean
    t_mean = shapes.mean(axis=-2, keepdims=True)
    t = shapes - t_mean
    norm = np.sum(s * s)
    a = np.einsum("pd,...pd->...", s, t) / norm
    b = np.einsum("p,...p->...", s[:, 0], t[..., 1]) - np.einsum("p,...p->...", s[:, 1], t[..., 0])
    b = b / norm
    a, b = a[..., None], b[..., None]
    u = offsets - ref_mean
    x = a * u[:, 0] - b * u[:, 1]
    y = b * u[:, 0] + a * u[:, 1]
    return np.stack([x, y], axis=-1) + t_mean


#: Band points: the jaw and outer brow points moved this fraction of the way to the face's
#: centroid, a ring just inside the hull (deeper than the feathered band) that follows the 68
#: points. (The inner brow ends are left out: moved in, they would crowd the nose's top.)
BAND_INSET = 0.18
HULL_POINTS = np.r_[0:20, 24:27]


def band_points(shapes: np.ndarray) -> np.ndarray:
    """Points ``(..., 23, 2)`` just inside the face's outline: each jaw and outer brow point
    (:data:`HULL_POINTS`) of ``shapes`` ``(..., 68, 2)`` moved :data:`BAND_INSET` of the way to
    the shape's centroid. The
    plate's triangles between them and the outline hold the feathered band; those further in
    lie under the face."""
    shapes = np.asarray(shapes, dtype=float)
    centre = shapes.mean(axis=-2, keepdims=True)
    return shapes[..., HULL_POINTS, :] + BAND_INSET * (centre - shapes[..., HULL_POINTS, :])


def border_points(size: tuple[int, int], per_side: int = BORDER_PER_SIDE) -> np.ndarray:
    """Fixed points ``(4 per_side, 2)`` on the border of a frame of ``size`` ``(H, W)``, at the
    centres of the edge pixels (``0`` and ``W - 1``): the outermost rows and columns lie on the
    mesh's fixed edges, so they never move."""
    height, width = size
    xs = np.linspace(0.0, width - 1.0, per_side + 1)
    ys = np.linspace(0.0, height - 1.0, per_side + 1)
    top = np.stack([xs[:-1], np.full(per_side, ys[0])], 1)
    right = np.stack([np.full(per_side, xs[-1]), ys[:-1]], 1)
    bottom = np.stack([xs[:0:-1], np.full(per_side, ys[-1])], 1)
    left = np.stack([np.full(per_side, xs[0]), ys[:0:-1]], 1)
    return np.concatenate([top, right, bottom, left])


def inside_frame(points: np.ndarray, size: tuple[int, int], margin: float = EDGE_MARGIN):
    """``(K,)`` bool: which points lie at least ``margin`` pixels inside a frame of ``size``."""
    height, width = size
    x, y = points[:, 0], points[:, 1]
    return (x >= margin) & (y >= margin) & (x <= width - 1 - margin) & (y <= height - 1 - margin)


def extended_triangles(points: np.ndarray) -> np.ndarray:
    """Delaunay triangles ``(T, 3)`` of the plate's extended points ``(68 + K + B, 2)``, fixed
    for all frames."""
    return Delaunay(np.asarray(points, dtype=float)).simplices.astype(np.int64)


def hull_depth(points: np.ndarray, shape: np.ndarray) -> np.ndarray:
    """Distance ``(N,)`` in pixels of ``points`` ``(N, 2)`` from the boundary of the convex hull
    of ``shape`` ``(68, 2)`` (0 on the hull, positive inside, negative outside)."""
    import cv2

    hull = cv2.convexHull(np.asarray(shape, dtype=np.float32))
    return np.array([cv2.pointPolygonTest(hull, (float(x), float(y)), True) for x, y in points])


def signed_areas(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Twice the signed area ``(T,)`` of each triangle (a sign change is a fold-over)."""
    p0, p1, p2 = (points[triangles[:, k]] for k in range(3))
    d1, d2 = p1 - p0, p2 - p0
    return d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]


def feather(distance: np.ndarray, width: float) -> np.ndarray:
    """Blend weight of the face at ``distance`` pixels inside its hull: a smoothstep rising from
    0 at the hull to 1 at ``width`` pixels inside (0 outside), monotonic, float32."""
    if not width > 0:
        raise InputError(f"feather width must be positive, got {width!r}")
    t = np.clip(np.asarray(distance, dtype=np.float32) / np.float32(width), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def nearest_pixels(points: np.ndarray, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Rows and columns ``(..., N)`` (intp) of the pixels nearest ``points`` ``(..., N, 2)``
    (x, y), clamped to a frame of ``size`` ``(h, w)``."""
    height, width = size
    x = np.clip(np.rint(points[..., 0]), 0, width - 1).astype(np.intp)
    y = np.clip(np.rint(points[..., 1]), 0, height - 1).astype(np.intp)
    return y, x


def band_mean(planes: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Mean ``(C,)`` of ``planes`` ``(C, h, w)`` at the pixels nearest ``points`` ``(N, 2)``
    (x, y; clamped to the planes, :func:`nearest_pixels`): the plate's colour on the band along
    the face's hull, which the face's own mean there is matched to."""
    y, x = nearest_pixels(points, planes.shape[1:])
    return planes[:, y, x].mean(axis=1, dtype=np.float32)
