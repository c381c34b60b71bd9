"""Reading speech from any common file: mono float32 at a chosen rate.

WAV and FLAC are read with soundfile; anything else (MP3, the audio track of a
video) is decoded with the ffmpeg binary bundled by ``imageio-ffmpeg``.
"""

from __future__ import annotations

import os
import subprocess
from math import gcd
from pathlib import Path

import numpy as np
import soundfile as sf
from scipy.signal import resample_poly

from talkinghead.errors import InputError


def ffmpeg_exe() -> str:
    """Path of the ffmpeg binary that ships inside ``imageio-ffmpeg``."""
    import imageio_ffmpeg

    return imageio_ffmpeg.get_ffmpeg_exe()


def to_mono(signal: np.ndarray) -> np.ndarray:
    """Average channels: ``(samples,)`` or ``(samples, channels)`` -> ``(samples,)`` float32."""
    signal = np.asarray(signal, dtype=np.float32)
    return signal.mean(axis=1) if signal.ndim == 2 else signal


def resample(signal: np.ndarray, sr_in: int, sr_out: int) -> np.ndarray:
    """Resample a mono signal from ``sr_in`` to ``sr_out`` Hz (polyphase, anti-aliased)."""
    if sr_in == sr_out:
        return np.asarray(signal, dtype=np.float32)
    g = gcd(int(sr_in), int(sr_out))
    return resample_poly(signal, sr_out // g, sr_in // g).astype(np.float32)


def _decode_with_ffmpeg(path: Path, sr: int | None) -> tuple[np.ndarray, int]:
    rate = sr or 44100
    cmd = [ffmpeg_exe(), "-v", "error", "-nostdin", "-i", str(path), "-vn", "-ac", "1"]
    cmd += ["-ar", str(rate), "-f", "f32le", "-"]
    proc = subprocess.run(cmd, capture_output=True)
    if proc.returncode != 0:
        msg = proc.stderr.decode(errors="replace").strip().splitlines()
        reason = msg[-1] if msg else "ffmpeg failed"
        no_audio = ("does not contain any stream", "matches no streams", "Output file is empty")
        if any(marker in line for line in msg for marker in no_audio):
            reason = "the file has no audio track"
        raise InputError(f"{path}: cannot read audio ({reason})")
    signal = np.frombuffer(proc.stdout, dtype=np.float32).copy()
    if signal.size == 0:
        raise InputError(f"{path}: the file has no audio track")
    return signal, rate


def load_audio(path: str | os.PathLike, sr: int | None = None) -> tuple[np.ndarray, int]:
    """Read speech as mono float32 in [-1, 1].

    Parameters
    ----------
    path : any file soundfile or ffmpeg can decode (WAV, FLAC, MP3, a video's audio).
    sr : target rate in Hz; ``None`` keeps the file's own rate.

    Returns
    -------
    signal : ``(samples,)`` float32
    sr : its sample rate in Hz
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: audio file not found")
    try:
        data, rate = sf.read(str(path), dtype="float32", always_2d=False)
        signal = to_mono(data)
    except (sf.LibsndfileError, RuntimeError, TypeError):
        signal, rate = _decode_with_ffmpeg(path, sr)
    if signal.size == 0:
        raise InputError(f"{path}: the audio is empty")
    if sr is not None and rate != sr:
        signal, rate = resample(signal, rate, sr), sr
    return signal, int(rate)


def write_wav(path: str | os.PathLike, signal: np.ndarray, sr: int) -> None:
    """Write mono float audio as 16-bit PCM WAV, atomically (temporary name, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.wav")
    sf.write(str(tmp), np.clip(signal, -1.0, 1.0), int(sr), subtype="PCM_16")
    os.replace(tmp, path)
