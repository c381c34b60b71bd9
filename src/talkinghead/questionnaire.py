"""The user study of paper 4.4: blinded stimuli, a static questionnaire page, analysis.

The paper asked 62 people four questions about talking heads (TH) made by the
proposed method (acoustic features -> BBF) and the comparative one (phonemes +
emotion label -> BBF):

(i)   "Watch a TH without voice (i.e. video only), then answer which emotion does
      the TH express" -- one of the 7 SAVEE emotions (Fig. 6);
(ii)  "Watch two THs with voice, then answer which TH is more correctly reproducing
      the vocal expression" -- 77 % chose the proposed method;
(iii) "the degree of compatibility between video and voice" on a five-point scale,
      for each TH of the pair (Fig. 7);
(iv)  "the naturalness" on a five-point scale, for each TH of the pair (Fig. 8).

Workflow
--------
1. :func:`make_study_design` pairs and blinds the stimuli and returns ``(design,
   key)``. :func:`write_study` writes the study folder respondents get (``index.html``,
   ``design.json``, ``videos/``) and the key *outside* that folder.
2. Respondents open ``index.html`` (from disk or any static web server), enter the
   respondent id they were given, answer, and save a JSON answer file.
3. :func:`load_answers` reads a folder of answer files, rejecting malformed,
   incomplete and duplicated ones by name; :func:`analyse` computes the paper's
   results; :func:`plot_fig6`, :func:`plot_fig7`, :func:`plot_fig8` draw the figures.

Design (``design.json``; what respondents see, reveals no method or clip)
-------------------------------------------------------------------------
``{"format": "talkinghead-study-design", "version": 1, "design_id": <16 hex>,
"video_dir": "videos", "emotions": [{"code": "a", "label": "anger"}, ...],
"questions": {"emotion"|"better"|"compatibility"|"naturalness": <text>},
"scale": {"points": 5, "compatibility": [low, high], "naturalness": [low, high]},
"items": [...]}``. An item is ``{"id": "E01", "kind": "emotion", "video":
"stim_01.mp4"}`` (item i: one silent video) or ``{"id": "P01", "kind": "pair",
"left": "pair_01_L.mp4", "right": "pair_01_R.mp4"}`` (items ii-iv are asked
together on one screen about one pair of videos with voice). Stimulus numbers are
assigned in a seeded random order, so neither names nor numbering carry the method
or the clip. ``design_id`` is a hash of the rest of the design *and* of the key,
so answer files are tied to one key (two studies with the same number of clips
show respondents identical designs apart from it).

Silent items: every test clip in each compared method *and* in the original
(``control``; the original talking head, i.e. the codes fitted to the real frames)
as a control of how recognisable the emotion is from the face at all; pass
``control=None`` to leave it out. Pairs: proposed vs comparative for every test
clip, the side of each randomised once in the design (the same for everyone).

Key (``key.json``; kept away from respondents)
----------------------------------------------
``{"format": "talkinghead-study-key", "version": 1, "design_id", "seed",
"methods": [proposed, comparative], "control": "original"|null,
"stimuli": {name: {"clip", "method", "voice": bool, "emotion"}},
"items": {"E01": {"clip", "method", "emotion"},
"P01": {"clip", "emotion", "L": method, "R": method}}}``.

Presentation order
------------------
Per respondent: all silent items first (hearing a sentence would give away the
emotion of its silent video), then all pairs, each part shuffled by Fisher-Yates
with mulberry32 seeded by the 32-bit FNV-1a hash of ``design_id + "\\n" +
respondent_id`` (UTF-8, id trimmed). :func:`presentation_order` computes the same
order in Python.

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

``position`` is the 1-based place of the item in the respondent's order.
"""

from __future__ import annotations

import hashlib
import html
import json
import math
import os
import random
import re
import shutil
from collections.abc import Mapping, Sequence
from datetime import UTC, datetime
from importlib import resources
from pathlib import Path

import numpy as np
import pandas as pd

from talkinghead.errors import InputError
from talkinghead.savee import EMOTION_CODES, EMOTIONS

DESIGN_FORMAT = "talkinghead-study-design"
KEY_FORMAT = "talkinghead-study-key"
ANSWERS_FORMAT = "talkinghead-study-answers"
FORMAT_VERSION = 1

QUESTIONS: dict[str, str] = {
    "emotion": "Watch a TH without voice (i.e. video only), then answer which emotion does "
    "the TH express.",
    "better": "Watch two THs with voice, then answer which TH is more correctly reproducing "
    "the vocal expression.",
    "compatibility": "For each of the two THs: the degree of compatibility between video and "
    "voice (five-point scale).",
    "naturalness": "For each of the two THs: the naturalness (five-point scale).",
}
SCALE_POINTS = 5
SCALE_ANCHORS: dict[str, list[str]] = {
    "compatibility": ["not compatible at all", "fully compatible"],
    "naturalness": ["very unnatural", "very natural"],
}
RATING_QUESTIONS = ("compatibility", "naturalness")
PART_OF_QUESTION = {"emotion": "i", "better": "ii", "compatibility": "iii", "naturalness": "iv"}
REGIONS = ("", "europe_north_america", "asia", "other")
# The paper's result for item (ii), for comparison only.
PAPER_PREFERENCE = {"share": 0.77, "n_subjects": 62}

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

_M32 = 0xFFFFFFFF


# --------------------------------------------------------------------------- design


def _design_hash(design: Mapping, key: Mapping) -> str:
    """Hash of the design and its key (each without ``design_id``): ties answers to a key."""
    body = [{k: v for k, v in d.items() if k != "design_id"} for d in (design, key)]
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def make_study_design(
    test_clips: Sequence[str],
    emotions: Mapping[str, str],
    seed: int,
    methods: Sequence[str] = ("proposed", "phoneme"),
    control: str | None = "original",
) -> tuple[dict, dict]:
    """Blinded stimuli for the four items: returns ``(design, key)`` as JSON-able dicts.

    ``test_clips`` are clip ids, ``emotions`` maps each to its code in
    :data:`~talkinghead.savee.EMOTION_CODES`, ``methods`` are the proposed and the
    comparative method (in that order), ``control`` an extra method shown only in
    the silent part (``None``: none). Formats: see the module docstring.
    """
    clips = list(test_clips)
    if not clips:
        raise InputError("make_study_design: no test clips given")
    if len(set(clips)) != len(clips):
        dup = sorted({c for c in clips if clips.count(c) > 1})
        raise InputError(f"make_study_design: test clips listed twice: {', '.join(dup)}")
    for clip in clips:
        if clip not in emotions:
            raise InputError(f"make_study_design: no emotion given for clip {clip!r}")
        if emotions[clip] not in EMOTION_CODES:
            raise InputError(
                f"make_study_design: clip {clip!r} has emotion {emotions[clip]!r}, "
                f"expected one of {', '.join(EMOTION_CODES)}"
            )
    methods = list(methods)
    if len(methods) != 2 or methods[0] == methods[1]:
        raise InputError(f"make_study_design: need two different methods, got {methods}")
    if control is not None and control in methods:
        raise InputError(f"make_study_design: control {control!r} is also a compared method")
    rng = random.Random(seed)
    silent_methods = ([control] if control is not None else []) + methods
    silent = [(clip, m) for clip in clips for m in silent_methods]
    rng.shuffle(silent)
    pair_clips = clips[:]
    rng.shuffle(pair_clips)
    width_s = max(2, len(str(len(silent))))
    width_p = max(2, len(str(len(pair_clips))))

    items: list[dict] = []
    stimuli: dict[str, dict] = {}
    key_items: dict[str, dict] = {}
    for i, (clip, method) in enumerate(silent, start=1):
        item_id, name = f"E{i:0{width_s}d}", f"stim_{i:0{width_s}d}.mp4"
        items.append({"id": item_id, "kind": "emotion", "video": name})
        stimuli[name] = {"clip": clip, "method": method, "voice": False, "emotion": emotions[clip]}
        key_items[item_id] = {"clip": clip, "method": method, "emotion": emotions[clip]}
    for i, clip in enumerate(pair_clips, start=1):
        item_id = f"P{i:0{width_p}d}"
        left, right = f"pair_{i:0{width_p}d}_L.mp4", f"pair_{i:0{width_p}d}_R.mp4"
        order = methods[:] if rng.random() < 0.5 else methods[::-1]
        items.append({"id": item_id, "kind": "pair", "left": left, "right": right})
        for name, method in ((left, order[0]), (right, order[1])):
            stimuli[name] = {
                "clip": clip,
                "method": method,
                "voice": True,
                "emotion": emotions[clip],
            }
        key_items[item_id] = {
            "clip": clip,
            "emotion": emotions[clip],
            "L": order[0],
            "R": order[1],
        }

    design = {
        "format": DESIGN_FORMAT,
        "version": FORMAT_VERSION,
        "video_dir": "videos",
        "emotions": [{"code": c, "label": EMOTIONS[c]} for c in EMOTION_CODES],
        "questions": dict(QUESTIONS),
        "scale": {"points": SCALE_POINTS, **{k: list(v) for k, v in SCALE_ANCHORS.items()}},
        "items": items,
    }
    key = {
        "format": KEY_FORMAT,
        "version": FORMAT_VERSION,
        "seed": seed,
        "methods": methods,
        "control": control,
        "stimuli": stimuli,
        "items": key_items,
    }
    design_id = _design_hash(design, key)
    design = {"format": DESIGN_FORMAT, "design_id": design_id, **design}
    key = {"format": KEY_FORMAT, "design_id": design_id, **key}
    return design, key


def check_design(design: Mapping, key: Mapping | None = None, where: str = "design") -> None:
    """Raise :class:`InputError` unless ``design`` (and ``key``) are well-formed and match."""
    if not isinstance(design, Mapping) or design.get("format") != DESIGN_FORMAT:
        raise InputError(f"{where}: not a questionnaire design (format {DESIGN_FORMAT!r})")
    for field in ("design_id", "items", "emotions", "questions", "scale", "video_dir"):
        if field not in design:
            raise InputError(f"{where}: the design has no {field!r}")
    if key is None:
        return
    if not isinstance(key, Mapping) or key.get("format") != KEY_FORMAT:
        raise InputError(f"{where}: key is not a questionnaire key (format {KEY_FORMAT!r})")
    if key.get("design_id") != design["design_id"]:
        raise InputError(
            f"{where}: key is for design {key.get('design_id')!r}, "
            f"the design is {design['design_id']!r}"
        )
    if design["design_id"] != _design_hash(design, key):
        raise InputError(f"{where}: design_id does not match the design and key (edited?)")


def _item_stimuli(item: Mapping) -> list[str]:
    return [item["video"]] if item["kind"] == "emotion" else [item["left"], item["right"]]


def required_videos(key: Mapping) -> dict[str, tuple[str, str, bool]]:
    """The videos a study needs: stimulus name -> ``(clip, method, voice)``."""
    return {n: (s["clip"], s["method"], bool(s["voice"])) for n, s in key["stimuli"].items()}


def presentation_order(design: Mapping, respondent_id: str) -> list[str]:
    """Item ids in the order the page shows them to ``respondent_id`` (mirrors the JS)."""
    rand = _mulberry32(_fnv1a32((design["design_id"] + "\n" + respondent_id.strip()).encode()))
    silent = [it["id"] for it in design["items"] if it["kind"] == "emotion"]
    pairs = [it["id"] for it in design["items"] if it["kind"] == "pair"]
    return _shuffled(silent, rand) + _shuffled(pairs, rand)


def _fnv1a32(data: bytes) -> int:
    h = 0x811C9DC5
    for b in data:
        h = ((h ^ b) * 0x01000193) & _M32
    return h


def _mulberry32(seed: int):
    a = seed & _M32

    def rand() -> float:
        nonlocal a
        a = (a + 0x6D2B79F5) & _M32
        t = ((a ^ (a >> 15)) * (1 | a)) & _M32
        t = ((t + ((t ^ (t >> 7)) * (61 | t))) & _M32) ^ t
        return (t ^ (t >> 14)) / 4294967296

    return rand


def _shuffled(values: list, rand) -> list:
    out = list(values)
    for i in range(len(out) - 1, 0, -1):
        j = math.floor(rand() * (i + 1))
        out[i], out[j] = out[j], out[i]
    return out


# --------------------------------------------------------------------------- page


def _asset(name: str) -> str:
    return resources.files("talkinghead").joinpath("questionnaire_assets", name).read_text("utf-8")


def render_questionnaire(design: Mapping, title: str = "Talking-head questionnaire") -> str:
    """The self-contained questionnaire page (HTML text) for ``design``.

    CSS, JavaScript and the design are inlined; videos are referenced relative to
    the page as ``<video_dir>/<stimulus name>``. No method or clip name appears.
    """
    check_design(design)
    design_json = json.dumps(design, ensure_ascii=True, sort_keys=True)
    # Keep the JSON inert inside <script>: no "</script>" or "<!--" can close it.
    design_json = design_json.replace("<", "\\u003c").replace(">", "\\u003e")
    page = _asset("page.html")
    parts = {
        "STYLE": _asset("style.css"),
        "SCRIPT": _asset("questionnaire.js"),
        "DESIGN_JSON": design_json,
        "TITLE": html.escape(title),
    }
    # One pass, so that nothing inserted is itself searched for markers.
    return re.sub(r"\{\{(STYLE|SCRIPT|DESIGN_JSON|TITLE)\}\}", lambda m: parts[m[1]], page)


def _write_text_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def write_study(
    out_dir: str | os.PathLike,
    design: Mapping,
    key: Mapping,
    key_path: str | os.PathLike,
    video_files: Mapping[tuple[str, str, bool] | str, str | os.PathLike],
    title: str = "Talking-head questionnaire",
) -> dict[str, Path]:
    """Write the study folder and the key; return their paths.

    ``out_dir`` gets ``index.html``, ``design.json`` and ``videos/<stimulus name>``
    (copies; other files in ``videos/`` are removed, so the folder holds exactly
    this study). ``key_path`` gets the key and must lie outside ``out_dir`` (the
    folder is what respondents receive). ``video_files`` maps ``(clip, method,
    voice)`` -- ``voice=False``: the silent rendering -- or a stimulus name to an
    MP4 file; see :func:`required_videos`.
    """
    check_design(design, key)
    out_dir = Path(out_dir)
    key_path = Path(key_path)
    if key_path.resolve().is_relative_to(out_dir.resolve()):
        raise InputError(
            f"{key_path}: the key must not lie inside the study folder {out_dir} "
            "(respondents would see which method is which)"
        )
    needed = required_videos(key)
    sources: dict[str, Path] = {}
    missing = []
    for name, spec in sorted(needed.items()):
        src = video_files.get(name, video_files.get(spec))
        if src is None:
            missing.append(spec)
        else:
            sources[name] = Path(src)
    if missing:
        shown = ", ".join(f"{c}/{m}/{'voice' if v else 'silent'}" for c, m, v in missing[:5])
        raise InputError(f"write_study: no video given for {len(missing)} stimuli ({shown})")
    for name, src in sources.items():
        if not src.is_file():
            clip, method, _ = needed[name]
            raise InputError(f"{src}: video file not found (for {clip}/{method})")
    video_dir = out_dir / design["video_dir"]
    video_dir.mkdir(parents=True, exist_ok=True)
    for old in video_dir.iterdir():
        if old.name not in needed and old.is_file():
            old.unlink()
    for name, src in sources.items():
        dst = video_dir / name
        tmp = dst.with_name(dst.name + ".tmp")
        shutil.copyfile(src, tmp)
        os.replace(tmp, dst)
    index = out_dir / "index.html"
    _write_text_atomic(index, render_questionnaire(design, title=title))
    design_path = out_dir / "design.json"
    _write_text_atomic(design_path, json.dumps(design, indent=1, sort_keys=True) + "\n")
    _write_text_atomic(key_path, json.dumps(key, indent=1, sort_keys=True) + "\n")
    return {"index": index, "design": design_path, "key": key_path, "videos": video_dir}


def screenshot_page(
    html_path: str | os.PathLike,
    png_path: str | os.PathLike,
    respondent_id: str | None = "screenshot",
    item_index: int = 0,
    width: int = 1000,
    height: int = 900,
    chromium: str = "/usr/bin/chromium",
    settle_ms: int = 2500,
) -> Path:
    """Save a PNG of the questionnaire page in headless Chromium (needs ``playwright``).

    With ``respondent_id`` the page is started and shows the respondent's item
    ``item_index`` (0-based in their order; answers are left empty); with ``None``
    the start screen is shown.
    """
    try:
        from playwright.sync_api import sync_playwright
    except ImportError as exc:
        raise InputError("screenshot_page: the playwright package is not installed") from exc
    html_path = Path(html_path).resolve()
    if not html_path.is_file():
        raise InputError(f"{html_path}: questionnaire page not found")
    if not Path(chromium).is_file():
        raise InputError(f"{chromium}: chromium not found (apt-get install chromium)")
    png_path = Path(png_path)
    png_path.parent.mkdir(parents=True, exist_ok=True)
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=chromium, args=BROWSER_ARGS)
        try:
            page = browser.new_page(viewport={"width": width, "height": height})
            page.goto(html_path.as_uri())
            if respondent_id is not None:
                page.fill("#respondent-id", respondent_id)
                page.click("#start-btn")
                if item_index and not page.evaluate(f"window.thQuestionnaire.goto({item_index})"):
                    raise InputError(f"screenshot_page: no item {item_index} in the questionnaire")
                # Wait until every video can play through (its first frame shows); a
                # broken video is shown as it is. Chromium's controls keep a loading
                # spinner for about two seconds more: ``settle_ms`` waits that out.
                page.wait_for_function(
                    "Array.from(document.querySelectorAll('video'))"
                    ".every(v => v.readyState >= 4 || v.error)",
                    timeout=15_000,
                )
                page.wait_for_timeout(settle_ms)
            tmp = png_path.with_name(png_path.name + ".tmp.png")
            page.screenshot(path=str(tmp), full_page=True)
            os.replace(tmp, png_path)
        finally:
            browser.close()
    return png_path


BROWSER_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


# --------------------------------------------------------------------------- answers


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
        if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 5:
            raise ValueError(f"item {item_id}: {question} rating {value!r} is not 1..5")
    return slot, value


def _read_answer_file(path: Path, design: Mapping, expected: Mapping) -> dict:
    """Parse and validate one file; raise ``ValueError(reason)`` if it is not usable."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as exc:
        raise ValueError("malformed: not UTF-8 text") from exc
    except json.JSONDecodeError as exc:
        raise ValueError(f"malformed: not valid JSON ({exc.msg}, line {exc.lineno})") from exc
    if not isinstance(doc, Mapping) or doc.get("format") != ANSWERS_FORMAT:
        raise ValueError(f"malformed: not a questionnaire answer file (format {ANSWERS_FORMAT!r})")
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


# --------------------------------------------------------------------------- analysis


def _wilcoxon_paired(a: np.ndarray, b: np.ndarray) -> dict:
    from scipy import stats

    d = a - b
    out = {
        "test": "Wilcoxon signed-rank on per-respondent mean ratings (two-sided)",
        "n": int(len(d)),
        "n_zero_differences": int(np.sum(d == 0)),
        "mean_difference": float(np.mean(d)) if len(d) else None,
        "median_difference": float(np.median(d)) if len(d) else None,
        "statistic": None,
        "p_value": None,
    }
    if np.count_nonzero(d) == 0:
        out["note"] = "no respondent rated the methods differently: no test"
        return out
    res = stats.wilcoxon(a, b)
    out["statistic"] = float(res.statistic)
    out["p_value"] = float(res.pvalue)
    return out


def analyse(answers: pd.DataFrame, key: Mapping, ci_level: float = 0.95) -> dict:
    """The paper's results from a :func:`load_answers` table (JSON-able dict).

    - ``emotion`` (item i, Fig. 6): per method (control first) the confusion
      matrix ``confusion[method][true][answered]`` over :data:`EMOTION_CODES`,
      accuracy, n, and an exact one-sided binomial test of accuracy against chance (1/7).
    - ``preference`` (item ii): ``per_respondent`` -- respondents who chose the
      proposed method in most of their pairs (ties left out) with an exact
      two-sided binomial test against 1/2 and a Clopper-Pearson interval (the
      paper's "77 % of subjects"); ``per_judgement`` -- share over all pair
      judgements (not independent; descriptive only).
    - ``compatibility`` / ``naturalness`` (items iii, iv; Figs. 7, 8): counts of
      each rating 1..5 per method, means, and a Wilcoxon signed-rank test on
      per-respondent mean ratings (proposed vs comparative).
    """
    from scipy import stats

    proposed, comparative = key["methods"]
    silent_methods = ([key["control"]] if key.get("control") else []) + [proposed, comparative]
    n_resp = int(answers["respondent_id"].nunique()) if len(answers) else 0
    out: dict = {
        "status": answers.attrs.get("status", f"{n_resp} respondents"),
        "design_id": key["design_id"],
        "n_respondents": n_resp,
        "methods": {"proposed": proposed, "comparative": comparative},
        "emotion": None,
        "preference": None,
        "compatibility": None,
        "naturalness": None,
        "paper": dict(PAPER_PREFERENCE),
    }
    if n_resp == 0:
        return out

    emo = answers[answers["question"] == "emotion"]
    index = {c: i for i, c in enumerate(EMOTION_CODES)}
    chance = 1.0 / len(EMOTION_CODES)
    section: dict = {"labels": list(EMOTION_CODES), "methods": silent_methods, "chance": chance}
    section.update(confusion={}, accuracy={}, n={}, binomial_vs_chance={})
    for m in silent_methods:
        rows = emo[emo["method"] == m]
        cm = np.zeros((len(EMOTION_CODES),) * 2, dtype=int)
        for t, c in zip(rows["emotion"], rows["choice"], strict=True):
            cm[index[t], index[c]] += 1
        n, k = int(cm.sum()), int(np.trace(cm))
        section["confusion"][m] = cm.tolist()
        section["n"][m] = n
        section["accuracy"][m] = k / n if n else None
        if n:
            bt = stats.binomtest(k, n, chance, alternative="greater")
            section["binomial_vs_chance"][m] = {"k": k, "n": n, "p_value": float(bt.pvalue)}
    out["emotion"] = section

    better = answers[answers["question"] == "better"]
    per_resp = better.groupby("respondent_id")["method"].agg(
        lambda s: (int((s == proposed).sum()), len(s))
    )
    k_total = int((better["method"] == proposed).sum())
    wins = sum(1 for k, n in per_resp if 2 * k > n)
    losses = sum(1 for k, n in per_resp if 2 * k < n)
    ties = len(per_resp) - wins - losses
    pref: dict = {
        "per_judgement": {
            "k": k_total,
            "n": int(len(better)),
            "share": k_total / len(better) if len(better) else None,
        },
        "per_respondent": {"k": wins, "n": wins + losses, "ties": ties},
    }
    if wins + losses:
        bt = stats.binomtest(wins, wins + losses, 0.5)
        ci = bt.proportion_ci(confidence_level=ci_level, method="exact")
        pref["per_respondent"].update(
            share=wins / (wins + losses),
            p_value=float(bt.pvalue),
            ci_low=float(ci.low),
            ci_high=float(ci.high),
            ci_level=ci_level,
            test="exact two-sided binomial test against 1/2; Clopper-Pearson interval",
        )
    out["preference"] = pref

    for q in RATING_QUESTIONS:
        rows = answers[answers["question"] == q]
        dist, props, means = {}, {}, {}
        for m in (proposed, comparative):
            r = rows.loc[rows["method"] == m, "rating"].astype(int)
            counts = [int((r == v).sum()) for v in range(1, SCALE_POINTS + 1)]
            dist[m] = counts
            props[m] = [c / len(r) for c in counts] if len(r) else None
            means[m] = float(r.mean()) if len(r) else None
        per = rows.pivot_table(
            index="respondent_id", columns="method", values="rating", aggfunc="mean"
        )
        a, b = per[proposed].to_numpy(float), per[comparative].to_numpy(float)
        out[q] = {
            "scale": list(range(1, SCALE_POINTS + 1)),
            "counts": dist,
            "proportions": props,
            "mean": means,
            "paired_test": _wilcoxon_paired(a, b),
        }
    return out


# --------------------------------------------------------------------------- figures


def _figure(width: float, height: float):
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), dpi=110, layout="constrained")


def _save(fig, path: str | os.PathLike) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp" + path.suffix)
    fig.savefig(tmp, metadata={"Software": None} if path.suffix == ".png" else None)
    os.replace(tmp, path)
    return path


def _placeholder(path, title: str, status: str) -> Path:
    fig = _figure(6, 3)
    ax = fig.add_subplot()
    ax.axis("off")
    ax.set_title(title)
    ax.text(0.5, 0.5, f"No questionnaire results: {status}", ha="center", va="center")
    return _save(fig, path)


def plot_fig6(results: Mapping, path: str | os.PathLike, labels: Mapping | None = None) -> Path:
    """Fig. 6: emotion confusion matrices of item (i), one panel per method (PNG/PDF)."""
    title = "Emotion estimation from silent talking heads (item i)"
    sec = results.get("emotion")
    if not sec:
        return _placeholder(path, title, results.get("status", "no answers"))
    labels = labels or {}
    methods = sec["methods"]
    fig = _figure(3.6 * len(methods), 3.9)
    axes = fig.subplots(1, len(methods), squeeze=False)[0]
    names = [EMOTIONS[c] for c in sec["labels"]]
    for ax, m in zip(axes, methods, strict=True):
        cm = np.asarray(sec["confusion"][m], dtype=float)
        rows = cm.sum(axis=1, keepdims=True)
        share = np.divide(cm, rows, out=np.zeros_like(cm), where=rows > 0)
        ax.imshow(share, vmin=0, vmax=1, cmap="Blues")
        for i in range(cm.shape[0]):
            for j in range(cm.shape[1]):
                if cm[i, j]:
                    colour = "white" if share[i, j] > 0.6 else "black"
                    ax.text(j, i, int(cm[i, j]), ha="center", va="center", fontsize=7, c=colour)
        ax.set_xticks(range(len(names)), names, rotation=60, ha="right", fontsize=7)
        ax.set_yticks(range(len(names)), names, fontsize=7)
        ax.set_xlabel("answered")
        ax.set_ylabel("true emotion")
        acc = sec["accuracy"][m]
        acc_text = "n/a" if acc is None else f"{100 * acc:.0f} %"
        ax.set_title(f"{labels.get(m, m)}: accuracy {acc_text} (n={sec['n'][m]})", fontsize=9)
    fig.suptitle(f"{title}, {results['n_respondents']} respondents", fontsize=10)
    return _save(fig, path)


def plot_rating_distribution(
    results: Mapping, question: str, path: str | os.PathLike, labels: Mapping | None = None
) -> Path:
    """Stacked bars of the five-point ratings per method (Fig. 7: compatibility, 8: naturalness)."""
    if question not in RATING_QUESTIONS:
        raise InputError(f"plot_rating_distribution: question {question!r} is not a rating")
    part = PART_OF_QUESTION[question]
    title = f"Degree of {question} (item {part}, five-point scale)"
    sec = results.get(question)
    if not sec:
        return _placeholder(path, title, results.get("status", "no answers"))
    labels = labels or {}
    methods = [results["methods"]["proposed"], results["methods"]["comparative"]]
    fig = _figure(7, 2.8)
    ax = fig.add_subplot()
    colours = ["#b2182b", "#ef8a62", "#d9d9d9", "#67a9cf", "#2166ac"]
    for row, m in enumerate(methods):
        props = sec["proportions"][m] or [0.0] * SCALE_POINTS
        left = 0.0
        for v, (p, c) in enumerate(zip(props, sec["counts"][m], strict=True), start=1):
            ax.barh(row, p, left=left, color=colours[v - 1], label=str(v) if row == 0 else None)
            if c:
                ax.text(left + p / 2, row, str(c), ha="center", va="center", fontsize=8)
            left += p
    ax.set_yticks(
        range(len(methods)),
        [f"{labels.get(m, m)}\nmean {sec['mean'][m]:.2f}" for m in methods],
    )
    ax.invert_yaxis()
    ax.set_xlim(0, 1)
    ax.set_xlabel("share of ratings")
    test = sec["paired_test"]
    p_text = "n/a" if test["p_value"] is None else f"{test['p_value']:.3g}"
    anchors = SCALE_ANCHORS[question]
    ax.legend(
        title=f"1 = {anchors[0]}, 5 = {anchors[1]}",
        ncols=5,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.35),
        fontsize=8,
        title_fontsize=8,
    )
    ax.set_title(
        f"{title}; {results['n_respondents']} respondents, Wilcoxon p = {p_text}", fontsize=9
    )
    return _save(fig, path)


def plot_fig7(results: Mapping, path: str | os.PathLike, labels: Mapping | None = None) -> Path:
    """Fig. 7: compatibility of video and voice (item iii)."""
    return plot_rating_distribution(results, "compatibility", path, labels)


def plot_fig8(results: Mapping, path: str | os.PathLike, labels: Mapping | None = None) -> Path:
    """Fig. 8: naturalness (item iv)."""
    return plot_rating_distribution(results, "naturalness", path, labels)
