"""The WebSocket protocol between the page and ``talkinghead serve``: plain functions that
pack and check its messages (no I/O), so that each rule has one place and one test.

Page -> server:

- text, JSON objects with a ``"type"``:
  ``{"type": "start", "sample_rate": Hz, "frames": "rgb" | "jpeg"}`` (a new stream; the rate
  must be the model's; ``frames``, optional, default ``"rgb"``: how its frames' pixels come),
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
  then the pixels: ``H x W x 3`` RGB bytes (``"rgb"``, exact), or a baseline JPEG of them at
  :data:`JPEG_QUALITY` (``"jpeg"``, what the page asks for: about 12 KB a 320x256 frame
  instead of 245 KB, because headless Chromium took in raw frames at barely 60 a second on
  the 2-core test machine, measured, so any load there queued them). The page's latency of
  a frame is *drawn at* minus ``capture_ms - (available_s - time) * 1000``: when the sound at
  the frame's centre was captured.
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
FRAME_FORMATS = ("rgb", "jpeg")
#: JPEG quality of ``"jpeg"`` frames (Pillow's scale; 4:2:0 chroma).
JPEG_QUALITY = 90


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
    frames: str = "rgb",
) -> bytes:
    """The binary message of a frame: header, then the ``(H, W, 3)`` uint8 ``image`` as RGB
    bytes or (``frames="jpeg"``) a JPEG of it."""
    head = FRAME_HEADER.pack(index, time_s, capture_ms, available_s, mouth)
    pixels = np.ascontiguousarray(image, np.uint8)
    if frames == "jpeg":
        return head + encode_jpeg(pixels)
    return head + pixels.tobytes()


def encode_jpeg(image: np.ndarray) -> bytes:
    """Baseline JPEG bytes of an ``(H, W, 3)`` uint8 RGB image at :data:`JPEG_QUALITY`
    (about 0.6 ms for 320x256 on the test machine)."""
    import io

    from PIL import Image

    out = io.BytesIO()
    Image.fromarray(image, "RGB").save(out, "JPEG", quality=JPEG_QUALITY)
    return out.getvalue()


def unpack_frame(
    data: bytes, frame_size: tuple[int, int], frames: str = "rgb"
) -> tuple[dict, np.ndarray]:
    """``(header fields, (H, W, 3) image)`` of a frame message in the stream's ``frames``
    format (tests, benchmarks)."""
    index, time_s, capture_ms, available_s, mouth = FRAME_HEADER.unpack_from(data)
    h, w = frame_size
    if frames == "jpeg":
        import io

        from PIL import Image

        with Image.open(io.BytesIO(data[FRAME_HEADER.size :])) as jpeg:
            image = np.asarray(jpeg.convert("RGB"))
        if image.shape != (h, w, 3):
            raise ProtocolError(f"a JPEG frame of {image.shape}: expected {(h, w, 3)}")
    else:
        image = np.frombuffer(data, np.uint8, offset=FRAME_HEADER.size).reshape(h, w, 3)
    fields = {"index": index, "time": time_s, "capture_ms": capture_ms}
    return {**fields, "available_s": available_s, "mouth": mouth}, image
