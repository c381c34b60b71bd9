"""Piecewise-affine image warps over a triangle mesh, compiled with numba.

A warp moves an image so that its points ``src_points`` land on ``dst_points``; each triangle of
``triangles`` (indices into both point sets) is mapped by its own affine map, so the whole map is
continuous across the mesh. The kernel walks the triangles of the destination one scanline at a
time (pixel centres at integer ``(x, y)``), maps every covered pixel back into the source with
its triangle's inverse affine map and samples the source bilinearly there. Nothing is allocated
per pixel: the frame cost is a few nanoseconds per covered pixel, which is what lets the
synthesis decode a 320x256 talking head in well under a millisecond
(``benchmarks/bench_aam.py``).

Conventions: points ``(n, 2)`` are ``(x, y)`` pixels; images ``(h, w, C)``; a pixel whose centre
lies on an edge shared by two triangles is drawn by both (same value up to rounding), so the mesh
leaves no gaps; source positions outside the source image are clamped to its border.

The compiled code is cached on disk next to this file (numba ``cache=True``), so only the first
run on a machine pays the compilation (a few seconds).
"""

from __future__ import annotations

import math

import numba
import numpy as np

_EPS = 1e-4  # pixels: coverage tolerance at triangle edges, so shared edges leave no gaps


@numba.njit(cache=True, nogil=True, error_model="numpy", fastmath=True, inline="always")
def _bilinear(src, c, iv, iu, jv, ju, fu, fv):
    p00, p01 = np.float32(src[c, iv, iu]), np.float32(src[c, iv, ju])
    p10, p11 = np.float32(src[c, jv, iu]), np.float32(src[c, jv, ju])
    top = p00 + (p01 - p00) * fu
    return top + (p10 + (p11 - p10) * fu - top) * fv


@numba.njit(cache=True, nogil=True, error_model="numpy", fastmath=True)
def _span(src, out, y, x_lo, x_hi, u, v, ux, vx, clamp, blend, offsets):
    """Pixels ``x_lo..x_hi`` of row ``y`` of one triangle (see :func:`_warp_kernel`): the source
    position is ``(u, v)`` at ``x_lo`` and moves by ``(ux, vx)`` a pixel; ``clamp``: some of it
    may leave the source, so clamp it to the border. Indices are unsigned (no negative-index
    wrap-around in the inner loop)."""
    n_channels = out.shape[0]
    hs, ws = src.shape[1], src.shape[2]
    u_max, v_max = ws - 1.0, hs - 1.0
    iu_max, iv_max = max(ws - 2, 0), max(hs - 2, 0)
    step_u, step_v = np.uint64(min(ws - 1, 1)), np.uint64(min(hs - 1, 1))
    yu, zero = np.uint64(y), np.uint64(0)
    for x in range(x_lo, x_hi + 1):
        xu = np.uint64(x)
        if clamp:
            uc, vc = min(max(u, 0.0), u_max), min(max(v, 0.0), v_max)
        else:
            uc, vc = u, v
        u += ux
        v += vx
        iu_, iv_ = min(int(uc), iu_max), min(int(vc), iv_max)
        fu, fv = np.float32(uc - iu_), np.float32(vc - iv_)
        iu, iv = np.uint64(iu_), np.uint64(iv_)
        ju, jv = iu + step_u, iv + step_v
        if blend:
            alpha = _bilinear(src, np.uint64(n_channels), iv, iu, jv, ju, fu, fv)
            beta = np.float32(1.0) - alpha
            for c in range(np.uint64(n_channels)):
                face = _bilinear(src, c, iv, iu, jv, ju, fu, fv) + offsets[c] * beta
                old = np.float32(out[c, yu, xu])
                value = old + (face - old) * alpha + np.float32(0.5)
                out[c, yu, xu] = min(max(value, np.float32(0.0)), np.float32(255.0))
        elif n_channels == 1:  # (the Y plane: the commonest case, without the channel loop)
            value = _bilinear(src, zero, iv, iu, jv, ju, fu, fv) + np.float32(0.5)
            out[zero, yu, xu] = min(max(value, np.float32(0.0)), np.float32(255.0))
        else:
            for c in range(np.uint64(n_channels)):
                value = _bilinear(src, c, iv, iu, jv, ju, fu, fv) + np.float32(0.5)
                out[c, yu, xu] = min(max(value, np.float32(0.0)), np.float32(255.0))


@numba.njit(cache=True, nogil=True, error_model="numpy", fastmath=True)
def _warp_kernel(src, src_points, dst_points, triangles, out, blend, offsets):
    """``src`` (C, hs, ws) uint8/float32 into ``out`` (C, h, w) uint8 (any strides), in place.
    ``blend``: ``src`` has one more plane, alpha; the warped value plus ``offsets[c]`` x
    (1 - alpha) is mixed into what ``out`` holds with weight alpha."""
    _, h, w = out.shape
    u_max, v_max = src.shape[2] - 1.0, src.shape[1] - 1.0
    bound = np.empty((2, 3, 2))  # [left/right, edge, (x at y = 0, dx/dy)]
    for t in range(triangles.shape[0]):
        i0, i1, i2 = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        x0, y0 = dst_points[i0, 0], dst_points[i0, 1]
        x1, y1 = dst_points[i1, 0], dst_points[i1, 1]
        x2, y2 = dst_points[i2, 0], dst_points[i2, 1]
        det = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
        if abs(det) < 1e-9:
            continue
        # the affine map frame -> source: barycentric (l1, l2) of (x, y), then the source point
        # s0 + l1 (s1 - s0) + l2 (s2 - s0), as u = ux x + uy y + uc, v = vx x + vy y + vc
        a1, b1 = (y2 - y0) / det, -(x2 - x0) / det
        a2, b2 = -(y1 - y0) / det, (x1 - x0) / det
        su0, sv0 = src_points[i0, 0], src_points[i0, 1]
        du1, dv1 = src_points[i1, 0] - su0, src_points[i1, 1] - sv0
        du2, dv2 = src_points[i2, 0] - su0, src_points[i2, 1] - sv0
        ux, uy = a1 * du1 + a2 * du2, b1 * du1 + b2 * du2
        vx, vy = a1 * dv1 + a2 * dv2, b1 * dv1 + b2 * dv2
        uc = su0 - ux * x0 - uy * y0
        vc = sv0 - vx * x0 - vy * y0
        # each non-horizontal edge bounds the rows' spans on the left or on the right (by which
        # side of it the triangle lies): x = c0 + c1 y
        n_left, n_right = 0, 0
        for e in range(3):
            xa, ya = dst_points[triangles[t, e], 0], dst_points[triangles[t, e], 1]
            ib = triangles[t, (e + 1) % 3]
            xb, yb = dst_points[ib, 0], dst_points[ib, 1]
            if yb == ya:
                continue
            c1 = (xb - xa) / (yb - ya)
            if (yb - ya) * det < 0.0:
                bound[0, n_left, 0], bound[0, n_left, 1] = xa - c1 * ya, c1
                n_left += 1
            else:
                bound[1, n_right, 0], bound[1, n_right, 1] = xa - c1 * ya, c1
                n_right += 1
        # blending: half-open spans (top and left edges in, bottom and right out), so a pixel on
        # an edge shared by two triangles is mixed in once, not twice
        if blend:
            y_lo = max(int(math.ceil(min(y0, y1, y2))), 0)
            y_hi = min(int(math.ceil(max(y0, y1, y2))) - 1, h - 1)
        else:
            y_lo = max(int(math.ceil(min(y0, y1, y2) - _EPS)), 0)
            y_hi = min(int(math.floor(max(y0, y1, y2) + _EPS)), h - 1)
        for y in range(y_lo, y_hi + 1):
            left, right = -1e30, 1e30
            for k in range(n_left):
                left = max(left, bound[0, k, 0] + bound[0, k, 1] * y)
            for k in range(n_right):
                right = min(right, bound[1, k, 0] + bound[1, k, 1] * y)
            if blend:
                x_lo = max(int(math.ceil(left)), 0)
                x_hi = min(int(math.ceil(right)) - 1, w - 1)
            else:
                x_lo = max(int(math.ceil(left - _EPS)), 0)
                x_hi = min(int(math.floor(right + _EPS)), w - 1)
            if x_hi < x_lo:
                continue
            # the source positions at the span's ends: inside the source there, inside it
            # throughout (the map is affine), and the per-pixel clamp is skipped
            u_row, v_row = uy * y + uc, vy * y + vc
            u_a, u_b = ux * x_lo + u_row, ux * x_hi + u_row
            v_a, v_b = vx * x_lo + v_row, vx * x_hi + v_row
            clamp = not (
                min(u_a, u_b) >= 0.0
                and max(u_a, u_b) <= u_max
                and min(v_a, v_b) >= 0.0
                and max(v_a, v_b) <= v_max
            )
            _span(src, out, y, x_lo, x_hi, u_a, v_a, ux, vx, clamp, blend, offsets)


def warp_triangles(
    image: np.ndarray,
    src_points: np.ndarray,
    dst_points: np.ndarray,
    triangles: np.ndarray,
    out: np.ndarray,
) -> np.ndarray:
    """Warp ``image`` into ``out`` (in place) so that ``src_points`` land on ``dst_points``.

    ``image``: ``(hs, ws)`` or ``(hs, ws, C)``, uint8 or float32 (values on the 0..255 scale);
    ``out``: uint8 ``(h, w)`` or ``(h, w, C)``, the same C. Points ``(n, 2)`` (x, y) pixels;
    ``triangles`` ``(T, 3)`` indices into the points. Pixels of ``out`` covered by the triangles
    of ``dst_points`` get bilinear samples of ``image`` (rounded, saturated to 0..255); the
    others keep their values. Returns ``out``.
    """
    src = np.asarray(image)
    planes = src[None] if src.ndim == 2 else np.moveaxis(src, -1, 0)
    target = out[None] if out.ndim == 2 else np.moveaxis(out, -1, 0)
    warp_planes(planes, src_points, dst_points, triangles, target)
    return out


def warp_planes(
    planes: np.ndarray,
    src_points: np.ndarray,
    dst_points: np.ndarray,
    triangles: np.ndarray,
    out: np.ndarray,
    *,
    blend: bool = False,
    offsets: np.ndarray | None = None,
) -> np.ndarray:
    """:func:`warp_triangles` on channel planes: ``planes`` ``(C, hs, ws)`` into ``out``
    ``(C, h, w)`` uint8 (any strides: a view into a frame works). Returns ``out``.

    ``blend=True``: ``planes`` holds ``C + 1`` planes, the last alpha (0..1); each covered pixel
    becomes ``out + alpha (value + offsets[c] (1 - alpha) - out)``: a feathered paste whose
    colour offset ``offsets`` ``(C,)`` (0..255 scale; default zeros) is applied in full where the
    paste starts and fades out as alpha reaches 1. Spans
    are half-open then (a pixel centre on a bottom or right edge of the mesh is left out), so
    every pixel is mixed in once."""
    n_out = len(planes) - (1 if blend else 0)
    if out.ndim != 3 or out.dtype != np.uint8 or out.shape[0] != n_out:
        raise ValueError(
            f"out must be uint8 (C, h, w) with C = {n_out} channels, got {out.dtype} {out.shape}"
        )
    src = np.ascontiguousarray(planes)
    if src.ndim != 3:
        raise ValueError(f"planes must be (C, hs, ws), got shape {src.shape}")
    if src.dtype not in (np.uint8, np.float32) or (blend and src.dtype != np.float32):
        src = src.astype(np.float32)
    if offsets is not None and np.shape(offsets) != (n_out,):
        raise ValueError(f"offsets must be ({n_out},), got {np.shape(offsets)}")
    _warp_kernel(
        src,
        np.ascontiguousarray(src_points, dtype=np.float64),
        np.ascontiguousarray(dst_points, dtype=np.float64),
        np.ascontiguousarray(triangles, dtype=np.int64),
        out,
        bool(blend),
        np.zeros(n_out, np.float32) if offsets is None else np.asarray(offsets, np.float32),
    )
    return out


@numba.njit(cache=True, nogil=True)
def _band_offsets(out, band_y, band_x, face_mean):
    """``out[:, band_y, band_x].mean(axis=1, dtype=np.float32) - face_mean``: ``(C,)``, bit
    for bit (the sum of fewer than 65,794 uint8 values is an integer float32 holds exactly,
    whatever the order of summation; then the same float32 division and difference). Its own
    compiled call, not fastmath: inlined into a fastmath kernel, the division's float32
    rounding was dropped."""
    n_channels, n = out.shape[0], band_y.shape[0]
    offsets = np.empty(n_channels, np.float32)
    for c in range(n_channels):
        total = 0
        for j in range(n):
            total += np.int64(out[c, band_y[j], band_x[j]])
        offsets[c] = np.float32(np.float32(total) / np.float32(n)) - face_mean[c]
    return offsets


def plate_face(
    plate: np.ndarray,
    src_points: np.ndarray,
    dst_points: np.ndarray,
    moving: np.ndarray,
    out: np.ndarray,
    planes: np.ndarray,
    ref_points: np.ndarray,
    shape: np.ndarray,
    solid: np.ndarray,
    edge: np.ndarray,
    band: np.ndarray,
    face_mean: np.ndarray,
) -> np.ndarray:
    """One frame's moving part of the plate renderer, in four compiled calls and no per-call
    checks (the decoder's prepared, contiguous arrays only). Into ``out`` ``(C, h, w)`` uint8:
    ``plate`` ``(C, hs, ws)`` uint8 warped from ``src_points`` to ``dst_points`` ``(P, 2)``
    over the triangles ``moving``; then the colour offset ``(C,)`` that matches the face to
    the warped plate -- the mean of ``out`` at the band pixels ``band`` ``(2, N)`` (rows, then
    columns; intp) less the face's own mean there ``face_mean`` ``(C,)`` float32; then the face
    ``planes`` ``(C + 1, Hr, Wr)`` float32 (texture planes, then alpha) from ``ref_points`` to
    ``shape`` ``(68, 2)``: pasted over ``solid``, blended over ``edge`` (:func:`warp_planes`
    with ``blend=True``). The same bytes as those steps done one :func:`warp_planes` call at a
    time. Returns ``out``."""
    if band.shape[1] > 65793:  # (the band's sums must stay exact integers in float32)
        raise ValueError(f"at most 65,793 band pixels, got {band.shape[1]}")
    no_offsets = np.zeros(out.shape[0], np.float32)
    _warp_kernel(plate, src_points, dst_points, moving, out, False, no_offsets)
    offsets = _band_offsets(out, band[0], band[1], face_mean)
    _warp_kernel(planes[:-1], ref_points, shape, solid, out, False, no_offsets)
    _warp_kernel(planes, ref_points, shape, edge, out, True, offsets)
    return out
