"""Phone labels by forced alignment (for SAVEE clips without labels) and how good they are.

:func:`align` runs pocketsphinx (CMU Sphinx, US English acoustic model and ``cmudict-en-us``
shipped inside the ``pocketsphinx`` wheel, so nothing is downloaded) in its forced-alignment
mode: the word sequence is fixed by the transcript, a first pass aligns words, a second pass
(``set_alignment``) aligns phones inside them. Phones are CMU's 39 (lower case, no stress) plus
"sil" for silence; times come in 10 ms frames and are returned in seconds.

Checking an aligner against Festival. Festival's ``kal_diphone`` voice synthesises a sentence
and reports the phone segmentation it used (:func:`festival_utterance`), so its speech has known
phone boundaries. Festival uses the "radio" phone set, pocketsphinx CMU's; they mostly share
names. :func:`boundary_errors` (default ``method="matched"``) maps both to a common set
(``ax -> ah``, ``axr -> er``, ``dx -> t``, ``pau``/``h#``/``brth`` -> ``sil``, CMU phones lower
case), aligns the two phone sequences by edit distance (unit cost for substitution, insertion,
deletion), and measures every boundary between two consecutive reference phones whose both
sides are paired (same or substituted phone) with two consecutive aligned phones: the error is
the time difference of the two boundaries. Boundaries next to an inserted or deleted phone (e.g.
Festival's syllabic ``el`` against CMU's ``ah l``, or a pause only one side has) are not scored.
``method="nearest"`` instead scores every internal reference boundary against the nearest
aligned boundary, whatever the phones (optimistic when the aligner has more boundaries).
"""

from __future__ import annotations

import csv
import os
import re
import subprocess
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from talkinghead.audio import resample, to_mono
from talkinghead.errors import InputError

Label = tuple[float, float, str]

ALIGN_SR = 16000
FRAME_S = 0.01  # pocketsphinx frame period
SILENCE = "sil"

# Festival radio / CMU phone names onto one comparison set.
_COMMON_PHONE = {
    "pau": SILENCE,
    "h#": SILENCE,
    "brth": SILENCE,
    "sil": SILENCE,
    "sp": SILENCE,
    "ax": "ah",
    "axr": "er",
    "dx": "t",
    "nx": "n",
}


class AlignmentError(InputError):
    """The aligner could not align the transcript to the audio."""


_decoder = None


def _get_decoder():
    global _decoder
    if _decoder is None:
        from pocketsphinx import Decoder

        _decoder = Decoder(samprate=ALIGN_SR, loglevel="FATAL", bestpath=False)
    return _decoder


def transcript_words(text: str) -> list[str]:
    """Words of a transcript as the CMU dictionary spells them: lower case, punctuation dropped
    (apostrophes inside words kept, hyphens split words)."""
    text = text.lower().replace("-", " ")
    words = re.findall(r"[a-z0-9]+(?:'[a-z0-9]+)*", text)
    return words


def _run_alignment(signal: np.ndarray, sr: int, text: str) -> list[tuple[str, float, float, list]]:
    signal = to_mono(np.asarray(signal, dtype=np.float32))
    if signal.ndim != 1 or signal.size == 0 or not np.all(np.isfinite(signal)):
        raise InputError("align: signal must be a non-empty finite mono array")
    words = transcript_words(text)
    if not words:
        raise InputError(f"align: transcript {text!r} has no words")
    dec = _get_decoder()
    unknown = [w for w in words if dec.lookup_word(w) is None]
    if unknown:
        raise AlignmentError(f"align: words not in the CMU dictionary: {sorted(set(unknown))}")
    x = resample(signal, sr, ALIGN_SR) if sr != ALIGN_SR else signal
    raw = (np.clip(x, -1.0, 1.0) * 32767).astype("<i2").tobytes()
    global _decoder
    try:
        dec.set_align_text(" ".join(words))
        dec.start_utt()
        dec.process_raw(raw, full_utt=True)
        dec.end_utt()
        if dec.hyp() is None:
            raise RuntimeError("the word pass found no path through the transcript")
        dec.set_alignment()
        dec.start_utt()
        dec.process_raw(raw, full_utt=True)
        dec.end_utt()
        result = dec.get_alignment()
        if result is None:
            raise RuntimeError("no phone alignment")
        out = []
        for w in result:
            phones = [(p.name, p.start * FRAME_S, (p.start + p.duration) * FRAME_S) for p in w]
            out.append((w.name, w.start * FRAME_S, (w.start + w.duration) * FRAME_S, phones))
    except RuntimeError as err:
        _decoder = None  # start afresh next time
        raise AlignmentError(
            f"align: pocketsphinx could not align {len(words)} words to "
            f"{x.size / ALIGN_SR:.2f} s of audio ({err})"
        ) from err
    if not out:
        raise AlignmentError("align: empty alignment")
    return out


def _merge_silence(labels: list[Label]) -> list[Label]:
    out: list[Label] = []
    for s, e, p in labels:
        if out and p == SILENCE and out[-1][2] == SILENCE:
            out[-1] = (out[-1][0], e, p)
        else:
            out.append((s, e, p))
    return out


def align(signal: np.ndarray, sr: int, text: str) -> list[Label]:
    """Forced-align ``text`` to speech: ``[(start_s, end_s, phone)]`` covering the signal.

    ``signal`` mono (or ``(samples, channels)``), any rate (resampled to 16 kHz). Phones: CMU
    set lower case, silence "sil" (adjacent silences merged). The last segment is stretched to
    the signal's end. Raises :class:`AlignmentError` when the words are not in the dictionary or
    pocketsphinx finds no alignment (e.g. transcript far longer than the speech).
    """
    duration = np.asarray(signal).shape[0] / sr
    labels: list[Label] = []
    for name, ws, we, phones in _run_alignment(signal, sr, text):
        if name in ("<s>", "</s>", "<sil>") or not phones:
            labels.append((ws, we, SILENCE))
            continue
        for p, s, e in phones:
            p = p.lower()
            labels.append((s, e, SILENCE if p == "sil" else re.sub(r"\d", "", p)))
    labels = _merge_silence(labels)
    if labels[-1][1] < duration:
        labels[-1] = (labels[-1][0], duration, labels[-1][2])
    return labels


def align_words(signal: np.ndarray, sr: int, text: str) -> list[Label]:
    """Word segmentation of the same alignment: ``[(start_s, end_s, word)]``, silences dropped;
    pronunciation-variant marks (``will(2)``) removed."""
    return [
        (s, e, re.sub(r"\(\d+\)$", "", w))
        for w, s, e, _ in _run_alignment(signal, sr, text)
        if w not in ("<s>", "</s>", "<sil>")
    ]


def read_transcripts(tsv_path: str | os.PathLike) -> dict[str, str]:
    """Read ``transcripts.tsv`` (header ``clip<TAB>text``, extra columns ignored) -> clip -> text.

    Raises :class:`InputError` naming the file (and line) for a missing file, missing columns,
    a duplicate clip, or an empty clip id or text.
    """
    path = Path(tsv_path)
    if not path.is_file():
        raise InputError(f"{path}: transcript file not found")
    with path.open(encoding="utf-8-sig", newline="") as fh:
        rows = list(csv.reader(fh, delimiter="\t", quoting=csv.QUOTE_NONE))
    if not rows:
        raise InputError(f"{path}: transcript file is empty")
    header = [h.strip().lower() for h in rows[0]]
    missing = [c for c in ("clip", "text") if c not in header]
    if missing:
        raise InputError(f"{path}: header lacks column(s) {missing} (found {rows[0]})")
    ci, ti = header.index("clip"), header.index("text")
    out: dict[str, str] = {}
    for n, row in enumerate(rows[1:], 2):
        if not any(cell.strip() for cell in row):
            continue
        if len(row) <= max(ci, ti):
            raise InputError(f"{path}:{n}: expected {len(header)} tab-separated fields, got {row}")
        clip, text = row[ci].strip(), row[ti].strip()
        if not clip or not text:
            raise InputError(f"{path}:{n}: empty clip id or text")
        if clip in out:
            raise InputError(f"{path}:{n}: clip {clip!r} listed twice")
        out[clip] = text
    return out


def common_phone(phone: str) -> str:
    """Festival-radio or CMU phone name in the shared comparison set (see module docstring)."""
    p = re.sub(r"\d", "", phone.lower())
    return _COMMON_PHONE.get(p, p)


def to_phone_set(
    labels: Sequence[Label], phones: Sequence[str], fallback: str
) -> tuple[list[Label], list[str]]:
    """Aligned labels renamed into a phone inventory (e.g. the corpus's Festival phones).

    A phone already in ``phones`` stays; else it takes the first phone of ``phones`` with the
    same :func:`common_phone` (CMU ``sil`` -> Festival ``pau``); else ``fallback``. Returns the
    labels and the aligned phones that had no counterpart (each once, sorted).
    """
    if fallback not in phones:
        raise InputError(f"to_phone_set: fallback phone {fallback!r} is not in the phone set")
    by_common: dict[str, str] = {}
    for q in phones:
        by_common.setdefault(common_phone(q), q)
    out, unmapped = [], set()
    for start, end, p in labels:
        q = p if p in phones else by_common.get(common_phone(p))
        if q is None:
            unmapped.add(p)
            q = fallback
        out.append((start, end, q))
    return out, sorted(unmapped)


def _edit_pairs(a: Sequence[str], b: Sequence[str]) -> list[tuple[int, int]]:
    """Index pairs (i, j) that a minimum edit-distance alignment puts together (match or sub)."""
    n, m = len(a), len(b)
    cost = np.zeros((n + 1, m + 1), dtype=np.int64)
    cost[:, 0] = np.arange(n + 1)
    cost[0, :] = np.arange(m + 1)
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            cost[i, j] = min(
                cost[i - 1, j - 1] + (a[i - 1] != b[j - 1]),
                cost[i - 1, j] + 1,
                cost[i, j - 1] + 1,
            )
    pairs = []
    i, j = n, m
    while i > 0 and j > 0:
        if cost[i, j] == cost[i - 1, j - 1] + (a[i - 1] != b[j - 1]):
            pairs.append((i - 1, j - 1))
            i, j = i - 1, j - 1
        elif cost[i, j] == cost[i - 1, j] + 1:
            i -= 1
        else:
            j -= 1
    return pairs[::-1]


def boundary_errors(
    true_labels: Sequence[Label], aligned_labels: Sequence[Label], method: str = "matched"
) -> np.ndarray:
    """Absolute phone-boundary errors in seconds, one per scored reference boundary: ``(n,)``.

    ``method="matched"``: boundaries between consecutive reference phones paired with
    consecutive aligned phones by an edit-distance alignment of the phone names (mapped by
    :func:`common_phone`). ``method="nearest"``: each internal reference boundary against the
    nearest internal aligned boundary. See the module docstring.
    """
    if len(true_labels) < 2 or len(aligned_labels) < 2:
        return np.zeros(0)
    t_ends = np.array([e for _, e, _ in true_labels[:-1]])
    a_ends = np.array([e for _, e, _ in aligned_labels[:-1]])
    if method == "nearest":
        return np.min(np.abs(t_ends[:, None] - a_ends[None, :]), axis=1)
    if method != "matched":
        raise InputError(f"boundary_errors: method must be 'matched' or 'nearest', got {method!r}")
    a = [common_phone(p) for _, _, p in true_labels]
    b = [common_phone(p) for _, _, p in aligned_labels]
    pairs = _edit_pairs(a, b)
    errors = []
    for (i, j), (i2, j2) in zip(pairs[:-1], pairs[1:], strict=False):
        if i2 == i + 1 and j2 == j + 1:
            errors.append(abs(true_labels[i][1] - aligned_labels[j][1]))
    return np.asarray(errors, dtype=np.float64)


def alignment_report(errors: np.ndarray) -> dict:
    """Summary of boundary errors in seconds: ``{"median_ms", "p95_ms", "n"}``."""
    errors = np.asarray(errors, dtype=np.float64).ravel()
    if errors.size == 0:
        return {"median_ms": float("nan"), "p95_ms": float("nan"), "n": 0}
    return {
        "median_ms": float(np.median(errors) * 1000),
        "p95_ms": float(np.percentile(errors, 95) * 1000),
        "n": int(errors.size),
    }


def align_clip(clip: str, texts: Mapping[str, str] | None, load_audio_of) -> tuple[list, str]:
    """A clip's phone labels from its transcript, or why it has none: ``(labels, "")`` or
    ``([], reason)``. ``texts``: clip -> transcript (None: no transcripts file is configured);
    ``load_audio_of()`` gives ``(signal, sr)`` and is called only when there is a transcript."""
    if texts is None:
        return [], "no transcripts file configured (corpus.transcripts)"
    if clip not in texts:
        return [], "no transcript for this clip"
    try:
        return align(*load_audio_of(), texts[clip]), ""
    except AlignmentError as exc:
        return [], f"alignment failed: {exc}"


def check_alignment(clips, target_median_ms: float = 20.0) -> tuple[dict, list[tuple[str, str]]]:
    """The aligner against known phone times: ``clips`` yields ``(clip, signal, sr, text,
    true_labels)``. Returns the :func:`alignment_report` of every scored boundary (plus
    ``clips`` aligned, ``failed`` and ``target_median_ms``) and ``(clip, reason)`` of each clip
    whose alignment failed (:class:`AlignmentError`; the others are still scored)."""
    errors, failed = [], []
    for clip, signal, sr, text, truth in clips:
        try:
            errors.append(boundary_errors(truth, align(signal, sr, text)))
        except AlignmentError as exc:
            failed.append((clip, str(exc)))
    summary = alignment_report(np.concatenate(errors) if errors else np.zeros(0))
    summary.update(clips=len(errors), failed=len(failed), target_median_ms=target_median_ms)
    return summary, failed


def read_festival_segs(path: str | os.PathLike) -> list[Label]:
    """Read Festival's ``utt.save.segs``/``utt.save.words`` output (ESPS xlabel: a ``#`` line,
    then ``end_time colour name`` per line) -> ``[(start_s, end_s, name)]``, first start 0."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: Festival label file not found")
    lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    try:
        body = lines[lines.index("#") + 1 :]
    except ValueError as err:
        raise InputError(f"{path}: no '#' line; not an xlabel file") from err
    labels: list[Label] = []
    prev = 0.0
    for n, line in enumerate(body, 1):
        parts = line.split()
        if not parts:
            continue
        if len(parts) < 3:
            raise InputError(f"{path}: line {n} after '#' is not 'end colour name': {line!r}")
        end = float(parts[0])
        labels.append((prev, end, parts[2]))
        prev = end
    return labels


def _scheme_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def festival_utterance(
    text: str,
    *,
    voice: str = "kal_diphone",
    duration_stretch: float = 1.0,
    f0_mean: float | None = None,
    f0_std: float | None = None,
    workdir: str | os.PathLike | None = None,
) -> tuple[np.ndarray, int, list[Label], list[Label]]:
    """Synthesise ``text`` with Festival: ``(signal float32, sr, phone labels, word labels)``.

    Phone labels use Festival's phone set (``pau`` for pauses) and Festival's own segment times,
    which are the true boundaries of the generated speech. ``duration_stretch`` > 1 slows the
    speech; ``f0_mean``/``f0_std`` (Hz) move the intonation model's target pitch.
    """
    import soundfile as sf

    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        tmp = Path(tmp)
        lines = [f"(voice_{voice})", f"(Parameter.set 'Duration_Stretch {duration_stretch})"]
        if f0_mean is not None or f0_std is not None:
            lines.append(
                "(set! int_lr_params (list "
                f"(list 'target_f0_mean {f0_mean or 105}) (list 'target_f0_std {f0_std or 14}) "
                "(list 'model_f0_mean 170) (list 'model_f0_std 34)))"
            )
        lines += [
            f"(set! u (SynthText {_scheme_string(text)}))",
            f'(utt.save.wave u "{tmp / "u.wav"}" \'riff)',
            f'(utt.save.segs u "{tmp / "u.segs"}")',
            f'(utt.save.words u "{tmp / "u.words"}")',
        ]
        (tmp / "u.scm").write_text("\n".join(lines) + "\n")
        try:
            proc = subprocess.run(
                ["festival", "-b", str(tmp / "u.scm")], capture_output=True, timeout=120
            )
        except FileNotFoundError as err:
            raise InputError("festival is not installed (Debian package 'festival')") from err
        if proc.returncode != 0 or not (tmp / "u.wav").is_file():
            msg = proc.stderr.decode(errors="replace").strip()[-300:]
            raise InputError(f"festival failed on {text!r}: {msg}")
        signal, sr = sf.read(str(tmp / "u.wav"), dtype="float32")
        phones = read_festival_segs(tmp / "u.segs")
        words = read_festival_segs(tmp / "u.words")
    return to_mono(signal), int(sr), phones, words
