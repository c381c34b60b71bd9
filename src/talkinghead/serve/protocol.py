"""The WebSocket protocol between the page and ``talkinghead serve``: plain functions that
pack and check its messages (no I/O), so that each rule has one place and one test.

Page -> server:

- text, JSON objects with a ``"type"``:
  ``{"type": "start", "sample_rate": Hz, "frames": "rgb" | "yuv-rect"}`` (a new stream; the
  rate must be the model's; ``frames``, optional, default ``"rgb"``: how its frames' pixels
  come),
  ``{"type": "controls", "values": {name: value}}`` (:meth:`talkinghead.controls.Controls.updated`),
  ``{"type": "stop"}`` (end of the stream: the last frames, then ``"end"``);
- binary, an audio chunk: :data:`CHUNK_HEADER` (``seq`` uint32, one more than the last chunk's,
  from 0; ``capture_ms`` float64, the page's clock when it got the chunk), then float32
  samples in [-1, 1] at the stream's rate, at most :data:`MAX_CHUNK_S` of them.

Server -> page:

- text: ``{"type": "ready", ...}`` (the stream's facts), ``{"type": "error", "message": ...,
  "fatal": bool}``, ``{"type": "end", "frames": n}``;
- binary, a frame: :data:`FRAME_HEADER` (``index`` uint32; ``time`` s, the frame centre from
  the start of the stream; ``capture_ms`` of the last chunk the server had when the frame came
  out; ``available_s``, the audio it had then, s; ``mouth`` the inner-lip opening in IOD),
  then the pixels: ``H x W x 3`` RGB bytes (``"rgb"``), or (``"yuv-rect"``, what the page asks
  for) :data:`RECT_HEADER` (``x, y, w, h``, even, in pixels) and the I420 planes of the
  rectangle that changed since the stream's previous frame (Y rows, then U and V at half
  resolution; the first frame's rectangle is the whole frame, an unchanged frame's is empty).
  Both are exact. The rectangle is a third to a half of a 320x256 frame, and I420 takes half
  RGB's bytes: 53-106 KB a frame instead of 245 KB. Headless Chromium took in raw RGB frames
  at barely 60 a second on the 2-core test machine (measured), so any load there queued them;
  a JPEG instead was small but its asynchronous decoding in the page took 20 ms at the
  median and 120 ms at the 95th percentile. The page's latency of a frame is *drawn at* minus
  ``capture_ms - (available_s - time) * 1000``: when the sound at the frame's centre was
  captured.
"""

from __future__ import annotations

import json
import math
import struct

import numpy as np

from talkinghead.errors import InputError

#: Header of an audio chunk: seq (uint32), capture_ms (float64), little-endian.
CHUNK_HEADER = struct.Struct("<Id")
#: Header of a frame: index, time s, capture_ms, available_s, mouth opening (IOD).
FRAME_HEADER = struct.Struct("<Idddf")
#: Longest audio chunk accepted, s.
MAX_CHUNK_S = 0.5
#: Largest text message accepted, bytes.
MAX_TEXT_BYTES = 4096
TYPES = ("start", "controls", "stop")
#: How a frame's pixels can travel (the start message's ``frames``).
FRAME_FORMATS = ("rgb", "yuv-rect")
#: Header of a ``"yuv-rect"`` frame's pixels: x, y, width, height (uint16, even).
RECT_HEADER = struct.Struct("<HHHH")


class ProtocolError(InputError):
    """A message that breaks the protocol; ``fatal``: the stream cannot go on."""

    def __init__(self, message: str, fatal: bool = True):
        super().__init__(message)
        self.fatal = fatal


def parse_text(text: str) -> dict:
    """A checked page -> server text message (see the module text)."""
    if len(text.encode()) > MAX_TEXT_BYTES:
        raise ProtocolError(
            f"text message of {len(text.encode())} bytes: the limit is {MAX_TEXT_BYTES}"
        )
    try:
        message = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ProtocolError(f"malformed message (not JSON: {exc.msg})") from None
    if not isinstance(message, dict) or message.get("type") not in TYPES:
        raise ProtocolError(f"malformed message: expected an object with type one of {TYPES}")
    kind = message["type"]
    if kind == "start":
        rate = message.get("sample_rate")
        if isinstance(rate, bool) or not isinstance(rate, int | float) or not math.isfinite(rate):
            raise ProtocolError("start: 'sample_rate' must be a number of Hz")
        if message.setdefault("frames", "rgb") not in FRAME_FORMATS:
            raise ProtocolError(
                f"start: 'frames' must be one of {', '.join(FRAME_FORMATS)}, "
                f"got {message['frames']!r}"
            )
    if kind == "controls" and not isinstance(message.get("values"), dict):
        raise ProtocolError("controls: 'values' must be an object of name -> value", False)
    return message


def parse_chunk(data: bytes, expected_seq: int, sample_rate: int) -> tuple[float, np.ndarray]:
    """``(capture_ms, samples float32)`` of a binary audio chunk; :class:`ProtocolError` for
    a short, oversized, out-of-order or non-finite one."""
    if len(data) < CHUNK_HEADER.size or (len(data) - CHUNK_HEADER.size) % 4:
        raise ProtocolError(
            f"malformed audio chunk of {len(data)} bytes: expected a {CHUNK_HEADER.size}-byte "
            "header and float32 samples"
        )
    seq, capture_ms = CHUNK_HEADER.unpack_from(data)
    n = (len(data) - CHUNK_HEADER.size) // 4
    limit = int(MAX_CHUNK_S * sample_rate)
    if n > limit:
        raise ProtocolError(
            f"audio chunk of {n} samples is too large: at most {limit} ({MAX_CHUNK_S:g} s)"
        )
    if seq != expected_seq:
        raise ProtocolError(f"audio chunk {seq} out of order: expected chunk {expected_seq}")
    samples = np.frombuffer(data, "<f4", offset=CHUNK_HEADER.size).astype(np.float32)
    if not (math.isfinite(capture_ms) and np.all(np.isfinite(samples))):
        raise ProtocolError(f"audio chunk {seq} holds NaN or infinite values")
    if samples.size and float(np.abs(samples).max()) > 64.0:
        raise ProtocolError(f"audio chunk {seq}: samples far outside [-1, 1]")
    return float(capture_ms), samples


def pack_chunk(seq: int, capture_ms: float, samples: np.ndarray) -> bytes:
    """The binary message of an audio chunk (what the page sends)."""
    return CHUNK_HEADER.pack(seq, capture_ms) + np.asarray(samples, "<f4").tobytes()


def pack_frame(
    index: int,
    time_s: float,
    capture_ms: float,
    available_s: float,
    mouth: float,
    image,
    previous: np.ndarray | None = None,
    frames: str = "rgb",
) -> bytes:
    """The binary message of a frame: header, then ``image``'s pixels: an ``(H, W, 3)`` uint8
    RGB image whole, or (``frames="yuv-rect"``) of an I420 ``(H * 3 // 2, W)`` image the
    rectangle that differs from ``previous`` (the stream's frame before; None: the whole)."""
    head = FRAME_HEADER.pack(index, time_s, capture_ms, available_s, mouth)
    pixels = np.ascontiguousarray(image, np.uint8)
    if frames == "yuv-rect":
        return head + pack_rect(pixels, previous)
    return head + pixels.tobytes()


def _planes(i420: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Views of the Y, U and V planes of an I420 frame (:func:`talkinghead.video.i420_planes`)."""
    from talkinghead.video import i420_planes

    luma, (u, v) = i420_planes(i420)
    return luma, u, v


def changed_rect(i420: np.ndarray, previous: np.ndarray | None) -> tuple[int, int, int, int]:
    """``(x, y, w, h)``, even, of the smallest rectangle of 2x2 blocks holding every pixel of
    the I420 frame ``i420`` that differs from ``previous`` (None: the whole frame)."""
    width, height = i420.shape[1], i420.shape[0] * 2 // 3
    if previous is None:
        return 0, 0, width, height
    y, u, v = _planes(i420)
    y0, u0, v0 = _planes(previous)
    # rows and columns of 2x2 blocks with a change (2-D reductions: a tenth of the time of
    # one over the blocks' 4-D view, 0.14 against 1.3 ms at 320x256)
    luma = y != y0
    rows = luma.any(axis=1).reshape(height // 2, 2).any(axis=1)
    cols = luma.any(axis=0).reshape(width // 2, 2).any(axis=1)
    chroma = (u != u0) | (v != v0)
    rows, cols = (
        np.flatnonzero(rows | chroma.any(axis=1)),
        np.flatnonzero(cols | chroma.any(axis=0)),
    )
    if rows.size == 0:
        return 0, 0, 0, 0
    x, y_ = int(cols[0]), int(rows[0])
    return 2 * x, 2 * y_, 2 * (int(cols[-1]) + 1 - x), 2 * (int(rows[-1]) + 1 - y_)


def pack_rect(i420: np.ndarray, previous: np.ndarray | None) -> bytes:
    """:data:`RECT_HEADER` and the Y, U and V planes of the changed rectangle
    (:func:`changed_rect`) of an I420 frame."""
    x, y, w, h = changed_rect(i420, previous)
    parts = [RECT_HEADER.pack(x, y, w, h)]
    if w and h:
        luma, u, v = _planes(i420)
        parts.append(luma[y : y + h, x : x + w].tobytes())
        parts += [plane[y // 2 : (y + h) // 2, x // 2 : (x + w) // 2].tobytes() for plane in (u, v)]
    return b"".join(parts)


def apply_rect(i420: np.ndarray, data: bytes | memoryview) -> np.ndarray:
    """Write the rectangle of a ``"yuv-rect"`` frame's pixels ``data`` into the I420 frame
    ``i420`` (the stream's frame before), in place; returns it. :class:`ProtocolError` for a
    rectangle outside the frame or pixels of the wrong length."""
    x, y, w, h = RECT_HEADER.unpack_from(data)
    width, height = i420.shape[1], i420.shape[0] * 2 // 3
    if x % 2 or y % 2 or w % 2 or h % 2 or x + w > width or y + h > height:
        raise ProtocolError(f"frame rectangle {(x, y, w, h)} is not inside {width}x{height}")
    body = np.frombuffer(data, np.uint8, offset=RECT_HEADER.size)
    if body.size != w * h * 3 // 2:
        raise ProtocolError(f"frame rectangle of {body.size} bytes: expected {w * h * 3 // 2}")
    luma, u, v = _planes(i420)
    luma[y : y + h, x : x + w] = body[: w * h].reshape(h, w)
    n_c = (w // 2) * (h // 2)
    for k, plane in enumerate((u, v)):
        part = body[w * h + k * n_c : w * h + (k + 1) * n_c]
        plane[y // 2 : (y + h) // 2, x // 2 : (x + w) // 2] = part.reshape(h // 2, w // 2)
    return i420


def unpack_frame(
    data: bytes, frame_size: tuple[int, int], frames: str = "rgb", previous=None
) -> tuple[dict, np.ndarray]:
    """``(header fields, image)`` of a frame message in the stream's ``frames`` format (tests,
    benchmarks): ``(H, W, 3)`` RGB, or for ``"yuv-rect"`` the I420 frame ``previous`` (the
    stream's frame before; None: a blank one) with the message's rectangle written in (a
    copy)."""
    index, time_s, capture_ms, available_s, mouth = FRAME_HEADER.unpack_from(data)
    h, w = frame_size
    if frames == "yuv-rect":
        base = np.zeros((h * 3 // 2, w), np.uint8) if previous is None else previous.copy()
        image = apply_rect(base, memoryview(data)[FRAME_HEADER.size :])
    else:
        image = np.frombuffer(data, np.uint8, offset=FRAME_HEADER.size).reshape(h, w, 3)
    fields = {"index": index, "time": time_s, "capture_ms": capture_ms}
    return {**fields, "available_s": available_s, "mouth": mouth}, image
