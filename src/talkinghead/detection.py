"""Face detection for the first frame of a clip and for re-initialising lost tracks (paper 3.2).

The AAM fit is iterative and needs a start close to the face; the paper starts the
first frame of every video from a face detector. We use OpenCV's Viola-Jones
cascades as bundled by ``opencv-python-headless`` (``cv2.data.haarcascades``): a
maintained package, nothing is downloaded at run time. Boxes are
``(x, y, width, height)`` in pixels of the frame, ``x`` to the right, ``y`` down.
"""

from __future__ import annotations

import functools
from pathlib import Path

import cv2
import numpy as np

from talkinghead.errors import InputError

#: Cascades shipped with OpenCV that detect frontal faces.
CASCADES = (
    "haarcascade_frontalface_default.xml",
    "haarcascade_frontalface_alt.xml",
    "haarcascade_frontalface_alt2.xml",
)
DEFAULT_CASCADE = "haarcascade_frontalface_alt2.xml"


@functools.lru_cache(maxsize=8)
def _load_cascade(name: str) -> cv2.CascadeClassifier:
    path = Path(name)
    if not path.is_absolute():
        path = Path(cv2.data.haarcascades) / name
    if not path.is_file():
        raise InputError(f"{path}: no such face cascade (OpenCV's are {', '.join(CASCADES)})")
    cascade = cv2.CascadeClassifier(str(path))
    if cascade.empty():
        raise InputError(f"{path}: OpenCV could not load this cascade file")
    return cascade


def _to_grey(frame: np.ndarray) -> np.ndarray:
    frame = np.asarray(frame)
    if frame.ndim == 3 and frame.shape[2] == 3:
        grey = cv2.cvtColor(np.ascontiguousarray(frame, dtype=np.uint8), cv2.COLOR_RGB2GRAY)
    elif frame.ndim == 2:
        grey = np.ascontiguousarray(frame, dtype=np.uint8)
    else:
        raise InputError(f"frame must be (H, W, 3) RGB or (H, W) grey, got {frame.shape}")
    return cv2.equalizeHist(grey)


def detect_faces(
    frame: np.ndarray,
    *,
    cascade: str = DEFAULT_CASCADE,
    scale_factor: float = 1.1,
    min_neighbors: int = 4,
    min_size_fraction: float = 0.15,
) -> np.ndarray:
    """All faces in an RGB ``(H, W, 3)`` uint8 frame, largest first, as ``(n, 4)`` boxes.

    ``min_size_fraction`` is the smallest face side accepted, as a fraction of the
    frame's shorter side. Returns an empty ``(0, 4)`` array when there is no face.
    """
    grey = _to_grey(frame)
    side = int(round(min_size_fraction * min(grey.shape)))
    boxes = _load_cascade(cascade).detectMultiScale(
        grey, scaleFactor=scale_factor, minNeighbors=min_neighbors, minSize=(side, side)
    )
    boxes = np.asarray(boxes, dtype=float).reshape(-1, 4)
    order = np.argsort(-(boxes[:, 2] * boxes[:, 3]), kind="stable")
    return boxes[order]


def detect_face(frame: np.ndarray, **kwargs) -> np.ndarray | None:
    """The largest face in an RGB frame as an ``(x, y, w, h)`` box, or ``None`` if none.

    Keyword arguments go to :func:`detect_faces`.
    """
    boxes = detect_faces(frame, **kwargs)
    return boxes[0] if len(boxes) else None


def box_of_shape(shape: np.ndarray) -> np.ndarray:
    """Bounding box ``(x, y, w, h)`` of a ``(68, 2)`` (x, y) shape."""
    shape = np.asarray(shape, dtype=float)
    low, high = shape.min(axis=0), shape.max(axis=0)
    return np.array([low[0], low[1], high[0] - low[0], high[1] - low[1]])


def box_overlap(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union of two ``(x, y, w, h)`` boxes, in [0, 1]."""
    ax0, ay0, aw, ah = a
    bx0, by0, bw, bh = b
    iw = max(0.0, min(ax0 + aw, bx0 + bw) - max(ax0, bx0))
    ih = max(0.0, min(ay0 + ah, by0 + bh) - max(ay0, by0))
    inter = iw * ih
    union = aw * ah + bw * bh - inter
    return float(inter / union) if union > 0 else 0.0
