"""Reading speech from any common file: mono float32 at a chosen rate.

WAV and FLAC are read with soundfile; anything else (MP3, the audio track of a
video) is decoded with the ffmpeg binary bundled by ``imageio-ffmpeg``.
"""

from __future__ import annotations

import os
import subprocess
from functools import lru_cache
from math import gcd
from pathlib import Path

import numpy as np
import soundfile as sf
from scipy.signal import firwin, resample_poly

from talkinghead.errors import InputError


class TruncatedAudioWarning(UserWarning):
    """A recording ends before its header says and was read anyway (``allow_truncated``)."""


def ffmpeg_exe() -> str:
    """Path of the ffmpeg binary that ships inside ``imageio-ffmpeg``."""
    import imageio_ffmpeg

    return imageio_ffmpeg.get_ffmpeg_exe()


def to_mono(signal: np.ndarray) -> np.ndarray:
    """Average channels: ``(samples,)`` or ``(samples, channels)`` -> ``(samples,)`` float32."""
    signal = np.asarray(signal, dtype=np.float32)
    return signal.mean(axis=1) if signal.ndim == 2 else signal


@lru_cache(maxsize=32)
def _resample_filter(up: int, down: int, dtype: str) -> np.ndarray:
    """The low-pass filter :func:`scipy.signal.resample_poly` designs for ``up / down`` (its
    default Kaiser window, cut-off and length), in ``dtype``: designed once per ratio, since
    the live streamer resamples a short buffer many times a second. Read-only."""
    max_rate = max(up, down)
    taps = firwin(2 * 10 * max_rate + 1, 1.0 / max_rate, window=("kaiser", 5.0))
    taps = taps.astype(dtype)
    taps.setflags(write=False)
    return taps


def resample(signal: np.ndarray, sr_in: int, sr_out: int) -> np.ndarray:
    """Resample a mono signal from ``sr_in`` to ``sr_out`` Hz (polyphase, anti-aliased:
    :func:`scipy.signal.resample_poly` with its default filter, designed once per ratio)."""
    if sr_in == sr_out:
        return np.asarray(signal, dtype=np.float32)
    g = gcd(int(sr_in), int(sr_out))
    up, down = int(sr_out) // g, int(sr_in) // g
    signal = np.asarray(signal)
    if signal.dtype.kind != "f":  # (the filter takes the signal's float type)
        return resample_poly(signal, up, down).astype(np.float32)
    taps = _resample_filter(up, down, signal.dtype.str)
    return resample_poly(signal, up, down, window=taps).astype(np.float32)


def _decode_with_ffmpeg(
    path: Path, sr: int | None, max_duration_s: float | None = None
) -> tuple[np.ndarray, int]:
    rate = sr or 44100
    cmd = [ffmpeg_exe(), "-v", "error", "-nostdin", "-i", str(path), "-vn", "-ac", "1"]
    if max_duration_s is not None:  # decode one second more than allowed: enough to tell
        cmd += ["-t", f"{max_duration_s + 1.0:.3f}"]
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


def wav_header_frames(path: str | os.PathLike) -> tuple[int, int] | None:
    """``(frames the header declares, frames the file holds)`` of a RIFF WAV file, read from
    its ``fmt `` and ``data`` chunk headers (no decoding); ``None`` for other files and for
    WAVs written as a stream (data size 0 or unknown)."""
    import struct

    path = Path(path)
    size = path.stat().st_size
    with path.open("rb") as f:
        head = f.read(12)
        if len(head) < 12 or head[:4] != b"RIFF" or head[8:12] != b"WAVE":
            return None
        block = None
        while True:
            chunk = f.read(8)
            if len(chunk) < 8:
                return None
            name, length = chunk[:4], struct.unpack("<I", chunk[4:])[0]
            if name == b"fmt ":
                fmt = f.read(length)
                if len(fmt) < 14:
                    return None
                block = struct.unpack("<H", fmt[12:14])[0]
                f.seek(length % 2, 1)
            elif name == b"data":
                if not block or length in (0, 0xFFFFFFFF):
                    return None
                return length // block, max(0, size - f.tell()) // block
            else:
                f.seek(length + length % 2, 1)


#: soundfile formats whose header gives the length reliably: a shorter file is truncated.
#: Others (MP3, Ogg) carry an estimate at best and are decoded as far as they go.
LENGTH_IN_HEADER = frozenset({"WAV", "WAVEX", "RF64", "W64", "FLAC", "AIFF", "CAF"})


def _read_soundfile(path: Path, frames: int | None = None) -> tuple[np.ndarray, int]:
    """Mono float32 samples and rate of a file soundfile reads (at most ``frames`` samples)."""
    try:
        data, rate = sf.read(
            str(path), frames=-1 if frames is None else frames, dtype="float32", always_2d=False
        )
    except (sf.LibsndfileError, RuntimeError) as exc:
        raise InputError(f"{path}: cannot read audio ({exc})") from exc
    return to_mono(data), rate


def load_audio(
    path: str | os.PathLike,
    sr: int | None = None,
    *,
    max_duration_s: float | None = None,
    allow_truncated: bool = False,
) -> tuple[np.ndarray, int]:
    """Read speech as mono float32 in [-1, 1].

    Parameters
    ----------
    path : any file soundfile or ffmpeg can decode (WAV, FLAC, MP3, a video's audio).
    sr : target rate in Hz; ``None`` keeps the file's own rate.
    max_duration_s : refuse a longer recording, from its header before decoding where it has
        one (WAV, FLAC), else after decoding at most one second more.
    allow_truncated : accept a WAV or FLAC file whose data stop before the length its header
        declares (a warning); by default that is an error. MP3 and Ogg files carry no reliable
        length: they are decoded as far as they go (:data:`LENGTH_IN_HEADER`).

    Returns
    -------
    signal : ``(samples,)`` float32
    sr : its sample rate in Hz
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: audio file not found")
    try:
        info = sf.info(str(path))
    except (sf.LibsndfileError, RuntimeError, TypeError):
        info = None
    if info is not None and info.format in LENGTH_IN_HEADER:
        declared = info.frames
        counts = wav_header_frames(path) if info.format == "WAV" else None
        if counts is not None:
            declared = max(declared, counts[0])
        _check_header(path, info.samplerate, declared, max_duration_s)
        signal, rate = _read_soundfile(path)
        held = counts[1] if counts is not None else signal.size
        if min(held, signal.size) < declared:
            message = (
                f"{path}: truncated: the header declares {declared / info.samplerate:.3f} s, "
                f"the file holds {min(held, signal.size) / info.samplerate:.3f} s"
            )
            if not allow_truncated:
                raise InputError(message + " (a damaged or incomplete file)")
            import warnings

            warnings.warn(message, TruncatedAudioWarning, stacklevel=2)
    elif info is not None:  # MP3, Ogg: no reliable length; decoded as far as they go
        _check_header(path, info.samplerate, 0, None)
        limit = None if max_duration_s is None else int((max_duration_s + 1) * info.samplerate)
        signal, rate = _read_soundfile(path, limit)
        if max_duration_s is not None and signal.size / rate > max_duration_s:
            raise InputError(f"{path}: longer than the limit of {max_duration_s:g} s")
    else:
        signal, rate = _decode_with_ffmpeg(path, sr, max_duration_s)
        if max_duration_s is not None and signal.size / rate > max_duration_s:
            raise InputError(f"{path}: longer than the limit of {max_duration_s:g} s")
    if signal.size == 0:
        raise InputError(f"{path}: the audio is empty")
    if sr is not None and rate != sr:
        signal, rate = resample(signal, rate, sr), sr
    return signal, int(rate)


#: Sample rates a recording may have, in Hz.
MIN_SAMPLE_RATE, MAX_SAMPLE_RATE = 8000, 192000
#: Full scale of 16-bit audio: float samples in [-1, 1] times this are 16-bit integers.
INT16_SCALE = 32768.0


def _check_header(path: Path, rate: int, frames: int, max_duration_s: float | None) -> None:
    if not MIN_SAMPLE_RATE <= rate <= MAX_SAMPLE_RATE:
        raise InputError(
            f"{path}: sample rate {rate} Hz outside the {MIN_SAMPLE_RATE}..{MAX_SAMPLE_RATE} Hz "
            "this program reads"
        )
    if max_duration_s is not None and frames / rate > max_duration_s:
        raise InputError(
            f"{path}: {frames / rate:.1f} s of audio (from its header) exceeds the limit of "
            f"{max_duration_s:g} s"
        )


def write_wav(path: str | os.PathLike, signal: np.ndarray, sr: int) -> None:
    """Write mono float audio as 16-bit PCM WAV, atomically (temporary name, then rename)."""
    from talkinghead.io import atomic_output

    with atomic_output(path, "audio file") as tmp:
        sf.write(str(tmp), np.clip(signal, -1.0, 1.0), int(sr), subtype="PCM_16")
