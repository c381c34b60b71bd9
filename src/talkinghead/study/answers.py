"""Answer files: what the page saves for each respondent, and reading a folder of them.

:func:`load_answers` reads a folder of answer files into one table of answers, annotated
from the key, and names every file it leaves out (malformed, for another design, incomplete,
duplicated) with the reason.

Answer file (saved by the page, one per respondent)
---------------------------------------------------
``{"format": "talkinghead-study-answers", "version": 1, "design_id": <16 hex>,
"respondent_id": <str>, "region": ""|"europe_north_america"|"asia"|"other"
(optional self-report; the paper reports 15 Europeans/North Americans and 47
Asians), "started": <ISO 8601 UTC>, "timestamp": <ISO 8601 UTC, time of saving>,
"order": [item ids as presented], "answers": [record, ...]}`` where a record is

- ``{"item": "E03", "position": 1, "question": "emotion", "stimulus":
  "stim_03.mp4", "choice": <emotion code>}`` (item i);
- ``{"item": "P02", "position": 9, "question": "better", "stimuli": [left, right],
  "choice": <the chosen stimulus name>}`` (item ii);
- ``{"item": "P02", "position": 9, "question": "compatibility"|"naturalness",
  "stimulus": <stimulus name>, "rating": 1..5}`` (items iii, iv; one per side).

``position`` is the 1-based place of the item in the respondent's order
(:func:`~talkinghead.study.design.presentation_order`).
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping
from datetime import UTC, datetime
from pathlib import Path

import pandas as pd

from talkinghead.errors import InputError
from talkinghead.io import check_header
from talkinghead.savee import EMOTION_CODES
from talkinghead.study.design import (
    PART_OF_QUESTION,
    RATING_QUESTIONS,
    SCALE_POINTS,
    check_design,
)

ANSWERS_FORMAT = "talkinghead-study-answers"
ANSWERS_VERSION = 1
REGIONS = ("", "europe_north_america", "asia", "other")

ANSWER_COLUMNS = [
    "file",
    "respondent_id",
    "region",
    "timestamp",
    "item",
    "position",
    "part",
    "question",
    "stimulus",
    "choice",
    "rating",
    "clip",
    "method",
    "emotion",
]


def _expected_answers(design: Mapping) -> dict[tuple[str, str, str | None], dict]:
    """(item, question, stimulus or None for 'better') -> item, for every required answer."""
    out: dict[tuple[str, str, str | None], dict] = {}
    for it in design["items"]:
        if it["kind"] == "emotion":
            out[(it["id"], "emotion", it["video"])] = it
        else:
            out[(it["id"], "better", None)] = it
            for q in RATING_QUESTIONS:
                for name in (it["left"], it["right"]):
                    out[(it["id"], q, name)] = it
    return out


def _parse_time(value) -> datetime:
    if not isinstance(value, str):
        raise ValueError("timestamp missing")
    t = datetime.fromisoformat(value)
    if t.tzinfo is None:
        t = t.replace(tzinfo=UTC)
    return t


def _check_record(rec, expected: Mapping, items: Mapping[str, dict]) -> tuple:
    """Validate one answer record; return its expected-answer key and value."""
    if not isinstance(rec, Mapping):
        raise ValueError("an answer is not an object")
    item_id, question = rec.get("item"), rec.get("question")
    if item_id not in items:
        raise ValueError(f"answer for unknown item {item_id!r}")
    item = items[item_id]
    if question == "better":
        slot = (item_id, "better", None)
    else:
        slot = (item_id, question, rec.get("stimulus"))
    if slot not in expected:
        raise ValueError(
            f"item {item_id}: unexpected question/stimulus {question!r}/{rec.get('stimulus')!r}"
        )
    if question == "emotion":
        value = rec.get("choice")
        if value is None:
            return slot, None
        if value not in EMOTION_CODES:
            raise ValueError(f"item {item_id}: emotion {value!r} is not one of the 7 codes")
    elif question == "better":
        if list(rec.get("stimuli", [])) != [item["left"], item["right"]]:
            raise ValueError(f"item {item_id}: stimuli {rec.get('stimuli')!r} do not match")
        value = rec.get("choice")
        if value is None:
            return slot, None
        if value not in (item["left"], item["right"]):
            raise ValueError(f"item {item_id}: choice {value!r} is neither video of the pair")
    else:
        value = rec.get("rating")
        if value is None:
            return slot, None
        if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= SCALE_POINTS:
            raise ValueError(
                f"item {item_id}: {question} rating {value!r} is not 1..{SCALE_POINTS}"
            )
    return slot, value


def _read_answer_file(path: Path, design: Mapping, expected: Mapping) -> dict:
    """Parse and validate one file; raise ``ValueError(reason)`` if it is not usable."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as exc:
        raise ValueError("malformed: not UTF-8 text") from exc
    except json.JSONDecodeError as exc:
        raise ValueError(f"malformed: not valid JSON ({exc.msg}, line {exc.lineno})") from exc
    try:  # the reason reads "malformed: not a talkinghead-study-answers file" and the like
        check_header(doc, ANSWERS_FORMAT, ANSWERS_VERSION, "malformed")
    except InputError as exc:
        raise ValueError(str(exc)) from None
    if doc.get("design_id") != design["design_id"]:
        raise ValueError(
            f"wrong questionnaire: design_id {doc.get('design_id')!r}, "
            f"expected {design['design_id']!r}"
        )
    rid = doc.get("respondent_id")
    if not isinstance(rid, str) or not rid.strip():
        raise ValueError("malformed: respondent_id missing or empty")
    try:
        timestamp = _parse_time(doc.get("timestamp"))
    except ValueError as exc:
        raise ValueError(f"malformed: timestamp {doc.get('timestamp')!r} is not ISO 8601") from exc
    records = doc.get("answers")
    if not isinstance(records, list):
        raise ValueError("malformed: 'answers' is not a list")
    items = {it["id"]: it for it in design["items"]}
    values: dict[tuple, object] = {}
    positions: dict[str, int] = {}
    for rec in records:
        try:
            slot, value = _check_record(rec, expected, items)
        except ValueError as exc:
            raise ValueError(f"malformed: {exc}") from exc
        if slot in values:
            raise ValueError(f"malformed: item {slot[0]} {slot[1]} answered twice")
        values[slot] = value
        pos = rec.get("position")
        positions[slot[0]] = pos if isinstance(pos, int) and not isinstance(pos, bool) else None
    missing = [s for s in expected if values.get(s) is None]
    if missing:
        shown = ", ".join(f"{i} {q}" + (f" {s}" if s else "") for i, q, s in missing[:4])
        more = f" and {len(missing) - 4} more" if len(missing) > 4 else ""
        raise ValueError(
            f"incomplete: {len(missing)} of {len(expected)} answers missing ({shown}{more})"
        )
    region = doc.get("region") if doc.get("region") in REGIONS else ""
    return {
        "respondent_id": rid.strip(),
        "region": region,
        "timestamp": timestamp,
        "values": values,
        "positions": positions,
    }


def load_answers(
    folder: str | os.PathLike, design: Mapping, key: Mapping
) -> tuple[pd.DataFrame, list[tuple[str, str]]]:
    """Read every answer file in ``folder``: ``(answers table, problems)``.

    The table has one row per answer (columns :data:`ANSWER_COLUMNS`; ``stimulus``
    is the video the answer is about -- for "better" the chosen one -- and
    ``method``/``clip``/``emotion`` come from the key). ``problems`` lists
    ``(file name, reason)`` for every file left out: not ``.json``, malformed, for
    another design, incomplete, a byte-identical copy of another file, or a second
    file of the same respondent id (ids compared trimmed and case-folded; the file
    saved first is kept). ``table.attrs["status"]`` says ``"no answers yet"`` when
    there is nothing to read (also for a missing folder), else how many were kept.
    """
    check_design(design, key)
    folder = Path(folder)
    table = pd.DataFrame({c: pd.Series(dtype=object) for c in ANSWER_COLUMNS})
    problems: list[tuple[str, str]] = []
    files = sorted(p for p in folder.iterdir() if p.is_file()) if folder.is_dir() else []
    files = [p for p in files if not p.name.startswith(".")]
    if not files:
        table.attrs["status"] = "no answers yet"
        return table, problems
    expected = _expected_answers(design)
    seen_bytes: dict[str, str] = {}
    parsed: list[tuple[str, dict]] = []
    for path in files:
        if path.suffix.lower() != ".json":
            problems.append((path.name, "ignored: not a .json answer file"))
            continue
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
        if digest in seen_bytes:
            problems.append((path.name, f"duplicate: identical to {seen_bytes[digest]}"))
            continue
        seen_bytes[digest] = path.name
        try:
            parsed.append((path.name, _read_answer_file(path, design, expected)))
        except ValueError as exc:
            problems.append((path.name, str(exc)))
    kept: dict[str, tuple[str, dict]] = {}
    for name, doc in sorted(parsed, key=lambda nd: (nd[1]["timestamp"], nd[0])):
        rid = doc["respondent_id"].casefold()
        if rid in kept:
            problems.append(
                (
                    name,
                    f"duplicate: respondent id {doc['respondent_id']!r} already answered in "
                    f"{kept[rid][0]} (the earlier file is kept)",
                )
            )
            continue
        kept[rid] = (name, doc)
    problems.sort()
    rows = []
    stimuli = key["stimuli"]
    for name, doc in sorted(kept.values(), key=lambda nd: nd[0]):
        for (item_id, question, stim), value in doc["values"].items():
            if question == "better":
                stim = value
            info = stimuli[stim]
            rows.append(
                {
                    "file": name,
                    "respondent_id": doc["respondent_id"],
                    "region": doc["region"],
                    "timestamp": doc["timestamp"].isoformat(),
                    "item": item_id,
                    "position": doc["positions"].get(item_id),
                    "part": PART_OF_QUESTION[question],
                    "question": question,
                    "stimulus": stim,
                    "choice": value if question in ("emotion", "better") else None,
                    "rating": value if question in RATING_QUESTIONS else None,
                    "clip": info["clip"],
                    "method": info["method"],
                    "emotion": info["emotion"],
                }
            )
    if rows:
        table = pd.DataFrame(rows, columns=ANSWER_COLUMNS)
        table["rating"] = pd.to_numeric(table["rating"])
    n_rejected = len(problems)
    table.attrs["status"] = (
        f"{len(kept)} respondents" + (f" ({n_rejected} files left out)" if n_rejected else "")
        if kept
        else f"no valid answers ({n_rejected} files left out)"
    )
    return table, problems
