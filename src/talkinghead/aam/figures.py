"""Figures of the AAM: its components decoded at -/+ n standard deviations."""

from __future__ import annotations

import os

import numpy as np

from talkinghead.aam.decoding import decode
from talkinghead.aam.geometry import rms_radius
from talkinghead.aam.model import FaceModel


def plot_modes(model: FaceModel, path: str | os.PathLike | None = None, n_std: float = 2.0):
    """Figure of the mean face and every component at -/+ ``n_std`` standard deviations.

    Rows: shape components at -n_std, the mean, +n_std, then the same for the
    appearance components (the other part held at the mean). Returns the
    matplotlib Figure; also writes it (PNG, PDF ...) when ``path`` is given.
    """
    from matplotlib.figure import Figure  # no pyplot: no backend, no global figure state

    s0 = model.mean_shape
    radius = rms_radius(s0)
    side = int(round(3.6 * radius))
    centre = s0.mean(axis=0)
    k = 1.0
    pose = np.array([k, 0.0, side / 2 - k * centre[0], side / 2 - k * centre[1]])
    n_cols = max(model.n_shape, model.n_appearance)
    fig = Figure(figsize=(1.6 * n_cols, 1.7 * 6))
    axes = fig.subplots(6, n_cols, squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for part, (count, offset, name) in enumerate(
        [(model.n_shape, 0, "shape"), (model.n_appearance, model.n_shape, "appearance")]
    ):
        codes = np.zeros((3 * count, model.n_code))
        for c in range(count):
            codes[3 * c, offset + c] = -n_std
            codes[3 * c + 2, offset + c] = n_std
        images = decode(
            model,
            codes,
            frame_size=(side, side),
            placement=pose,
            background=(255,) * 3,
            renderer="mask",
        )
        for c in range(count):
            for r in range(3):
                ax = axes[3 * part + r, c]
                ax.imshow(images[3 * c + r])
                label = ("-", "mean", "+")[r]
                title = f"{name} {c + 1}" if r == 0 else ""
                sign = f"{label}{n_std:g} sd" if r != 1 else "mean"
                ax.set_title(f"{title}\n{sign}" if title else sign, fontsize=7)
    share = model.variance
    fig.suptitle(
        f"AAM components: shape {100 * share['shape']:.1f} %, appearance "
        f"{100 * share['appearance']:.1f} % of the variance",
        fontsize=9,
    )
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=100)
    return fig
