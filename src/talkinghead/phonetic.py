"""Phoneme + emotion input of the comparative method (paper section 4.1.2): 3I + 3 + J dims.

Per video frame (time stamp ``t_i = (i + 0.5) / fps``) the row is

    [ prev phone one-hot (I) | current phone one-hot (I) | next phone one-hot (I)
      | position in phone (3: first, last, other) | emotion one-hot (J) ]

For the paper's I = 46 phones and J = 7 emotions that is 3*46 + 3 + 7 = 148 dims;
:func:`phonetic_feature_names` names every column.

Rules (all deterministic):

- The *current* phone of a frame is the label segment ``[start, end)`` containing its time stamp.
  A frame before the first segment, after the last, or in a gap between segments takes the
  nearest segment (by distance to the segment's interval).
- *Previous* and *next* are the neighbouring segments in the label list (the phonetic context),
  whether or not they received any frame. Before the first and after the last segment the
  context is a zero vector by default, or the one-hot of ``edge_phone`` (e.g. "sil") if given.
- *Position*: the frames that fall in the same segment form a run; its first frame is "first",
  its last frame "last", the rest "other". A segment that gets a single frame marks it "first".
  Segments shorter than a frame may get no frame at all; they still count as context.
- *Emotion*: the clip's emotion index in ``0..J-1`` (the order of ``talkinghead.savee``'s
  ``EMOTION_CODES``: a, d, f, h, n, sa, su).

Label files: HTK ``.lab`` (:func:`read_lab`, :func:`write_lab`) and Praat TextGrid
(:func:`read_textgrid`); :func:`read_labels` picks by suffix and reads a label file without
labels (the aligner's ``# excluded: <reason>`` marker) as an empty list. The phone inventory
is a sorted list (:func:`phone_set`) stored as a text file with one phone per line.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np

from talkinghead.errors import InputError
from talkinghead.io import write_text_atomic

Label = tuple[float, float, str]

HTK_UNITS_PER_S = 10_000_000  # HTK label times are in 100 ns units
POSITION_NAMES = ("first", "last", "other")
DEFAULT_EMOTION_CODES = ("a", "d", "f", "h", "n", "sa", "su")


def _validate_labels(labels: Sequence[Label], where: str) -> list[Label]:
    out = []
    prev_end = -np.inf
    for k, (start, end, phone) in enumerate(labels):
        start, end = float(start), float(end)
        if not (np.isfinite(start) and np.isfinite(end)) or end < start:
            raise InputError(f"{where}: label {k + 1} has bad times {start}..{end}")
        if start < prev_end - 1e-9:
            raise InputError(f"{where}: label {k + 1} ({phone!r}) starts before the previous ends")
        if not phone or any(c.isspace() for c in phone):
            raise InputError(f"{where}: label {k + 1} has an empty or blank-containing phone")
        out.append((start, end, str(phone)))
        prev_end = end
    return out


def read_lab(path: str | os.PathLike) -> list[Label]:
    """Read an HTK label file: lines ``start end phone [more...]`` -> ``[(start_s, end_s, phone)]``.

    Times written as integers are HTK's 100 ns units; times written with a decimal point or an
    exponent (``0.125``, ``1.5e-1``) are taken as seconds, so label files exported in seconds
    also load. Extra columns (scores, words) are ignored; blank lines and lines starting with
    ``#`` are skipped; only the first level of a multi-level file (up to ``///``) is read.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: label file not found")
    labels: list[Label] = []
    for n, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
        line = line.strip()
        if line == "///":
            break
        if not line or line.startswith("#"):
            continue
        parts = line.split()
        if len(parts) < 3:
            raise InputError(f"{path}:{n}: expected 'start end phone', got {line!r}")
        try:
            times = [
                float(p) if re.search(r"[.eE]", p) else int(p) / HTK_UNITS_PER_S for p in parts[:2]
            ]
        except ValueError as err:
            raise InputError(f"{path}:{n}: times are not numbers in {line!r}") from err
        labels.append((times[0], times[1], parts[2]))
    if not labels:
        raise InputError(f"{path}: no labels in the file")
    return _validate_labels(labels, str(path))


def read_labels(path: str | os.PathLike, tier: str = "phones") -> list[Label]:
    """Read phone labels of any supported kind; ``[]`` for a label file with no labels.

    ``.TextGrid`` files go to :func:`read_textgrid` (tier ``tier``), anything else to
    :func:`read_lab`. A ``.lab`` holding only comment or blank lines (e.g. the aligner's
    ``# excluded: <reason>`` marker) gives an empty list instead of an error.
    """
    path = Path(path)
    if path.suffix.lower() == ".textgrid":
        return read_textgrid(path, tier=tier)
    if not path.is_file():
        raise InputError(f"{path}: label file not found")
    text = path.read_text(encoding="utf-8", errors="replace")
    if all(not ln.strip() or ln.lstrip().startswith("#") for ln in text.splitlines()):
        return []
    return read_lab(path)


def write_lab(path: str | os.PathLike, labels: Sequence[Label]) -> None:
    """Write ``[(start_s, end_s, phone)]`` as an HTK label file (integer 100 ns units)."""
    path = Path(path)
    labels = _validate_labels(labels, str(path))
    lines = [
        f"{round(s * HTK_UNITS_PER_S)} {round(e * HTK_UNITS_PER_S)} {p}\n" for s, e, p in labels
    ]
    write_text_atomic(path, "".join(lines))


_TG_TOKEN = re.compile(r'"((?:[^"]|"")*)"|(?<![\w\[])(-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?)(?![\w\]])')


def read_textgrid(
    path: str | os.PathLike, tier: str = "phones", empty: str | None = "sil"
) -> list[Label]:
    """Read one interval tier of a Praat TextGrid (long or short text format, UTF-8 or UTF-16).

    Returns ``[(start_s, end_s, text)]``. Empty intervals become ``empty`` (default "sil"), or
    are dropped when ``empty`` is None. Raises :class:`InputError` naming the tiers present when
    ``tier`` is missing.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: TextGrid file not found")
    raw = path.read_bytes()
    enc = "utf-16" if raw[:2] in (b"\xff\xfe", b"\xfe\xff") else "utf-8-sig"
    text = raw.decode(enc, errors="replace")
    text = re.sub(r"\[\d*\]", " ", text)  # "item [1]:", "intervals [3]:"
    tokens: list[str | float] = []
    for m in _TG_TOKEN.finditer(text):
        tokens.append(
            m.group(1).replace('""', '"') if m.group(1) is not None else float(m.group(2))
        )
    try:
        if tokens[:2] != ["ooTextFile", "TextGrid"]:
            raise InputError(f"{path}: not a Praat TextGrid text file")
        pos, n_tiers = 5, int(tokens[4])
        names = []
        for _ in range(n_tiers):
            kind, name, n_items = tokens[pos], str(tokens[pos + 1]), int(tokens[pos + 4])
            pos += 5
            width = 3 if kind == "IntervalTier" else 2
            if name == tier and kind == "IntervalTier":
                labels = []
                for k in range(n_items):
                    start, end, lab = tokens[pos + 3 * k : pos + 3 * k + 3]
                    lab = str(lab).strip()
                    if not lab:
                        if empty is None:
                            continue
                        lab = empty
                    labels.append((float(start), float(end), lab.replace(" ", "_")))
                return _validate_labels(labels, str(path))
            names.append(name)
            pos += width * n_items
    except (IndexError, ValueError, TypeError) as err:
        raise InputError(f"{path}: malformed TextGrid ({err})") from err
    raise InputError(f"{path}: no interval tier named {tier!r} (tiers: {names})")


def phone_set(label_lists: Iterable[Sequence[Label]]) -> list[str]:
    """Sorted list of the distinct phones in ``label_lists``."""
    return sorted({p for labels in label_lists for _, _, p in labels})


def write_phone_set(path: str | os.PathLike, phones: Sequence[str]) -> None:
    """Write a phone inventory, one phone per line, in the given order."""
    if len(set(phones)) != len(phones):
        raise InputError(f"{path}: phone set has duplicates")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("".join(f"{p}\n" for p in phones), encoding="utf-8")


def read_phone_set(path: str | os.PathLike) -> list[str]:
    """Read a phone inventory written by :func:`write_phone_set` (order kept)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: phone set file not found")
    phones = [ln.strip() for ln in path.read_text(encoding="utf-8").splitlines() if ln.strip()]
    if not phones:
        raise InputError(f"{path}: phone set is empty")
    if len(set(phones)) != len(phones):
        raise InputError(f"{path}: phone set has duplicates")
    return phones


def phonetic_dim(n_phones: int, n_emotions: int = 7) -> int:
    """Row width ``3 * n_phones + 3 + n_emotions`` (148 for the paper's 46 phones, 7 emotions)."""
    return 3 * n_phones + 3 + n_emotions


def phonetic_feature_names(
    phones: Sequence[str], emotions: Sequence[str] = DEFAULT_EMOTION_CODES
) -> list[str]:
    """Names of the columns: ``prev=<p>``.., ``cur=<p>``.., ``next=<p>``.., ``pos=first``,
    ``pos=last``, ``pos=other``, ``emo=<code>``.."""
    names = [f"{role}={p}" for role in ("prev", "cur", "next") for p in phones]
    return names + [f"pos={p}" for p in POSITION_NAMES] + [f"emo={e}" for e in emotions]


def _segment_of_frames(labels: Sequence[Label], t: np.ndarray) -> np.ndarray:
    starts = np.array([s for s, _, _ in labels])
    ends = np.array([e for _, e, _ in labels])
    k = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(labels) - 1)
    # In a gap (or after the last end): take the next segment if it is nearer.
    nxt = np.minimum(k + 1, len(labels) - 1)
    past = t >= ends[k]
    nearer_next = past & (nxt != k) & (starts[nxt] - t < t - ends[k])
    return np.where(nearer_next, nxt, k)


def phonetic_features(
    labels: Sequence[Label],
    frame_times: np.ndarray,
    phones: Sequence[str],
    emotion_index: int,
    n_emotions: int = 7,
    edge_phone: str | None = None,
) -> np.ndarray:
    """Triphone + position + emotion rows: ``(len(frame_times), 3I + 3 + J)`` float32.

    ``labels``: ``[(start_s, end_s, phone)]`` in time order; ``phones``: the inventory (I =
    len(phones)); ``emotion_index`` in ``0..n_emotions-1``; ``edge_phone``: context phone used
    before the first / after the last segment (default: zero vector). See the module docstring.
    """
    labels = _validate_labels(labels, "phonetic_features")
    if not labels:
        raise InputError("phonetic_features: no labels")
    index = {p: i for i, p in enumerate(phones)}
    if len(index) != len(phones):
        raise InputError("phonetic_features: phone set has duplicates")
    unknown = sorted({p for _, _, p in labels if p not in index})
    if unknown:
        raise InputError(f"phonetic_features: phones not in the phone set: {unknown}")
    if edge_phone is not None and edge_phone not in index:
        raise InputError(f"phonetic_features: edge phone {edge_phone!r} not in the phone set")
    if not 0 <= int(emotion_index) < n_emotions:
        raise InputError(f"emotion index {emotion_index} is not in 0..{n_emotions - 1}")
    t = np.asarray(frame_times, dtype=np.float64)
    if t.ndim != 1 or not np.all(np.isfinite(t)):
        raise InputError(f"frame_times must be a finite 1-D array, got shape {t.shape}")
    n_ph = len(phones)
    out = np.zeros((t.size, phonetic_dim(n_ph, n_emotions)), dtype=np.float32)
    if t.size == 0:
        return out
    seg = _segment_of_frames(labels, t)
    ids = np.array([index[p] for _, _, p in labels])
    edge = -1 if edge_phone is None else index[edge_phone]
    prev_ids = np.concatenate([[edge], ids[:-1]])[seg]
    next_ids = np.concatenate([ids[1:], [edge]])[seg]
    rows = np.arange(t.size)
    out[rows[prev_ids >= 0], prev_ids[prev_ids >= 0]] = 1.0
    out[rows, n_ph + ids[seg]] = 1.0
    out[rows[next_ids >= 0], 2 * n_ph + next_ids[next_ids >= 0]] = 1.0
    new_run = np.concatenate([[True], seg[1:] != seg[:-1]])
    run_end = np.concatenate([seg[1:] != seg[:-1], [True]])
    position = np.where(new_run, 0, np.where(run_end, 1, 2))
    out[rows, 3 * n_ph + position] = 1.0
    out[:, 3 * n_ph + 3 + int(emotion_index)] = 1.0
    return out


def realistic_phonetic_inputs(
    labels: list[tuple[float, float, str]],
    frame_times: np.ndarray,
    phones: list[str],
    emotion: str,
    edge_phone: str | None,
) -> tuple[np.ndarray, list[str]]:
    """The phoneme network's input as a user without hand labels gets it: ``labels`` from the
    forced aligner (renamed into ``phones``; a phone with no counterpart becomes
    ``edge_phone``, else the first phone) and ``emotion`` (a code, e.g. ``"a"``) from a
    classifier. Returns ``(frames, 3I + 3 + J)`` features and the unmatched aligned phones."""
    from talkinghead.alignment import to_phone_set
    from talkinghead.savee import EMOTION_CODES

    fallback = edge_phone if edge_phone in phones else phones[0]
    mapped, unmapped = to_phone_set(labels, phones, fallback)
    edge = edge_phone if edge_phone in phones else None
    x = phonetic_features(
        mapped, frame_times, phones, EMOTION_CODES.index(emotion), edge_phone=edge
    )
    return x, unmapped


def realistic_test_inputs(
    labels: Mapping[str, list[tuple[float, float, str]]],
    frame_times: Mapping[str, np.ndarray],
    phones: list[str],
    predicted: Mapping[str, str],
    edge_phone: str | None,
):
    """:func:`realistic_phonetic_inputs` of every clip of ``labels`` (clip -> aligned labels,
    in order; ``frame_times`` and ``predicted``, the classified emotion code, by clip).

    Returns ``(inputs, rows)``: clip -> features of the clips the aligner labelled, and one row
    per clip (``clip``, ``emotion`` (true), ``predicted_emotion``, ``n_phones``,
    ``unmatched_phones``, ``included``); a clip with no labels is left out of ``inputs`` and
    says so in its row."""
    from talkinghead.savee import parse_clip_id

    inputs, rows = {}, []
    for clip, clip_labels in labels.items():
        row = {
            "clip": clip,
            "emotion": parse_clip_id(clip).emotion,
            "predicted_emotion": predicted[clip],
            "n_phones": len(clip_labels),
        }
        if not clip_labels:
            rows.append(row | {"unmatched_phones": "", "included": False})
            continue
        inputs[clip], unmatched = realistic_phonetic_inputs(
            clip_labels, frame_times[clip], phones, predicted[clip], edge_phone
        )
        rows.append(row | {"unmatched_phones": " ".join(unmatched), "included": True})
    return inputs, rows
