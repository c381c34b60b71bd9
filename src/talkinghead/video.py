"""Reading and writing video with the bundled ffmpeg (``imageio-ffmpeg``).

Frames are ``(height, width, 3)`` uint8 RGB arrays; a clip is ``(frames, height,
width, 3)``. The writer also takes planar I420 frames ``(height * 3 // 2, width)`` (Y, then
U and V at half resolution, BT.601 limited range: :func:`rgb_to_yuv420`), which the H.264
encoder reads as they are. Writers go to a temporary file that is renamed when complete, so an
interrupted run never leaves a half-written video under the final name.
"""

from __future__ import annotations

import fcntl
import os
import subprocess
import tempfile
from collections.abc import Iterable, Iterator, Sequence
from fractions import Fraction
from pathlib import Path

import imageio_ffmpeg
import numpy as np

from talkinghead.audio import write_wav
from talkinghead.errors import InputError
from talkinghead.io import atomic_output

# BT.601, limited range (Y 16..235, U/V 16..240): what ffmpeg converts RGB to for yuv420p
RGB_TO_YUV = (
    np.array(
        [
            [65.481, 128.553, 24.966],
            [-37.797, -74.203, 112.0],
            [112.0, -93.786, -18.214],
        ]
    )
    / 255.0
)
YUV_OFFSET = np.array([16.0, 128.0, 128.0])


def rgb_to_yuv420(frame: np.ndarray) -> np.ndarray:
    """RGB ``(H, W, 3)`` uint8 (H, W even) -> planar I420 ``(H * 3 // 2, W)`` uint8; chroma is
    the conversion of each 2x2 block's mean colour."""
    height, width = frame.shape[:2]
    if height % 2 or width % 2:
        raise InputError(f"yuv420p needs an even frame size, got {width}x{height}")
    rgb = frame.astype(np.float64)
    y = rgb @ RGB_TO_YUV[0] + YUV_OFFSET[0]
    blocks = rgb.reshape(height // 2, 2, width // 2, 2, 3).mean(axis=(1, 3))
    uv = blocks @ RGB_TO_YUV[1:].T + YUV_OFFSET[1:]
    planes = np.concatenate([y.ravel(), uv[..., 0].ravel(), uv[..., 1].ravel()])
    return np.clip(np.round(planes), 0, 255).astype(np.uint8).reshape(height * 3 // 2, width)


def i420_planes(frame: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Views of a planar I420 frame ``(H * 3 // 2, W)``: its Y plane ``(H, W)`` and its U and
    V planes ``(2, H / 2, W / 2)``."""
    width, height = frame.shape[1], frame.shape[0] * 2 // 3
    return frame[:height], frame[height:].reshape(2, height // 2, width // 2)


def yuv420_to_rgb(frame: np.ndarray) -> np.ndarray:
    """Planar I420 ``(H * 3 // 2, W)`` uint8 -> RGB ``(H, W, 3)`` uint8 (chroma repeated 2x2),
    the inverse of :func:`rgb_to_yuv420` up to rounding."""
    luma, chroma = i420_planes(frame)
    y = luma.astype(np.float64)
    uv = np.moveaxis(chroma, 0, -1).astype(np.float64)
    uv = uv.repeat(2, axis=0).repeat(2, axis=1)
    yuv = np.concatenate([y[..., None], uv], axis=-1) - YUV_OFFSET
    rgb = yuv @ np.linalg.inv(RGB_TO_YUV).T
    return np.clip(np.round(rgb), 0, 255).astype(np.uint8)


def probe_video(path: str | os.PathLike, count: bool = True) -> dict:
    """Frame rate (``fps``), ``size`` (width, height) and ``n_frames`` of a video file.

    ``count=False`` skips counting the frames (which decodes the whole stream); ``n_frames``
    is then absent.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: video file not found")
    try:
        reader = imageio_ffmpeg.read_frames(str(path))
        meta = next(reader)
        reader.close()
        info = {"fps": float(meta["fps"]), "size": tuple(meta["size"])}
        if count:
            info["n_frames"] = int(imageio_ffmpeg.count_frames_and_secs(str(path))[0])
    except (RuntimeError, OSError, StopIteration) as exc:
        raise InputError(f"{path}: cannot read video ({str(exc).splitlines()[0]})") from exc
    return info


def iter_frames(
    path: str | os.PathLike, indices: Sequence[int] | None = None
) -> Iterator[np.ndarray]:
    """Decode a video's frames one at a time, streaming: ``(height, width, 3)`` uint8 RGB.

    ``indices``: ascending 0-based frame numbers to yield (``None``: every frame). ffmpeg
    decodes the video from its start; frames not asked for are skipped, and decoding stops
    after the last one asked for. A frame number past the end of the video is an error.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: video file not found")
    wanted = None
    if indices is not None:
        wanted = np.asarray(indices, dtype=np.int64).reshape(-1)
        if wanted.size and (wanted[0] < 0 or np.any(np.diff(wanted) <= 0)):
            raise InputError(f"{path}: frame indices must be ascending, distinct and >= 0")
        if wanted.size == 0:
            return
    # one decoding thread: the rules run one job per core
    reader = imageio_ffmpeg.read_frames(str(path), pix_fmt="rgb24", input_params=["-threads", "1"])
    try:
        try:
            width, height = next(reader)["size"]
        except (RuntimeError, OSError, StopIteration) as exc:
            raise InputError(f"{path}: cannot read video ({str(exc).splitlines()[0]})") from exc
        k = 0  # how many of ``wanted`` were yielded
        n_read = 0
        while True:
            try:
                buf = next(reader)
            except StopIteration:
                break
            except (RuntimeError, OSError) as exc:
                raise InputError(f"{path}: cannot read video ({str(exc).splitlines()[0]})") from exc
            n_read += 1
            if wanted is not None:
                if n_read - 1 != wanted[k]:
                    continue
                k += 1
            yield np.frombuffer(buf, np.uint8).reshape(height, width, 3).copy()
            if wanted is not None and k == len(wanted):
                return
        if wanted is not None:
            raise InputError(
                f"{path}: frame {wanted[k]} asked for, but the video has {n_read} frames"
            )
    finally:
        reader.close()


def read_video(
    path: str | os.PathLike, indices: Sequence[int] | None = None
) -> tuple[np.ndarray, float]:
    """Decode all frames of a video, or the ascending frame numbers ``indices``.

    Returns ``(frames, fps)``: ``(n, height, width, 3)`` uint8 RGB and frames per second.
    """
    fps = probe_video(path, count=False)["fps"]
    frames = list(iter_frames(path, indices))
    if not frames:
        if indices is None:
            raise InputError(f"{path}: the video holds no frames")
        width, height = probe_video(path, count=False)["size"]
        return np.zeros((0, height, width, 3), np.uint8), fps
    return np.stack(frames), fps


def write_video(
    path: str | os.PathLike,
    frames: Iterable[np.ndarray],
    fps: float,
    audio: tuple[np.ndarray, int] | None = None,
    quality: str = "high",
) -> Path:
    """Encode frames to ``path``, with optional mono audio: RGB ``(h, w, 3)`` uint8, or planar
    I420 ``(h * 3 // 2, w)`` uint8 (:func:`rgb_to_yuv420`; even h and w), told apart by the
    first frame's number of dimensions.

    ``.mp4`` gets H.264 (yuv420p, browser-playable) with AAC audio; ``.avi`` gets
    MJPEG with PCM audio, as SAVEE's clips carry. ``audio`` is ``(signal, sr)``.
    ``quality="fast"`` trades size for speed (x264 ``ultrafast`` at constant QP 23, which skips
    the rate control's look-ahead, and the fast AAC coder), for synthesis on the command line;
    ``"high"`` (x264 ``veryfast`` CRF 18) is for the corpus and the stimuli.
    Encoding is single-threaded so that a rerun writes the same bytes.
    """
    path = Path(path)
    iterator = iter(frames)
    try:
        first = np.asarray(next(iterator))
    except StopIteration:
        raise InputError(f"{path}: no frames to write") from None
    if first.ndim == 2:
        pix_fmt_in, height, width = "yuv420p", first.shape[0] * 2 // 3, first.shape[1]
        if first.shape[0] % 3 or height % 2 or width % 2:
            raise InputError(f"{path}: an I420 frame must be (h * 3 // 2, w), got {first.shape}")
    else:
        pix_fmt_in, (height, width) = "rgb24", first.shape[:2]
    suffix = path.suffix.lower()
    if suffix == ".avi":
        codec, audio_codec = "mjpeg", "pcm_s16le"
        params = ["-q:v", "2" if quality == "high" else "5", "-threads", "1"]
        params += ["-fflags", "+bitexact"]
    elif suffix == ".mp4":
        codec, audio_codec = "libx264", "aac"
        if quality == "high":
            params = ["-crf", "18", "-preset", "veryfast", "-threads", "1"]
        else:
            params = ["-qp", "23", "-preset", "ultrafast", "-threads", "1"]
            params += ["-aac_coder", "fast"] if audio is not None else []
        params += ["-fflags", "+bitexact", "-movflags", "+faststart"]
    else:
        raise InputError(f"{path}: unsupported video extension {suffix!r} (use .mp4 or .avi)")
    with atomic_output(path, "video") as tmp, tempfile.TemporaryDirectory() as scratch:
        audio_path = None
        if audio is not None:
            audio_path = os.path.join(scratch, "audio.wav")
            write_wav(audio_path, audio[0], audio[1])
        cmd = encoder_command(
            str(tmp),
            (width, height),
            fps,
            codec=codec,
            pix_fmt_in=pix_fmt_in,
            pix_fmt_out="yuvj420p" if codec == "mjpeg" else "yuv420p",
            macro_block_size=1 if codec == "mjpeg" else 2,
            audio_path=audio_path,
            audio_codec=audio_codec if audio_path else None,
            output_params=params,
        )
        _encode(cmd, first, iterator, path)
    return path


def encoder_command(
    path: str,
    size: tuple[int, int],
    fps: float,
    *,
    codec: str,
    pix_fmt_in: str,
    pix_fmt_out: str,
    macro_block_size: int,
    audio_path: str | None,
    audio_codec: str | None,
    output_params: list[str],
) -> list[str]:
    """The ffmpeg command that encodes raw frames of ``size`` (W, H) read from its stdin to
    ``path``: the command :func:`imageio_ffmpeg.write_frames` builds for the same arguments
    (its default quality 5 included, which ``output_params`` override), so the bytes written
    are the same."""
    width, height = size
    rate = str(Fraction(fps).limit_denominator())
    cmd = [imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-f", "rawvideo", "-vcodec", "rawvideo"]
    cmd += ["-s", f"{width:d}x{height:d}", "-pix_fmt", pix_fmt_in, "-r", rate, "-i", "-"]
    extra = []
    if audio_path is not None:
        cmd += ["-i", audio_path]
        extra = (["-acodec", audio_codec] if audio_codec else []) + ["-map", "0:v:0"]
        extra += ["-map", "1:a:0"]
    else:
        cmd += ["-an"]
    cmd += ["-vcodec", codec, "-pix_fmt", pix_fmt_out]
    cmd += ["-crf", "25"] if codec == "libx264" else ["-qscale:v", "16"]  # imageio's quality 5
    if macro_block_size > 1 and (width % macro_block_size or height % macro_block_size):
        out_w = width + (-width) % macro_block_size
        out_h = height + (-height) % macro_block_size
        cmd += ["-vf", f"scale={out_w}:{out_h}"]
    return cmd + ["-v", "error", *output_params, *extra, path]


def _encode(cmd: list[str], first: np.ndarray, frames: Iterator, path: Path) -> None:
    """Run ``cmd`` and pipe ``first`` and the rest of ``frames`` (uint8) to it. ffmpeg runs in
    its own process group (Ctrl-C reaches only this process, which stops it) and is started
    without copying this process (no ``preexec_fn``: a fork of a process holding torch costs
    about 30 ms), with a 1 MiB pipe where the system allows it."""
    proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, process_group=0)
    try:
        if hasattr(fcntl, "F_SETPIPE_SZ"):
            try:
                fcntl.fcntl(proc.stdin.fileno(), fcntl.F_SETPIPE_SZ, 1 << 20)
            except OSError:
                pass
        proc.stdin.write(np.ascontiguousarray(first, dtype=np.uint8))
        for frame in frames:
            proc.stdin.write(np.ascontiguousarray(frame, dtype=np.uint8))
        proc.stdin.close()
        code = proc.wait()
    except BaseException:
        proc.kill()
        proc.wait()
        raise
    finally:
        if not proc.stdin.closed:
            try:
                proc.stdin.close()
            except OSError:
                pass
    if code != 0:
        raise OSError(f"{path}: ffmpeg could not encode the video (exit status {code})")
