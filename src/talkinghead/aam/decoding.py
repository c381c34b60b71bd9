"""Decoding facial codes into frames (RGB or I420): the face drawn with
:mod:`talkinghead.warp` onto the plate (:mod:`talkinghead.plate`) or the mean background.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from talkinghead import plate
from talkinghead.aam.geometry import apply_similarity, rms_radius
from talkinghead.aam.model import FaceModel, reference_texture
from talkinghead.errors import InputError
from talkinghead.landmarks import N_POINTS

# talkinghead.warp (numba, about half a second to import) is imported where frames are drawn,
# so that importing the package (codes only, the command line's --help) does not pay for it


def _check_codes(model: FaceModel, codes: np.ndarray) -> np.ndarray:
    codes = np.asarray(codes, dtype=float)
    if codes.ndim == 1:
        codes = codes[None]
    if codes.ndim != 2 or codes.shape[1] != model.n_code:
        raise InputError(f"codes must be (F, {model.n_code}), got {codes.shape}")
    if not np.all(np.isfinite(codes)):
        raise InputError("codes contain NaN or infinite values")
    return codes


def decode_landmarks(
    model: FaceModel,
    codes: np.ndarray,
    *,
    frame_size: tuple[int, int] | None = None,
    placement: str | np.ndarray = "mean",
) -> np.ndarray:
    """Landmarks ``(F, 68, 2)`` (x, y) of the decoded faces, placed as :func:`decode` does."""
    codes = _check_codes(model, codes)
    size = tuple(frame_size) if frame_size is not None else model.frame_size
    poses = _placement(model, placement, len(codes), size)
    s0, comps, eig = model.shape_arrays()
    local = s0 + np.tensordot(codes[:, : model.n_shape] * np.sqrt(eig), comps, axes=1)
    return apply_similarity(poses.T[..., None], local)  # (each frame its own pose)


def decoder_arrays(model: FaceModel, colour: str):
    """Texture model of the final scale on the whole reference grid, planar, 0..255 scale:
    ``(ref_points (68, 2), (Hr, Wr), mean (D,), modes (K, D))``, float32. ``colour="rgb"``:
    three planes of the reference grid ``(Hr, Wr)``; ``"yuv"`` (BT.601 limited range,
    :data:`talkinghead.video.RGB_TO_YUV`): the Y plane, then U and V at half resolution
    ``(Hr // 2, Wr // 2)`` (2x2 means), as the I420 frames they are drawn into. Pixels outside
    the face mask take their nearest face pixel's value, so bilinear samples at the mask's edge
    stay face colour."""
    key = ("decoder", colour)
    if key not in model.cache:
        from scipy import ndimage

        from talkinghead.video import RGB_TO_YUV, YUV_OFFSET

        ref_points, mask, pixels, mean, components, eigenvalues = reference_texture(model, -1)
        height, width = mask.shape
        index = np.full((height, width), -1, np.int64)
        px = pixels.astype(int)
        index[px[:, 1], px[:, 0]] = np.arange(len(px))
        _, nearest = ndimage.distance_transform_edt(index < 0, return_indices=True)
        fill = index[nearest[0], nearest[1]].ravel()
        # mean and modes as (1 + K, H, W, 3) images on the 0..255 scale
        scale = np.sqrt(eigenvalues)[:, None, None] * 255.0
        images = np.concatenate([mean[None] * 255.0, components * scale])
        images = images[:, fill].astype(np.float64).reshape(-1, height, width, 3)
        if colour == "rgb":
            planes = [images[..., c] for c in range(3)]
        else:
            yuv = images @ RGB_TO_YUV.T
            yuv[0] += YUV_OFFSET
            h2, w2 = height // 2, width // 2
            blocks = yuv[:, : 2 * h2, : 2 * w2].reshape(-1, h2, 2, w2, 2, 3).mean(axis=(2, 4))
            planes = [yuv[..., 0], blocks[..., 1], blocks[..., 2]]
        flat = np.concatenate([p.reshape(len(images), -1) for p in planes], axis=1)
        flat = np.ascontiguousarray(flat, dtype=np.float32)
        model.cache[key] = (ref_points, (height, width), flat[0], flat[1:])
    return model.cache[key]


def _background(model: FaceModel, background, size: tuple[int, int]) -> np.ndarray:
    """The ``(H, W, 3)`` uint8 frame the ``"mask"`` renderer draws the face on."""
    if isinstance(background, str):
        if background != "mean":
            raise InputError(f"background must be 'mean' or an RGB triple, got {background!r}")
        back = model.background
        if back.shape[:2] != size:
            back = cv2.resize(back, (size[1], size[0]), interpolation=cv2.INTER_AREA)
        return back
    colour = np.asarray(background, dtype=float)
    if colour.shape != (3,):
        raise InputError(f"background colour must be 3 values (R, G, B), got {background!r}")
    back = np.empty(size + (3,), np.uint8)
    back[:] = np.clip(np.round(colour), 0, 255).astype(np.uint8)
    return back


PIXEL_FORMATS = ("rgb24", "yuv420p")
#: ``"plate"``: the face blended into the warped plate (the default); ``"mask"``: the face pasted
#: on the mean background of the training frames (the earlier renderer, kept for comparison).
RENDERERS = ("plate", "mask")
#: Width of the feathered band inside the face's hull, as a fraction of the face's RMS radius
#: (about 5 pixels for the default corpus's faces).
FEATHER = 0.1


def _frame_fit(model: FaceModel, size: tuple[int, int]) -> np.ndarray:
    """Similarity ``(4,)`` from the training frames' pixels into a frame of ``size``: scaled to
    fit and centred, as ``placement="mean"`` places the face."""
    height, width = model.frame_size
    new_h, new_w = size
    k = min(new_h / height, new_w / width)
    return np.array([k, 0.0, (new_w - k * width) / 2, (new_h - k * height) / 2])


def _placement(model: FaceModel, placement, n: int, frame_size: tuple[int, int]) -> np.ndarray:
    """Poses ``(F, 4)`` in a frame of ``frame_size`` for ``placement``."""
    if isinstance(placement, str):
        if placement != "mean":
            raise InputError(f"placement must be 'mean' or poses (F, 4), got {placement!r}")
        k, _, ox, oy = _frame_fit(model, frame_size)
        a, b, tx, ty = model.mean_pose
        return np.tile([k * a, k * b, k * tx + ox, k * ty + oy], (n, 1))
    poses = np.asarray(placement, dtype=float)
    if poses.shape == (4,):
        return np.tile(poses, (n, 1))
    if poses.shape != (n, 4):
        raise InputError(f"placement poses must be (4,) or ({n}, 4), got {poses.shape}")
    return poses


@dataclass
class _Group:
    """One resolution of the plate renderer's output (RGB; or the Y plane; or U and V at half
    resolution): the planes it draws and how to place points in them."""

    n_planes: int  # output planes C
    half: bool  # chroma at half resolution: points (p - 0.5) / 2
    plate: np.ndarray  # (C, h, w) uint8 the plate in these planes
    ref_points: np.ndarray  # (68, 2) the reference shape on this group's reference grid
    feather: np.ndarray  # (1, Hg, Wg) float32 alpha on the reference grid
    band: np.ndarray  # (N,) flat indices of the band pixels on the reference grid
    band_map: np.ndarray  # (N, 68) their barycentric weights: positions = band_map @ shape


def group_points(group: _Group, points: np.ndarray) -> np.ndarray:
    return (points - 0.5) / 2.0 if group.half else points


def _band_of(alpha: np.ndarray, ref_points: np.ndarray, triangles: np.ndarray, n_max=400):
    """Up to ``n_max`` band pixels (0 < alpha < 1) of a reference grid, evenly picked: flat
    indices and the ``(N, 68)`` map from a shape to their positions (barycentric weights in
    their reference triangles)."""
    ys, xs = np.nonzero((alpha > 0.02) & (alpha < 0.98))
    pick = np.linspace(0, len(ys) - 1, min(n_max, len(ys))).round().astype(int)
    ys, xs = ys[pick], xs[pick]
    pixels = np.stack([xs, ys], axis=1).astype(float)
    r0 = ref_points[triangles[:, 0]]
    edges = np.stack([ref_points[triangles[:, 1]] - r0, ref_points[triangles[:, 2]] - r0], -1)
    beta_gamma = np.einsum("tij,ntj->nti", np.linalg.inv(edges), pixels[:, None] - r0[None])
    first = 1.0 - beta_gamma.sum(axis=-1)
    best = np.argmax(np.minimum(first, beta_gamma.min(axis=-1)), axis=1)
    rows = np.arange(len(pixels))
    weights = np.stack([first[rows, best], beta_gamma[rows, best, 0], beta_gamma[rows, best, 1]], 1)
    band_map = np.zeros((len(pixels), N_POINTS))
    np.add.at(band_map, (rows[:, None], triangles[best]), weights)
    return ys * alpha.shape[1] + xs, band_map


def plate_scene(model: FaceModel, size: tuple[int, int], yuv: bool) -> dict:
    """Everything the plate renderer needs for frames of ``size`` that does not change per
    frame: the plate in the output planes, its extended points and their triangulation, the
    anchor offsets and the feather planes, per group (cached on the model)."""
    key = ("plate", size, yuv)
    if key in model.cache:
        return model.cache[key]
    from scipy import ndimage

    from talkinghead.video import rgb_to_yuv420

    height, width = size
    fit = _frame_fit(model, size)
    image = model.plate
    if image.shape[:2] != size:
        matrix = np.array([[fit[0], 0.0, fit[2]], [0.0, fit[0], fit[3]]])
        image = cv2.warpAffine(
            image, matrix, (width, height), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
        )
    plate_shape = apply_similarity(fit, model.plate_shape)
    offsets = plate.anchor_offsets(model.mean_shape)
    anchors = plate.anchor_points(plate_shape, model.mean_shape, offsets)
    keep = plate.inside_frame(anchors, size)
    offsets = offsets[keep]
    following = np.concatenate([plate_shape, plate.band_points(plate_shape)])
    points = np.concatenate([following, anchors[keep], plate.border_points(size)])
    triangles = plate.extended_triangles(points)
    ref_points, mask, _, _, _, _ = reference_texture(model, -1)
    face = apply_similarity(fit, apply_similarity(model.mean_pose, model.mean_shape))
    scale = rms_radius(face) / rms_radius(ref_points)  # frame pixels per reference pixel
    band_px = FEATHER * rms_radius(face)
    inside = ndimage.distance_transform_edt(mask) - 0.5  # reference pixels inside the hull
    inside = np.where(mask, inside * scale, -1.0)  # frame pixels
    full = plate.feather(inside, band_px)[None].astype(np.float32)
    tris = model.triangles
    if yuv:
        frame = rgb_to_yuv420(image)
        h2, w2 = full.shape[1] // 2, full.shape[2] // 2
        half = full[:, : 2 * h2, : 2 * w2].reshape(1, h2, 2, w2, 2).mean(axis=(2, 4))
        ref_half = (ref_points - 0.5) / 2.0
        chroma = frame[height:].reshape(2, height // 2, width // 2)
        groups = [
            _Group(
                1,
                False,
                frame[:height][None],
                ref_points,
                full,
                *_band_of(full[0], ref_points, tris),
            ),
            _Group(
                2,
                True,
                chroma,
                ref_half,
                half.astype(np.float32),
                *_band_of(half[0], ref_half, tris),
            ),
        ]
    else:
        groups = [
            _Group(
                3,
                False,
                np.ascontiguousarray(np.moveaxis(image, -1, 0)),
                ref_points,
                full,
                *_band_of(full[0], ref_points, tris),
            ),
        ]
    # triangles of anchors and border only move with the pose: drawn once per pose; triangles
    # of face and band points at least a band and the chroma footprint (3 px: a 2x2 block's
    # alpha, sampled bilinearly) deep inside the face lie under it: drawn unmoved
    n_follow = len(following)
    static = np.all(triangles >= n_follow, axis=1)
    depth = plate.hull_depth(following, plate_shape)
    depth = np.where(triangles < n_follow, depth[np.minimum(triangles, n_follow - 1)], -1.0)
    hidden = depth.min(axis=1) >= band_px + 3.0
    # the face's own triangles where alpha is 1 throughout (vertices a band and the bilinear and
    # chroma footprint deep) are pasted plainly, the others blended
    face_depth = plate.hull_depth(ref_points, ref_points)[tris].min(axis=1) * scale
    solid = face_depth >= band_px + 3.0 * scale
    scene = {
        "solid": tris[solid],
        "edge": tris[~solid],
        "points": points,
        "n_follow": n_follow,  # points that follow the shape: the 68, then the band points
        "offsets": offsets,
        "static": triangles[static],
        "hidden": triangles[hidden],
        "moving": triangles[~static & ~hidden],
        "groups": groups,
        "base": None,  # (anchors, frame with the static and hidden triangles drawn)
        "textures": None,  # per group: texture model, band model, points (_plate_textures)
    }
    model.cache[key] = scene
    return scene


def group_view(frame: np.ndarray, group: _Group, size: tuple[int, int]) -> np.ndarray:
    """The ``(C, h, w)`` planes of ``group`` in an output frame (a view)."""
    if group.n_planes == 3:  # RGB (H, W, 3)
        return np.moveaxis(frame, -1, 0)
    height, width = size
    if not group.half:
        return frame[:height][None]
    return frame[height:].reshape(2, height // 2, width // 2)


def _same_anchors(cached: tuple, anchors: np.ndarray) -> np.ndarray:
    """Whether ``anchors`` ``(..., K, 2)`` are those of the cached base (within 1e-6 px): one
    bool per leading index."""
    return np.abs(anchors - cached[0]).max(axis=(-2, -1)) <= 1e-6


def _plate_base(model: FaceModel, scene: dict, anchors: np.ndarray, size, yuv) -> np.ndarray:
    """The plate warped over the triangles without a face point (anchors and border only), and
    unmoved under the face (the triangles deep inside it, covered by the face in every frame) --
    the same for every frame whose anchors stay put (the mean placement): cached."""
    cached = scene["base"]
    if cached is not None and _same_anchors(cached, anchors):
        return cached[1]
    from talkinghead.warp import warp_planes

    height, width = size
    frame = np.zeros((height * 3 // 2, width) if yuv else (height, width, 3), np.uint8)
    src = scene["points"]
    dst = src.copy()
    start = scene["n_follow"]
    dst[start : start + len(anchors)] = anchors
    for group in scene["groups"]:
        at, out = group_points(group, src), group_view(frame, group, size)
        # under the face first (unmoved), then the static part over it, should the face have
        # moved far from the plate's
        warp_planes(group.plate, at, at, scene["hidden"], out)
        warp_planes(group.plate, at, group_points(group, dst), scene["static"], out)
    scene["base"] = (anchors.copy(), frame)
    return frame


def extended_points(model: FaceModel, scene: dict, shapes: np.ndarray) -> np.ndarray:
    """The plate mesh's points ``(F, P, 2)`` for decoded shapes ``(F, 68, 2)``: the shape, its
    band points, its anchors, then the fixed border points."""
    out = np.repeat(scene["points"][None], len(shapes), axis=0)
    n_follow, n_anchors = scene["n_follow"], len(scene["offsets"])
    out[:, :N_POINTS] = shapes
    out[:, N_POINTS:n_follow] = plate.band_points(shapes)
    anchors = plate.anchor_points(shapes, model.mean_shape, scene["offsets"])
    out[:, n_follow : n_follow + n_anchors] = anchors
    return out


def _texture(weights, mean, modes, product, out) -> np.ndarray:
    """The texture ``mean + weights @ modes`` ``(D,)`` of one appearance code into ``out``,
    through the scratch buffer ``product`` (no allocation: twice as fast as the expression)."""
    np.matmul(weights, modes, out=product)
    return np.add(mean, product, out=out)


def _plate_textures(model: FaceModel, scene: dict, yuv: bool) -> list[tuple]:
    """Per group of ``scene``: its slice of the texture model (mean ``(D,)``, modes
    ``(K, D)``), that model's mean over the band (``(C,)``, ``(K, C)``: linear in the code) and
    the plate's mesh points in its planes -- cached on the scene, so that decoding a few frames
    a call (the streaming mode) does not prepare them again."""
    if scene.get("textures") is None:
        _, _, mean, modes = decoder_arrays(model, "yuv" if yuv else "rgb")
        textures, start = [], 0
        for group in scene["groups"]:
            n_grid = group.feather[0].size
            stop = start + group.n_planes * n_grid
            part = (
                np.ascontiguousarray(mean[start:stop]),
                np.ascontiguousarray(modes[:, start:stop]),
            )
            band = (np.arange(group.n_planes)[:, None] * n_grid + group.band).ravel()
            n_band = len(group.band)
            band_model = tuple(
                m[..., band].reshape(*m.shape[:-1], group.n_planes, n_band).mean(-1) for m in part
            )
            textures.append((part, band_model, group_points(group, scene["points"])))
            start = stop
        scene["textures"] = textures
    return scene["textures"]


def _iter_plate(model, codes, shapes, size, yuv) -> Iterator[np.ndarray]:
    """Frames of the plate renderer (see :func:`iter_decode`): per frame the cached base
    (:func:`_plate_base`) copied, then per group the texture of the frame's code and one
    compiled call (:func:`talkinghead.warp.plate_face`) that warps the moving part of the
    plate, measures the colour offset on the band and pastes and blends the face."""
    from talkinghead.warp import plate_face

    scene = plate_scene(model, size, yuv)
    # per group: a buffer of its texture planes then its feather planes, its slice of the
    # texture model and that model's mean over the band, the plate's points
    work = []
    for group, (part, band_model, src) in zip(
        scene["groups"], _plate_textures(model, scene, yuv), strict=True
    ):
        buffer = np.concatenate([np.empty(len(part[0]), np.float32), group.feather.ravel()])
        planes = buffer.reshape(-1, *group.feather.shape[1:])
        points = tuple(np.ascontiguousarray(p, dtype=np.float64) for p in (src, group.ref_points))
        work.append((group, planes, buffer[: len(part[0])], part, band_model, points))
    product = np.empty(max(len(texture) for _, _, texture, *_ in work), np.float32)
    weights = codes[:, model.n_shape :].astype(np.float32)
    anchors = slice(scene["n_follow"], scene["n_follow"] + len(scene["offsets"]))
    solid, edge, moving = (
        np.ascontiguousarray(scene[k], dtype=np.int64) for k in ("solid", "edge", "moving")
    )
    chunk = 256  # frames whose mesh points and band pixels are placed at once (long inputs lazy)
    for i in range(len(codes)):
        k = i % chunk
        if k == 0:
            part = slice(i, i + chunk)
            extended = extended_points(model, scene, shapes[part])
            # per group: the mesh points, the shapes and the pixels nearest the band's
            # positions (rows, then columns) in each frame of the chunk
            placed = []
            for group, *_ in work:
                shape_g = np.ascontiguousarray(group_points(group, shapes[part]))
                band = plate.nearest_pixels(
                    np.matmul(group.band_map, shape_g), group.plate.shape[1:]
                )
                dst_g = np.ascontiguousarray(group_points(group, extended))
                placed.append((dst_g, shape_g, np.ascontiguousarray(np.stack(band, axis=1))))
            # the frames whose anchors match the cached base's (_plate_base's test, per chunk)
            cached = scene["base"]
            if cached is not None:
                unmoved = _same_anchors(cached, extended[:, anchors])
        if cached is not None and scene["base"] is cached and unmoved[k]:
            frame = cached[1].copy()
        else:
            frame = _plate_base(model, scene, extended[k, anchors], size, yuv).copy()
        for (group, planes, texture, (part_mean, part_modes), band_model, (src, ref)), (
            dst_g,
            shape_g,
            band,
        ) in zip(work, placed, strict=True):
            _texture(weights[i], part_mean, part_modes, product[: len(texture)], texture)
            # the colour offset that brings the face to the warped plate on the band
            # (the face's own mean there is linear in the code)
            face_mean = band_model[0] + weights[i] @ band_model[1]
            plate_face(
                group.plate,
                src,
                dst_g[k],
                moving,
                group_view(frame, group, size),
                planes,
                ref,
                shape_g[k],
                solid,
                edge,
                band[k],
                face_mean,
            )
        yield frame


def _iter_mask(model, codes, shapes, size, yuv, background) -> Iterator[np.ndarray]:
    """Frames of the ``"mask"`` renderer (see :func:`iter_decode`)."""
    from talkinghead.warp import warp_planes

    height, width = size
    key = ("background", size, yuv, str(background))
    if key not in model.cache:  # (the streaming mode decodes a few frames a call)
        from talkinghead.video import rgb_to_yuv420

        back = _background(model, background, size)
        model.cache[key] = rgb_to_yuv420(back) if yuv else back
    back = model.cache[key]
    ref_points, (ref_h, ref_w), mean, modes = decoder_arrays(model, "yuv" if yuv else "rgb")
    tris = model.triangles
    weights = codes[:, model.n_shape :].astype(np.float32)
    if yuv:
        # chroma sample (i, j) sits at the centre of luma pixels 2i..2i+1, 2j..2j+1, in the
        # frame and in the reference grid alike
        n_ref = ref_h * ref_w
        ref_half = (ref_points - 0.5) / 2.0
        chroma_size = (ref_h // 2, ref_w // 2)
        n_y = height * width
    texture, product = np.empty_like(mean), np.empty_like(mean)
    for i in range(len(codes)):
        _texture(weights[i], mean, modes, product, texture)
        frame = back.copy()
        if not yuv:
            planes = texture.reshape(3, ref_h, ref_w)
            warp_planes(planes, ref_points, shapes[i], tris, np.moveaxis(frame, -1, 0))
            yield frame
            continue
        flat = frame.reshape(-1)
        luma = texture[:n_ref].reshape(1, ref_h, ref_w)
        warp_planes(luma, ref_points, shapes[i], tris, flat[:n_y].reshape(1, height, width))
        chroma = texture[n_ref:].reshape(2, *chroma_size)
        out = flat[n_y:].reshape(2, height // 2, width // 2)
        warp_planes(chroma, ref_half, (shapes[i] - 0.5) / 2.0, tris, out)
        yield frame


def iter_decode(
    model: FaceModel,
    codes: np.ndarray,
    *,
    frame_size: tuple[int, int] | None = None,
    placement: str | np.ndarray = "mean",
    background: str | Sequence[int] = "mean",
    pixel_format: str = "rgb24",
    renderer: str = "plate",
) -> Iterator[np.ndarray]:
    """Yield one frame per code, lazily (see :func:`decode`).

    ``pixel_format="rgb24"``: ``(H, W, 3)`` uint8 RGB. ``"yuv420p"`` (even H and W): planar
    I420 ``(H * 3 // 2, W)`` uint8 -- the Y plane, then U and V at half resolution -- in BT.601
    limited range, what an H.264 encoder takes without a colour conversion of its own; the face
    is drawn straight into the three planes (chroma sampled at the centres of 2x2 blocks).
    """
    if pixel_format not in PIXEL_FORMATS:
        raise InputError(f"pixel_format must be one of {PIXEL_FORMATS}, got {pixel_format!r}")
    if renderer not in RENDERERS:
        raise InputError(f"renderer must be one of {RENDERERS}, got {renderer!r}")
    if renderer == "plate":
        if not (isinstance(background, str) and background == "mean"):
            raise InputError(
                f"background={background!r} needs renderer='mask' (the plate "
                "renderer draws the whole frame)"
            )
        if model.plate is None or model.plate_shape is None:
            raise InputError("this AAM has no plate (built by an older version): rebuild it")
    codes = _check_codes(model, codes)
    size = tuple(int(v) for v in (frame_size if frame_size is not None else model.frame_size))
    shapes = decode_landmarks(model, codes, frame_size=size, placement=placement)
    yuv = pixel_format == "yuv420p"
    if yuv and (size[0] % 2 or size[1] % 2):
        raise InputError(f"yuv420p needs an even frame size, got {size[1]}x{size[0]}")
    if renderer == "mask":
        yield from _iter_mask(model, codes, shapes, size, yuv, background)
    else:
        yield from _iter_plate(model, codes, shapes, size, yuv)


def decode(
    model: FaceModel,
    codes: np.ndarray,
    *,
    frame_size: tuple[int, int] | None = None,
    placement: str | np.ndarray = "mean",
    background: str | Sequence[int] = "mean",
    renderer: str = "plate",
) -> np.ndarray:
    """Decode codes ``(F, 16)`` into RGB frames ``(F, H, W, 3)`` uint8.

    The face instance (shape and texture from the code) is placed in a frame of
    ``frame_size`` ``(H, W)`` (default: the training frames' size) with
    ``placement``: ``"mean"`` (the mean pose of the training frames, scaled if the
    frame size differs) or poses ``(4,)`` / ``(F, 4)`` from the model mean shape to
    the frame (e.g. ``encode_clip(...)["poses"]``). ``renderer="plate"`` (default): the whole
    frame from the plate, warped with the face's shape and pose, the face blended in without a
    seam (:mod:`talkinghead.plate`); ``"mask"``: the face on a ``background``: ``"mean"`` (the
    training frames' mean outside the face) or an RGB colour.
    """
    frames = list(
        iter_decode(
            model,
            codes,
            frame_size=frame_size,
            placement=placement,
            background=background,
            renderer=renderer,
        )
    )
    size = frame_size if frame_size is not None else model.frame_size
    return np.stack(frames) if frames else np.zeros((0, *size, 3), np.uint8)
