"""The plan of the generated corpus: which clips, with what text, emotion, stressed words,
prosody and affect, decided before anything is synthesised (:func:`plan_corpus`,
:func:`plan_clip`, :func:`plan_from_config`). Each clip's random streams come from ``(seed,
speaker, clip id)`` (:func:`clip_seed`), so a plan is the same on every run."""

from __future__ import annotations

import hashlib
import re
from dataclasses import asdict, dataclass
from importlib import resources

import numpy as np

from talkinghead.errors import InputError
from talkinghead.savee import EMOTION_CODES, EMOTIONS, split_clips
from talkinghead.simulated.affect import (
    Couplings,
)
from talkinghead.simulated.prosody import (
    Prosody,
    draw_prosody,
)

DEFAULT_SPEAKER = "SYN"
LEAD_SILENCE_S = 0.35
TRAIL_SILENCE_S = 0.515
_CODE_OF = {name: code for code, name in EMOTIONS.items()}
_FUNCTION_WORDS = frozenset(
    "a an the and or but if so of to in on at by for with from into onto over under is "
    "are was were be been am i you he she it we they me my your his her its our their "
    "this that these those there here as than then do does did have has had not no "
    "yes who what when how all some any each every too very can will would should".split()
)


@dataclass(frozen=True)
class ClipPlan:
    """Everything needed to generate one clip, decided before any synthesis.

    clip_id: SAVEE video name (``a1``); emotion_code: ``a`` ... ``su``; number:
    1-based; text: the sentence; group: ``common``, ``specific:<code>`` or
    ``generic``; stressed_words: indices into :attr:`words`; prosody: the clip's
    prosody; affect: the utterance's affect level shared by voice and face (standard
    normal within the emotion, :mod:`talkinghead.simulated.affect`); face_affect: the
    level of the face's independent affect (never heard); couplings: how the face
    follows the voice; seed: the clip's own seed; split: ``train``, ``val`` or ``test``.
    """

    speaker: str
    clip_id: str
    emotion_code: str
    number: int
    text: str
    group: str
    stressed_words: tuple[int, ...]
    prosody: Prosody
    affect: float
    face_affect: float
    couplings: Couplings
    seed: int
    split: str

    @property
    def emotion(self) -> str:
        """Emotion name, e.g. ``anger``."""
        return EMOTIONS[self.emotion_code]

    @property
    def audio_stem(self) -> str:
        """Audio and label file name without extension, e.g. ``a01``."""
        return f"{self.emotion_code}{self.number:02d}"

    @property
    def words(self) -> tuple[str, ...]:
        return tuple(split_words(self.text))

    def to_dict(self) -> dict:
        """A JSON-friendly dict (for manifests and logs)."""
        out = asdict(self)
        out["emotion"] = self.emotion
        out["stressed_words"] = list(self.stressed_words)
        out["stressed_text"] = [self.words[i] for i in self.stressed_words]
        return out


def split_words(text: str) -> list[str]:
    """Written words of a sentence (letters and apostrophes), as Festival counts them."""
    return re.findall(r"[A-Za-z']+", text)


def clip_seed(seed: int, speaker: str, clip_id: str) -> int:
    """A clip's own seed from the corpus seed, speaker and clip id (stable across runs)."""
    digest = hashlib.sha256(f"{int(seed)}:{speaker}:{clip_id}".encode()).digest()
    return int.from_bytes(digest[:8], "little") & ((1 << 63) - 1)


def load_sentences() -> dict[str, list[str]]:
    """The packaged sentence list: ``{"common": [...], "specific:a": [...], "generic": [...]}``."""
    text = resources.files("talkinghead.simulated").joinpath("sentences.txt").read_text()
    groups: dict[str, list[str]] = {}
    for line in text.splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        group, sentence = line.split("\t", 1)
        groups.setdefault(group.strip(), []).append(sentence.strip())
    return groups


def _emotion_code(emotion: str) -> str:
    if emotion in EMOTIONS:
        return emotion
    if emotion in _CODE_OF:
        return _CODE_OF[emotion]
    names = ", ".join(EMOTIONS.values())
    raise InputError(f"emotion {emotion!r}: unknown (use one of {names} or their SAVEE codes)")


def _choose_stress(words: list[str], rng: np.random.Generator) -> tuple[int, ...]:
    content = [i for i, w in enumerate(words) if w.lower() not in _FUNCTION_WORDS and len(w) > 2]
    pool = content or list(range(len(words)))
    k = min(len(pool), 1 + int(rng.random() < 0.5))
    return tuple(sorted(int(i) for i in rng.choice(pool, size=k, replace=False)))


def _check_silences(lead_silence_s: float, trail_silence_s: float) -> None:
    for name, value in (("lead_silence_s", lead_silence_s), ("trail_silence_s", trail_silence_s)):
        if not (0.05 <= value <= 5.0):
            raise InputError(f"{name}={value}: must lie between 0.05 and 5 seconds")


def _make_plan(
    speaker: str, code: str, number: int, text: str, group: str, seed: int, split: str,
    lead_silence_s: float, trail_silence_s: float, stressed_words: tuple[int, ...] | None,
    couplings: Couplings | None = None, affect: float | None = None,
) -> ClipPlan:  # fmt: skip
    clip_id = f"{code}{number}"
    own_seed = clip_seed(seed, speaker, clip_id)
    rng = np.random.default_rng([own_seed, 0])
    words = split_words(text)
    if not words:
        raise InputError(f"text {text!r}: no words to speak")
    stress = _choose_stress(words, rng) if stressed_words is None else tuple(stressed_words)
    if any(not 0 <= i < len(words) for i in stress):
        raise InputError(f"stressed_words={stress}: indices must lie in 0..{len(words) - 1}")
    affect_rng = np.random.default_rng([own_seed, 5])
    drawn, face_affect = (float(v) for v in affect_rng.standard_normal(2))
    affect = drawn if affect is None else float(affect)
    prosody = draw_prosody(EMOTIONS[code], rng, lead_silence_s, trail_silence_s, affect)
    return ClipPlan(speaker, clip_id, code, number, text, group, stress, prosody, affect,
                    face_affect, couplings or Couplings(), own_seed, split)  # fmt: skip


def plan_corpus(
    speaker: str = DEFAULT_SPEAKER,
    n_per_emotion: int = 15,
    n_neutral: int = 30,
    seed: int = 0,
    *,
    split_seed: int = 0,
    n_val: int = 6,
    n_test: int = 6,
    lead_silence_s: float = LEAD_SILENCE_S,
    trail_silence_s: float = TRAIL_SILENCE_S,
    sentences: str = "full",
    couplings: Couplings | None = None,
) -> list[ClipPlan]:
    """Lay out a SAVEE-shaped corpus: ``n_per_emotion`` clips of each of six emotions and
    ``n_neutral`` neutral ones (SAVEE: 15 and 30, 120 in all). Cheap: no synthesis.

    Sentences as in SAVEE's design: clips 1-3 of every emotion share the common
    sentences, clips 4-5 are the emotion's own sentences (which neutral repeats
    after its common ones), the rest generic sentences dealt out in turn. The text
    of each clip does not depend on ``seed``; stress and prosody do. The split
    comes from :func:`talkinghead.savee.split_clips` (``split_seed``, ``n_val``,
    ``n_test``). ``sentences="short"`` uses the packaged sentences of about a second
    (the first two shared by all emotions) for tiny test corpora. ``couplings``: how
    the face follows the voice (default :class:`Couplings`); every other draw
    of the plan is the same at any couplings.
    """
    if not isinstance(speaker, str) or not re.fullmatch(r"[A-Za-z0-9_]+", speaker):
        raise InputError(f"speaker={speaker!r}: use letters, digits and underscores")
    for name, value in (("n_per_emotion", n_per_emotion), ("n_neutral", n_neutral)):
        if not isinstance(value, int | np.integer) or value < 0 or value > 99:
            raise InputError(f"{name}={value!r}: must be a whole number from 0 to 99")
    if n_per_emotion + n_neutral == 0:
        raise InputError("plan_corpus: n_per_emotion and n_neutral are both 0 (no clips)")
    _check_silences(lead_silence_s, trail_silence_s)
    if sentences not in ("full", "short"):
        raise InputError(f"sentences={sentences!r}: use 'full' (SAVEE-like) or 'short'")
    groups = load_sentences()
    emotional = [c for c in EMOTION_CODES if c != "n"]
    if sentences == "short":
        common, generic = groups["short"][:2], groups["short"][2:]
        specific: dict[str, list[str]] = {c: [] for c in emotional}
    else:
        common, generic = groups["common"], groups["generic"]
        specific = {c: groups[f"specific:{c}"] for c in emotional}
    specific_all = [(s, f"specific:{c}") for c in emotional for s in specific[c]]
    texts: dict[str, list[tuple[str, str]]] = {}
    cursor = 0
    for code in EMOTION_CODES:
        count = n_neutral if code == "n" else n_per_emotion
        own = [(s, "common") for s in common]
        own += specific_all if code == "n" else [(s, f"specific:{code}") for s in specific[code]]
        chosen = own[:count]
        while len(chosen) < count:
            chosen.append((generic[cursor % len(generic)], "generic"))
            cursor += 1
        texts[code] = chosen
    clip_ids = [f"{code}{k + 1}" for code in EMOTION_CODES for k in range(len(texts[code]))]
    splits = split_clips(clip_ids, split_seed, n_val, n_test)
    plan = []
    for code in EMOTION_CODES:
        for k, (text, group) in enumerate(texts[code]):
            clip_id = f"{code}{k + 1}"
            plan.append(_make_plan(speaker, code, k + 1, text, group, seed, splits[clip_id],
                                   lead_silence_s, trail_silence_s, None,
                                   couplings))  # fmt: skip
    return plan


def plan_clip(
    text: str,
    emotion: str = "neutral",
    *,
    number: int = 1,
    speaker: str = DEFAULT_SPEAKER,
    seed: int = 0,
    stressed_words: tuple[int, ...] | None = None,
    split: str = "train",
    lead_silence_s: float = LEAD_SILENCE_S,
    trail_silence_s: float = TRAIL_SILENCE_S,
    couplings: Couplings | None = None,
    affect: float | None = None,
) -> ClipPlan:
    """Plan one clip of any text (e.g. short test clips); ``stressed_words=()`` stresses none;
    ``affect`` sets the shared affect level (default: drawn, standard normal)."""
    code = _emotion_code(emotion)
    if split not in ("train", "val", "test"):
        raise InputError(f"split={split!r}: must be train, val or test")
    if not isinstance(number, int | np.integer) or not 1 <= number <= 99:
        raise InputError(f"number={number!r}: must be a whole number from 1 to 99")
    _check_silences(lead_silence_s, trail_silence_s)
    return _make_plan(speaker, code, int(number), text, "custom", seed, split, lead_silence_s,
                      trail_silence_s, stressed_words, couplings, affect)  # fmt: skip


def plan_from_config(
    synthetic: dict, split: dict, speaker: str = DEFAULT_SPEAKER
) -> list[ClipPlan]:
    """:func:`plan_corpus` from the workflow's ``synthetic`` and ``split`` config sections."""
    return plan_corpus(
        speaker,
        synthetic["n_per_emotion"],
        synthetic["n_neutral"],
        synthetic["seed"],
        split_seed=split["seed"],
        n_val=split["n_val"],
        n_test=split["n_test"],
        sentences=synthetic.get("sentences", "full"),
        couplings=Couplings.from_config(synthetic.get("affect")),
    )
