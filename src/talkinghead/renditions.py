"""The robust input's training audio: the augmented renditions of the training clips and the
seeding scheme that makes them repeatable (issue 16).

The clips are heard in sessions (:func:`talkinghead.renditions.robust_sessions`: a seeded
order of the training clips, a few a session, then the validation and the test clips, never
augmented). Copy ``k`` (1, 2, ...) of session ``j`` is one voice and recording path,
drawn from ``numpy.random.default_rng([seed, k, j])`` (:func:`draw_session`); clip ``i`` of
the session goes through it with its noise and dither from ``default_rng([seed, k, j, i])``
(:func:`render_session`). Each rendition thus depends only on ``(seed, k, j, i)``: not on the
other sessions, on how many copies there are, or on the order the work is done in, and the
same config gives the same audio, bit for bit.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from talkinghead.augment import apply_rendition, draw_rendition

#: A clip heard in a session: ``(signal (N,), sample rate (Hz), frame times (F,) in s)``.
Heard = tuple[np.ndarray, int, np.ndarray]


def rendition_keys(copies: int, clips: Sequence[str]) -> list[tuple[int, str]]:
    """``(copy, clip)`` of every augmented rendition, copies 1..``copies`` outermost: the order
    of the workflow's ``features/robust_aug/<copy>/<clip>.npy`` outputs."""
    return [(k, clip) for k in range(1, int(copies) + 1) for clip in clips]


def draw_session(ranges: Mapping | None, seed: int, copy: int, session: int) -> dict:
    """The voice and recording path of copy ``copy`` of session ``session``
    (:func:`talkinghead.augment.draw_rendition` from ``default_rng([seed, copy, session])``)."""
    rng = np.random.default_rng([int(seed), int(copy), int(session)])
    return draw_rendition(rng, dict(ranges or {}))


def render_session(
    clips: Sequence[Heard], drawn: Mapping, seed: int, copy: int, session: int
) -> list[Heard]:
    """The session's clips through the drawn rendition: clip ``i``'s noise and dither from
    ``default_rng([seed, copy, session, i])``; sample rates and frame times unchanged."""
    out = []
    for i, (signal, sr, times) in enumerate(clips):
        rng = np.random.default_rng([int(seed), int(copy), int(session), i])
        out.append((apply_rendition(signal, sr, dict(drawn), rng), sr, times))
    return out


def table_header() -> str:
    """The header of ``renditions.tsv``: session, copy, its clips, then the drawn parameters."""
    names = draw_rendition(np.random.default_rng(0))
    return "\t".join(["session", "copy", "clips", *names])


def table_row(session: int, copy: int, clips: Sequence[str], drawn: Mapping) -> str:
    """One row of ``renditions.tsv`` (:func:`table_header`)."""
    return "\t".join([str(session), str(copy), ",".join(clips), *map(str, drawn.values())])


def robust_sessions(
    train: Sequence[str], val: Sequence[str], test: Sequence[str], seed: int, size: int
) -> list[list[str]]:
    """Clips heard one after the other as sessions by the robust features: the training clips
    in a seeded order, ``size`` a session, then the validation clips and the test clips one
    session each (empty sessions left out)."""
    order = list(train)
    np.random.default_rng(seed).shuffle(order)
    sessions = [order[i : i + size] for i in range(0, len(order), size)]
    return [s for s in [*sessions, list(val), list(test)] if s]
