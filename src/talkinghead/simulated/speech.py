"""Festival speech synthesis with controlled phone durations and F0 (kal diphone voice, 16 kHz).

Two passes per utterance. Pass 1 runs Festival's own front end on the text and
returns phones (name, end time, word index, vowel flag, lexical stress) and the
F0 targets of its intonation model. The caller then rewrites durations and F0
(emotion, stress, contour) and pass 2 resynthesises the diphones from that
segment list and an F0 track (``utt.resynth`` style: ``SegF0`` utterance).
"""

from __future__ import annotations

import functools
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import soundfile as sf

from talkinghead.errors import InputError

FESTIVAL_SR = 16000
VOICE = "voice_kal_diphone"
SILENCE = "pau"
_MISSING = "Festival not found: install festival festvox-kallpc16k"


@dataclass(frozen=True)
class Phones:
    """Festival's phone sequence of an utterance.

    ``names`` (P,) phone names (radio phone set, ``pau`` for silence); ``ends`` (P,)
    end times in seconds (the first phone starts at 0); ``word`` (P,) index of the
    word a phone belongs to (-1 for pauses); ``vowel`` (P,) bool; ``stress`` (P,)
    lexical stress of the phone's syllable (0/1).
    """

    names: tuple[str, ...]
    ends: np.ndarray
    word: np.ndarray
    vowel: np.ndarray
    stress: np.ndarray

    @property
    def starts(self) -> np.ndarray:
        return np.concatenate([[0.0], self.ends[:-1]])


def _festival_exe() -> str | None:
    return shutil.which("festival")


@functools.lru_cache(maxsize=1)
def _voice_works(exe: str) -> bool:
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / "check.scm"
        script.write_text(f'({VOICE})\n(format t "VOICE_OK\\n")\n')
        try:
            proc = subprocess.run(
                [exe, "--batch", str(script)], capture_output=True, text=True, timeout=60
            )
        except (OSError, subprocess.TimeoutExpired):
            return False
    return "VOICE_OK" in proc.stdout and "SIOD ERROR" not in proc.stderr + proc.stdout


def check_tts() -> None:
    """Raise :class:`InputError` unless Festival and its kal diphone voice are installed."""
    exe = _festival_exe()
    if exe is None or not _voice_works(exe):
        raise InputError(_MISSING)


def scheme_string(text: str) -> str:
    """``text`` as a Scheme string literal for a Festival script."""
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def run_festival(script: str, tmp: Path, voice: str = VOICE, timeout: float = 120.0) -> str:
    """Run a Festival ``script`` (Scheme) in folder ``tmp``; its standard output. A missing
    Festival or ``voice`` is an :class:`InputError`, any other failure a ``RuntimeError``."""
    exe = _festival_exe()
    if exe is None:
        raise InputError(_MISSING)
    path = tmp / "script.scm"
    path.write_text(script)
    proc = subprocess.run(
        [exe, "--batch", str(path)], capture_output=True, text=True, cwd=tmp, timeout=timeout
    )
    if proc.returncode != 0 or "SIOD ERROR" in proc.stdout + proc.stderr:
        if "unbound variable" in proc.stdout + proc.stderr and voice in proc.stdout + proc.stderr:
            raise InputError(_MISSING if voice == VOICE else f"Festival voice {voice} is missing")
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-3:]
        raise RuntimeError(f"festival failed: {' | '.join(tail)}")
    return proc.stdout


def festival_phones(
    text: str, duration_stretch: float = 1.0, voice: str = VOICE
) -> tuple[Phones, np.ndarray]:
    """Pass 1: phones of ``text`` and Festival's F0 targets ``(n, 2)`` (time s, Hz).

    ``duration_stretch`` is Festival's ``Duration_Stretch`` (> 1 speaks slower).
    Words are numbered in order of Festival's Word relation.
    """
    script = f"""({voice})
(Parameter.set 'Duration_Stretch {float(duration_stretch):.6f})
(set! u (Utterance Text {scheme_string(text)}))
(utt.synth u)
(mapcar (lambda (w) (format t "WORD %s\\n" (item.feat w "id"))) (utt.relation.items u 'Word))
(mapcar (lambda (s) (format t "SEG %s %f %s %s %s\\n" (item.name s) (item.feat s "end")
  (item.feat s "R:SylStructure.parent.parent.id") (item.feat s "ph_vc")
  (item.feat s "R:SylStructure.parent.stress"))) (utt.relation.items u 'Segment))
(mapcar (lambda (tg) (format t "TGT %f %f\\n" (item.feat tg "pos") (item.feat tg "f0")))
  (utt.relation.leafs u 'Target))
"""
    with tempfile.TemporaryDirectory() as tmp:
        out = run_festival(script, Path(tmp), voice)
    word_ids: list[str] = []
    names, ends, word, vowel, stress, targets = [], [], [], [], [], []
    for line in out.splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "WORD":
            word_ids.append(parts[1])
        elif parts[0] == "SEG":
            names.append(parts[1])
            ends.append(float(parts[2]))
            word.append(word_ids.index(parts[3]) if parts[3] in word_ids else -1)
            vowel.append(parts[4] == "+")
            stress.append(int(parts[5]) if parts[5].isdigit() else 0)
        elif parts[0] == "TGT":
            targets.append((float(parts[1]), float(parts[2])))
    if not names:
        raise InputError(f"{text!r}: Festival produced no phones")
    phones = Phones(
        tuple(names),
        np.array(ends),
        np.array(word, dtype=int),
        np.array(vowel, dtype=bool),
        np.array(stress, dtype=int),
    )
    return phones, np.array(targets, dtype=float).reshape(-1, 2)


def festival_resynth(
    names: tuple[str, ...],
    ends: np.ndarray,
    f0_times: np.ndarray,
    f0_hz: np.ndarray,
    voice: str = VOICE,
) -> np.ndarray:
    """Pass 2: diphone synthesis of phones ``names`` ending at ``ends`` (s) with F0 track.

    ``f0_times`` (n,) equally spaced seconds and ``f0_hz`` (n,) give the pitch.
    Returns the waveform ``(round(ends[-1] * 16000),)`` float32 in [-1, 1].
    """
    header = [
        "EST_File Track",
        "DataType ascii",
        f"NumFrames {len(f0_times)}",
        "NumChannels 1",
        "NumAuxChannels 0",
        "EqualSpace 1",
        "BreaksPresent true",
        "CommentChar ;",
        "EST_Header_End",
    ]
    track = header + [f"{t:.5f} 1 {f:.3f}" for t, f in zip(f0_times, f0_hz, strict=True)]
    lab = ["#"] + [f"{e:.6f} 100 {n}" for n, e in zip(names, ends, strict=True)]
    with tempfile.TemporaryDirectory() as tmp:
        tmp_path = Path(tmp)
        (tmp_path / "segs.lab").write_text("\n".join(lab) + "\n")
        (tmp_path / "f0.track").write_text("\n".join(track) + "\n")
        script = f"""({voice})
(set! u (Utterance SegF0 nil))
(utt.relation.load u 'Segment "segs.lab")
(utt.relation.create u 'f0)
(set! f0_item (utt.relation.append u 'f0))
(item.set_feat f0_item "name" "f0")
(item.set_feat f0_item "f0" (track.load "f0.track"))
(Wave_Synth u)
(utt.save.wave u "out.wav" 'riff)
"""
        run_festival(script, tmp_path, voice)
        wave, sr = sf.read(str(tmp_path / "out.wav"), dtype="float32")
    if sr != FESTIVAL_SR:
        raise RuntimeError(f"festival wrote {sr} Hz, expected {FESTIVAL_SR}")
    n = int(round(ends[-1] * FESTIVAL_SR))
    out = np.zeros(n, np.float32)
    out[: min(n, wave.size)] = wave[:n]
    return out
