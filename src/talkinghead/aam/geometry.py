"""Geometry of the AAM: similarities of point sets, the Delaunay mesh, face radius and hull.

Points are ``(n, 2)`` ``(x, y)`` pixels.
"""

from __future__ import annotations

import cv2
import numpy as np


def similarity_align(source: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Least-squares similarity taking ``source`` (n, 2) points onto ``target`` (n, 2).

    Returns the parameters ``(a, b, tx, ty)`` of ``x' = a x - b y + tx``,
    ``y' = b x + a y + ty`` (scale ``hypot(a, b)``, angle ``atan2(b, a)``).
    """
    source = np.asarray(source, dtype=float)
    target = np.asarray(target, dtype=float)
    ms, mt = source.mean(axis=0), target.mean(axis=0)
    s, t = source - ms, target - mt
    norm = np.sum(s * s)
    a = np.sum(s * t) / norm
    b = np.sum(s[:, 0] * t[:, 1] - s[:, 1] * t[:, 0]) / norm
    tx = mt[0] - (a * ms[0] - b * ms[1])
    ty = mt[1] - (b * ms[0] + a * ms[1])
    return np.array([a, b, tx, ty])


def apply_similarity(params: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply similarity ``(a, b, tx, ty)`` (see :func:`similarity_align`) to ``(..., 2)`` points."""
    a, b, tx, ty = params
    x, y = points[..., 0], points[..., 1]
    return np.stack([a * x - b * y + tx, b * x + a * y + ty], axis=-1)


def invert_similarity(params: np.ndarray) -> np.ndarray:
    """Parameters of the inverse of similarity ``(a, b, tx, ty)``."""
    a, b, tx, ty = params
    d = a * a + b * b
    ia, ib = a / d, -b / d
    return np.array([ia, ib, -(ia * tx - ib * ty), -(ib * tx + ia * ty)])


def delaunay(points: np.ndarray) -> np.ndarray:
    """Delaunay triangles ``(T, 3)`` int64 (indices into the ``(n, 2)`` points)."""
    from scipy.spatial import Delaunay

    return Delaunay(points).simplices.astype(np.int64)


def rms_radius(points: np.ndarray) -> float:
    """Root-mean-square distance of ``(n, 2)`` points from their centroid (pixels)."""
    centred = points - points.mean(axis=0)
    return float(np.sqrt(np.mean(np.sum(centred**2, axis=1))))


def face_hull_mask(shape: np.ndarray, size: tuple[int, int], grow: float = 0.08) -> np.ndarray:
    """``(H, W)`` bool mask of the convex hull of a ``(68, 2)`` shape in a frame of ``size``,
    the hull grown about the centroid by ``grow`` (a fraction; negative shrinks it)."""
    centre = shape.mean(axis=0)
    grown = centre + (shape - centre) * (1.0 + grow)
    hull = cv2.convexHull(np.round(grown).astype(np.int32))
    mask = np.zeros(size, np.uint8)
    cv2.fillConvexPoly(mask, hull, 1)
    return mask.astype(bool)
