"""The study design: blinded stimuli, the key that unblinds them, and each respondent's order.

:func:`make_study_design` pairs and blinds the stimuli and returns ``(design, key)``;
:func:`check_design` checks that a design (and key) are well-formed and belong together;
:func:`presentation_order` is the order the page shows the items to one respondent, computed
with the same PRNG as the page's JavaScript (``study/assets/questionnaire.js``).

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
respondent_id`` (UTF-8, id trimmed).
"""

from __future__ import annotations

import hashlib
import json
import math
import random
from collections.abc import Callable, Mapping, Sequence

from talkinghead.errors import InputError
from talkinghead.io import check_header, file_header
from talkinghead.savee import EMOTION_CODES, EMOTIONS

DESIGN_FORMAT = "talkinghead-study-design"
DESIGN_VERSION = 1
KEY_FORMAT = "talkinghead-study-key"
KEY_VERSION = 1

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

_REMEDY = "make the study again (the questionnaire rule)"
_M32 = 0xFFFFFFFF


def _design_hash(design: Mapping, key: Mapping) -> str:
    """Hash of the design and its key (each without ``design_id``): ties answers to a key."""
    body = [{k: v for k, v in d.items() if k != "design_id"} for d in (design, key)]
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _check_inputs(clips: list[str], emotions: Mapping[str, str], methods: list[str], control):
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
    if len(methods) != 2 or methods[0] == methods[1]:
        raise InputError(f"make_study_design: need two different methods, got {methods}")
    if control is not None and control in methods:
        raise InputError(f"make_study_design: control {control!r} is also a compared method")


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
    methods = list(methods)
    _check_inputs(clips, emotions, methods, control)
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

    design = file_header(
        DESIGN_FORMAT,
        DESIGN_VERSION,
        video_dir="videos",
        emotions=[{"code": c, "label": EMOTIONS[c]} for c in EMOTION_CODES],
        questions=dict(QUESTIONS),
        scale={"points": SCALE_POINTS, **{k: list(v) for k, v in SCALE_ANCHORS.items()}},
        items=items,
    )
    key = file_header(
        KEY_FORMAT,
        KEY_VERSION,
        seed=seed,
        methods=methods,
        control=control,
        stimuli=stimuli,
        items=key_items,
    )
    design_id = _design_hash(design, key)
    return {**design, "design_id": design_id}, {**key, "design_id": design_id}


def check_design(design: Mapping, key: Mapping | None = None, where: str = "design") -> None:
    """Raise :class:`InputError` unless ``design`` (and ``key``) are well-formed and match."""
    check_header(design, DESIGN_FORMAT, DESIGN_VERSION, where, _REMEDY)
    for field in ("design_id", "items", "emotions", "questions", "scale", "video_dir"):
        if field not in design:
            raise InputError(f"{where}: the design has no {field!r}")
    if key is None:
        return
    check_header(key, KEY_FORMAT, KEY_VERSION, f"{where}: key", _REMEDY)
    if key.get("design_id") != design["design_id"]:
        raise InputError(
            f"{where}: key is for design {key.get('design_id')!r}, "
            f"the design is {design['design_id']!r}"
        )
    if design["design_id"] != _design_hash(design, key):
        raise InputError(f"{where}: design_id does not match the design and key (edited?)")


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
    """32-bit FNV-1a hash of ``data``."""
    h = 0x811C9DC5
    for b in data:
        h = ((h ^ b) * 0x01000193) & _M32
    return h


def _mulberry32(seed: int) -> Callable[[], float]:
    """mulberry32: a function returning the next number in [0, 1) (as JavaScript's)."""
    a = seed & _M32

    def rand() -> float:
        nonlocal a
        a = (a + 0x6D2B79F5) & _M32
        t = ((a ^ (a >> 15)) * (1 | a)) & _M32
        t = ((t + ((t ^ (t >> 7)) * (61 | t))) & _M32) ^ t
        return (t ^ (t >> 14)) / 4294967296

    return rand


def _shuffled(values: list, rand: Callable[[], float]) -> list:
    """Fisher-Yates shuffle of a copy of ``values`` driven by ``rand``."""
    out = list(values)
    for i in range(len(out) - 1, 0, -1):
        j = math.floor(rand() * (i + 1))
        out[i], out[j] = out[j], out[i]
    return out
