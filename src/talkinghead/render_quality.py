"""How close decoded frames come to the real ones, over the whole frame and across the seam.

The decoder's renderers (:func:`talkinghead.aam.iter_decode`) are compared on the fitted codes
of real clips against the real frames:

- **PSNR** (dB, the RGB values on the 0..255 scale) and **SSIM** (Wang et al. 2004, on the
  BT.601 luma, Gaussian window of sigma 1.5 px, ``K1 = 0.01``, ``K2 = 0.03``), each over the
  whole frame and over the region outside the 68-point hull (hair, forehead, ears, neck);
- **seam**: the mean luma gradient magnitude (grey levels per pixel, central differences) in a
  band of :data:`SEAM_BAND` pixels centred on the hull's outline, for the decoded and for the
  real frame; a pasted face shows a step there, so its band is much sharper than the real one.

Frames are RGB ``uint8`` ``(H, W, 3)``; shapes ``(68, 2)`` (x, y) pixels.
"""

from __future__ import annotations

import cv2
import numpy as np
from scipy import ndimage

from talkinghead.errors import InputError

#: Width in pixels of the band along the hull's outline over which the seam is measured.
SEAM_BAND = 4.0
_LUMA = np.array([0.299, 0.587, 0.114])


def luma(frame: np.ndarray) -> np.ndarray:
    """BT.601 luma ``(H, W)`` float64 (0..255) of an RGB frame ``(H, W, 3)``."""
    return np.asarray(frame, dtype=np.float64) @ _LUMA


def hull_mask(shape: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """``(H, W)`` bool: pixel centres inside the convex hull of ``shape`` ``(68, 2)``."""
    hull = cv2.convexHull(np.round(np.asarray(shape) * 16).astype(np.int32))
    mask = np.zeros(size, np.uint8)
    cv2.fillConvexPoly(mask, hull, 1, lineType=cv2.LINE_8, shift=4)
    return mask.astype(bool)


def boundary_band(shape: np.ndarray, size: tuple[int, int], width: float = SEAM_BAND):
    """``(H, W)`` bool: pixels within ``width / 2`` of the outline of the hull of ``shape``."""
    inside = hull_mask(shape, size)
    depth = ndimage.distance_transform_edt(inside)  # inside: distance to the nearest outside
    height = ndimage.distance_transform_edt(~inside)
    half = width / 2.0
    return (inside & (depth <= half + 0.5)) | (~inside & (height <= half + 0.5))


def _check_pair(real: np.ndarray, decoded: np.ndarray) -> None:
    if np.shape(real) != np.shape(decoded) or np.ndim(real) != 3:
        raise InputError(
            f"frames to compare must be RGB (H, W, 3) of one size, got {np.shape(real)} and "
            f"{np.shape(decoded)}"
        )


def psnr(real: np.ndarray, decoded: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Peak signal-to-noise ratio (dB, peak 255) of ``decoded`` against ``real`` over the
    pixels of ``mask`` ``(H, W)`` (all when ``None``); ``inf`` when they are equal there."""
    _check_pair(real, decoded)
    diff = np.asarray(real, np.float64) - np.asarray(decoded, np.float64)
    sq = diff**2 if mask is None else (diff**2)[mask]
    mse = float(sq.mean())
    return float("inf") if mse == 0 else float(10.0 * np.log10(255.0**2 / mse))


def ssim_map(real: np.ndarray, decoded: np.ndarray, sigma: float = 1.5) -> np.ndarray:
    """Local SSIM ``(H, W)`` of the lumas of two RGB frames (Gaussian window ``sigma`` px)."""
    _check_pair(real, decoded)
    x, y = luma(real), luma(decoded)
    c1, c2 = (0.01 * 255) ** 2, (0.03 * 255) ** 2

    def blur(image):
        return ndimage.gaussian_filter(image, sigma, mode="reflect", truncate=3.5)

    mx, my = blur(x), blur(y)
    vx = blur(x * x) - mx * mx
    vy = blur(y * y) - my * my
    cov = blur(x * y) - mx * my
    return ((2 * mx * my + c1) * (2 * cov + c2)) / ((mx * mx + my * my + c1) * (vx + vy + c2))


def ssim(real: np.ndarray, decoded: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Mean SSIM over ``mask`` (all pixels when ``None``); 1 for equal frames."""
    local = ssim_map(real, decoded)
    return float(local.mean() if mask is None else local[mask].mean())


def gradient_magnitude(frame: np.ndarray) -> np.ndarray:
    """``(H, W)`` luma gradient magnitude (grey levels per pixel, central differences)."""
    gy, gx = np.gradient(luma(frame))
    return np.hypot(gx, gy)


def seam_gradient(frame: np.ndarray, shape: np.ndarray, width: float = SEAM_BAND) -> float:
    """Mean luma gradient magnitude of ``frame`` in the band along the hull of ``shape``."""
    band = boundary_band(shape, np.shape(frame)[:2], width)
    return float(gradient_magnitude(frame)[band].mean())


def frame_scores(real: np.ndarray, decoded: np.ndarray, shape: np.ndarray) -> dict[str, float]:
    """All the measures for one decoded frame against its real frame, the face at ``shape``:
    ``psnr``, ``psnr_outside``, ``psnr_inside``, ``ssim``, ``ssim_outside``, ``ssim_inside``
    (outside and inside the 68-point hull), ``seam`` and ``seam_real`` (band gradient of the
    decoded and of the real frame)."""
    _check_pair(real, decoded)
    inside = hull_mask(shape, np.shape(real)[:2])
    local = ssim_map(real, decoded)
    return {
        "psnr": psnr(real, decoded),
        "psnr_outside": psnr(real, decoded, ~inside),
        "psnr_inside": psnr(real, decoded, inside),
        "ssim": float(local.mean()),
        "ssim_outside": float(local[~inside].mean()),
        "ssim_inside": float(local[inside].mean()),
        "seam": seam_gradient(decoded, shape),
        "seam_real": seam_gradient(real, shape),
    }


def plot_comparison(columns: dict[str, list[np.ndarray]], titles: list[str] | None = None):
    """Figure of frames side by side: one column per entry of ``columns`` (label -> frames), one
    row per frame (``titles`` label the rows). Returns the matplotlib Figure."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    labels = list(columns)
    n_rows = len(columns[labels[0]])
    height, width = np.shape(columns[labels[0]][0])[:2]
    scale = 3.2 / width
    fig, axes = plt.subplots(
        n_rows,
        len(labels),
        figsize=(3.2 * len(labels), scale * height * n_rows + 0.4),
        squeeze=False,
    )
    for c, label in enumerate(labels):
        for r, image in enumerate(columns[label]):
            ax = axes[r, c]
            ax.imshow(image)
            ax.set_xticks([])
            ax.set_yticks([])
            if r == 0:
                ax.set_title(label, fontsize=9)
            if c == 0 and titles is not None:
                ax.set_ylabel(titles[r], fontsize=8)
    fig.tight_layout()
    return fig


def clip_scores(real: np.ndarray, decoded: np.ndarray, shapes: np.ndarray) -> dict[str, np.ndarray]:
    """:func:`frame_scores` of every frame of a clip: ``real`` and ``decoded`` ``(F, H, W, 3)``,
    ``shapes`` ``(F, 68, 2)``, ``F >= 1``; returns each measure as an ``(F,)`` array."""
    if not len(real) == len(decoded) == len(shapes) or len(real) == 0:
        raise InputError(f"{len(real)} real, {len(decoded)} decoded frames, {len(shapes)} shapes")
    scores = [frame_scores(r, d, s) for r, d, s in zip(real, decoded, shapes, strict=True)]
    return {k: np.array([s[k] for s in scores], dtype=float) for k in scores[0]}


#: The renderers compared, the earlier first (the table's rows, the figure's columns).
RENDERERS = {"mask": "earlier: face on the mean background", "plate": "new: plate, feathered face"}


def compare_renderers(model, clips, n_shown: int = 3):
    """Every renderer of :data:`RENDERERS` on fitted codes against the real frames.

    ``clips``: iterable of ``(clip, real, codes, poses)``: real frames ``(F, H, W, 3)`` uint8,
    codes ``(F, n_codes)`` and poses ``(F, 4)`` of the frames whose fit succeeded. Returns
    ``(summary, shown, titles)``: one row per renderer (``frames``, the mean of each measure of
    :func:`frame_scores`, ``seam_ratio`` = decoded seam / real seam), and for the figure
    (:func:`plot_comparison`) ``n_shown`` frames spread over the first clip, real and decoded.
    """
    import pandas as pd

    from talkinghead import aam

    scores = {name: [] for name in RENDERERS}
    shown = {"real frame": [], **{label: [] for label in RENDERERS.values()}}
    titles: list[str] = []
    for clip, real, codes, poses in clips:
        shapes = aam.decode_landmarks(model, codes, placement=poses)
        first = not titles
        pick = sorted(set(np.linspace(0, len(codes) - 1, n_shown).round().astype(int)))
        pick = pick if first else []
        for name, label in RENDERERS.items():
            decoded = aam.decode(model, codes, placement=poses, renderer=name)
            scores[name].append(pd.DataFrame(clip_scores(real, decoded, shapes)))
            shown[label] += [decoded[i] for i in pick]
        shown["real frame"] += [real[i] for i in pick]
        titles += [f"clip {clip}, frame {i}" for i in pick]
    if not titles:
        raise InputError("compare_renderers: no clip with a successful fit")
    rows = []
    for name in RENDERERS:
        means = pd.concat(scores[name]).mean()
        rows.append(
            {
                "renderer": name,
                "frames": int(sum(len(t) for t in scores[name])),
                **means.round(4).to_dict(),
                "seam_ratio": round(means["seam"] / means["seam_real"], 4),
            }
        )
    return pd.DataFrame(rows), shown, titles
