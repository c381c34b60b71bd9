"""The aiohttp application of ``talkinghead serve``: the page, the upload, the WebSocket.

Routes: ``GET /`` the page (package data, no external resource), ``GET /info`` the model's
facts and the controls' ranges, ``GET /status`` the clients and streams now open,
``POST /upload`` an audio file -> float32 PCM at the model's rate (decoded as the command line
does, :func:`talkinghead.synthesize.load_speech`), ``GET /ws`` the stream
(:mod:`talkinghead.serve.protocol`). Any other path is 404.

Each WebSocket client has its own :class:`~talkinghead.streaming.Streamer` (the causal
network's state, the feature buffer, the blink clock) and its own controls, up to
``max_clients`` at once; one more is told the server is full. The streamers' computing runs
on one worker thread, so the server uses one core however many clients it has, and the
event loop stays free to read and write. When that core cannot keep up, a chunk read more
than ``max_lag_s`` after real time is dropped unheard (counted in the ``end`` message), so
that the latency stays bounded instead of growing. Uploads are written to a temporary
folder, decoded and removed at once; the folder is removed when the application stops.
"""

from __future__ import annotations

import asyncio
import json
import shutil
import tempfile
import time
import uuid
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
from aiohttp import WSCloseCode, WSMsgType, web

from talkinghead import controls as controls_module
from talkinghead.errors import InputError
from talkinghead.serve import protocol

#: Largest WebSocket message aiohttp reads at all (bigger: it closes with code 1009); the
#: protocol's own limits, with a message of their own, are well below it.
MAX_WS_BYTES = 4 << 20
#: Static files of the page: URL path -> (package file, content type).
STATIC = {"/": ("index.html", "text/html; charset=utf-8")}


@dataclass
class ServeConfig:
    """What ``talkinghead serve`` runs with."""

    frame_size: tuple[int, int] | None = None  # (H, W); default the AAM's
    low_latency: bool = True
    max_clients: int = 4
    max_upload_bytes: int = 50 << 20
    max_upload_s: float = 600.0
    #: a client's chunk that arrives this long after real time (the server is behind: too
    #: little CPU) is dropped unheard, so that latency stays bounded; 0: never drop, s
    max_lag_s: float = 0.25
    controls: controls_module.Controls = field(default_factory=controls_module.Controls)


@dataclass
class ServeState:
    """The app's state (``app[STATE]``)."""

    bundle: object
    config: ServeConfig
    data: controls_module.ControlData
    tmp: Path
    executor: ThreadPoolExecutor
    frame_size: tuple[int, int]
    clients: set = field(default_factory=set)


STATE = web.AppKey("talkinghead", ServeState)
#: The server's clock, s (a module attribute, so that tests can stand in a slow one).
clock = time.monotonic


class Client:
    """One WebSocket client: its stream (a Streamer once started) and its controls."""

    def __init__(self, controls: controls_module.Controls):
        self.controls = controls
        self.streamer = None
        self.seq = 0
        self.capture_ms = 0.0
        self.frames = 0
        self.frame_format = "rgb"  # how its frames' pixels travel (protocol.FRAME_FORMATS)
        self.last_frame = None  # the I420 frame sent last ("yuv-rect": the next one's base)
        self.sample_rate = 0
        self.first_at = None  # server clock when the stream's first chunk was read, s
        self.audio_s = 0.0  # audio the client has sent, s (dropped chunks included)
        self.dropped = 0  # chunks dropped to catch up

    @property
    def streaming(self) -> bool:
        return self.streamer is not None


def make_app(bundle, config: ServeConfig | None = None) -> web.Application:
    """The application for a loaded model bundle (it must have a causal network)."""
    config = config or ServeConfig()
    bundle.network_for(causal=True)  # one clear line if the bundle has none
    controls_module.check_controls(bundle, config.controls, causal=True)
    app = web.Application(client_max_size=config.max_upload_bytes + (1 << 16))
    app[STATE] = ServeState(
        bundle=bundle,
        config=config,
        data=controls_module.bundle_control_data(bundle, causal=True),
        tmp=Path(tempfile.mkdtemp(prefix="talkinghead-serve-")),
        executor=ThreadPoolExecutor(max_workers=1, thread_name_prefix="talkinghead-serve"),
        frame_size=tuple(config.frame_size or bundle.aam.frame_size),
    )
    app.router.add_get("/", _page)
    app.router.add_get("/info", _info)
    app.router.add_get("/status", _status)
    app.router.add_post("/upload", _upload)
    app.router.add_get("/ws", _websocket)
    app.router.add_route("*", "/{tail:.*}", _not_found)
    app.on_cleanup.append(_cleanup)
    return app


def warm_up(app: web.Application) -> None:
    """Run a short silent stream through a :class:`~talkinghead.streaming.Streamer` made as
    the clients' are (once per kind of frame), so that loading numba's compiled code and
    torch's first call (about a second of CPU) happens before the server listens, not inside
    the first client's stream."""
    from talkinghead.streaming import Streamer

    state = app[STATE]
    for pixel_format in ("rgb24", "yuv420p"):  # (the clients' two kinds of frames)
        streamer = Streamer(
            state.bundle,
            render=True,
            frame_size=state.frame_size,
            low_latency=state.config.low_latency,
            controls=state.config.controls,
            pixel_format=pixel_format,
        )
        silence = np.zeros(int(round(0.2 * streamer.sample_rate)), np.float32)
        streamer.push(silence)
        streamer.flush()


async def _cleanup(app: web.Application) -> None:
    app[STATE].executor.shutdown(wait=True)
    shutil.rmtree(app[STATE].tmp, ignore_errors=True)


def _error(status: int, message: str) -> web.Response:
    return web.json_response({"error": message}, status=status)


async def _not_found(request: web.Request) -> web.Response:
    return _error(404, f"{request.path}: not part of this app (it serves /, /info, /ws)")


async def _page(request: web.Request) -> web.Response:
    name, kind = STATIC["/"]
    text = resources.files("talkinghead.serve").joinpath("static", name).read_bytes()
    return web.Response(body=text, content_type=kind.split(";")[0], charset="utf-8")


def info(app: web.Application) -> dict:
    """The facts the page needs: rates, frame size, look-ahead, controls and their ranges."""
    bundle, config = app[STATE].bundle, app[STATE].config
    from talkinghead.streaming import algorithmic_latency_s

    model, _ = bundle.network_for(causal=True)
    latency = algorithmic_latency_s(
        bundle.sample_rate, bundle.fps, bundle.settings, config.low_latency, model.input_delay
    )
    ranges = {
        name: {"neutral": v[0], "min": v[1], "max": v[2], "flag": v[3], "help": v[4]}
        for name, v in controls_module.RANGES.items()
    }
    return {
        "sample_rate": bundle.sample_rate,
        "fps": bundle.fps,
        "frame_size": list(app[STATE].frame_size),
        "lookahead_ms": latency * 1000.0,
        "low_latency": config.low_latency,
        "max_clients": config.max_clients,
        "max_upload_bytes": config.max_upload_bytes,
        "chunk_limit_s": protocol.MAX_CHUNK_S,
        "controls": {k: v for k, v in asdict(config.controls).items() if k != "seed"},
        "ranges": ranges,
        "blink_modes": list(controls_module.BLINK_MODES),
        "emotions": sorted(app[STATE].data.emotions),
        "yuv_to_rgb": yuv_to_rgb_transform(),
    }


def yuv_to_rgb_transform() -> dict:
    """The page's colour conversion of ``"yuv-rect"`` frames: ``rgb = matrix @ (yuv -
    offset)``, the inverse of :data:`talkinghead.video.RGB_TO_YUV` (BT.601, limited range),
    so that the page shows what :func:`talkinghead.video.yuv420_to_rgb` gives."""
    from talkinghead.video import RGB_TO_YUV, YUV_OFFSET

    return {"matrix": np.linalg.inv(RGB_TO_YUV).tolist(), "offset": YUV_OFFSET.tolist()}


async def _info(request: web.Request) -> web.Response:
    return web.json_response(info(request.app))


async def _status(request: web.Request) -> web.Response:
    clients = request.app[STATE].clients
    streams = sum(c.streaming for c in clients)
    limit = request.app[STATE].config.max_clients
    return web.json_response({"clients": len(clients), "streams": streams, "max_clients": limit})


async def _upload(request: web.Request) -> web.Response:
    """The body is an audio file; the answer its mono float32 samples at the model's rate."""
    app = request.app
    config, bundle = app[STATE].config, app[STATE].bundle
    limit = config.max_upload_bytes
    too_big = f"upload larger than the limit of {limit / 1e6:g} MB (--max-upload-mb)"
    if request.content_length is not None and request.content_length > limit:
        return _error(413, too_big)
    path = app[STATE].tmp / f"upload-{uuid.uuid4().hex}"
    size = 0
    try:
        with open(path, "wb") as f:
            async for block in request.content.iter_chunked(1 << 16):
                size += len(block)
                if size > limit:
                    return _error(413, too_big)
                f.write(block)
        if size == 0:
            return _error(400, "the upload is empty: send an audio file")
        loop = asyncio.get_running_loop()
        from talkinghead.synthesize import load_speech

        try:
            signal = await loop.run_in_executor(
                app[STATE].executor,
                lambda: load_speech(path, bundle.sample_rate, max_duration_s=config.max_upload_s),
            )
        except InputError as exc:
            text = str(exc).replace(str(path), "the upload")
            return _error(400, f"not usable as audio: {text}")
    finally:
        path.unlink(missing_ok=True)
    body = np.asarray(signal, "<f4").tobytes()
    return web.Response(
        body=body,
        content_type="application/octet-stream",
        headers={"X-Sample-Rate": str(bundle.sample_rate)},
    )


async def _send_error(ws: web.WebSocketResponse, message: str, fatal: bool) -> None:
    if not ws.closed:
        await ws.send_str(json.dumps({"type": "error", "message": message, "fatal": fatal}))


async def _websocket(request: web.Request) -> web.WebSocketResponse:
    app = request.app
    # no permessage-deflate: zlib on every frame's pixels would cost more than drawing them
    ws = web.WebSocketResponse(max_msg_size=MAX_WS_BYTES, compress=False)
    await ws.prepare(request)
    config = app[STATE].config
    if len(app[STATE].clients) >= config.max_clients:
        await _send_error(
            ws, f"server full: {config.max_clients} clients at once (--max-clients)", True
        )
        await ws.close(code=WSCloseCode.TRY_AGAIN_LATER, message=b"server full")
        return ws
    client = Client(config.controls)
    app[STATE].clients.add(client)
    try:
        async for msg in ws:
            try:
                if msg.type == WSMsgType.TEXT:
                    await _on_text(app, ws, client, protocol.parse_text(msg.data))
                elif msg.type == WSMsgType.BINARY:
                    await _on_chunk(app, ws, client, msg.data)
                else:
                    break
            except ConnectionResetError:
                break
            except InputError as exc:
                fatal = isinstance(exc, protocol.ProtocolError) and exc.fatal
                await _send_error(ws, str(exc), fatal)
                if fatal:
                    await ws.close(code=WSCloseCode.POLICY_VIOLATION, message=b"protocol error")
                    break
    finally:
        app[STATE].clients.discard(client)
        client.streamer = None  # the stream's state goes with the client
    return ws


async def _run(app, function, *args):
    """``function(*args)`` on the app's one worker thread."""
    try:
        future = asyncio.get_running_loop().run_in_executor(app[STATE].executor, function, *args)
    except RuntimeError:  # the executor is shut down: the server is stopping
        raise ConnectionResetError("the server is stopping") from None
    return await future


async def _on_text(app, ws, client: Client, message: dict) -> None:
    bundle, config = app[STATE].bundle, app[STATE].config
    kind = message["type"]
    if kind == "start":
        rate = message["sample_rate"]
        if rate != bundle.sample_rate:
            raise protocol.ProtocolError(
                f"start: audio at {rate:g} Hz; this model streams at {bundle.sample_rate} Hz "
                "(send audio at that rate)"
            )
        from talkinghead.streaming import Streamer

        def make():
            return Streamer(
                bundle,
                render=True,
                frame_size=app[STATE].frame_size,
                low_latency=config.low_latency,
                controls=client.controls,
                pixel_format="yuv420p" if message["frames"] == "yuv-rect" else "rgb24",
            )

        client.streamer = await _run(app, make)
        client.frame_format, client.last_frame = message["frames"], None
        client.seq, client.frames, client.sample_rate = 0, 0, int(rate)
        client.first_at, client.audio_s, client.dropped = None, 0.0, 0
        await ws.send_str(json.dumps({"type": "ready", **info(app)}))
    elif kind == "controls":
        client.controls = client.controls.updated(message["values"])
        if client.streamer is not None:
            client.streamer.set_controls(client.controls)
        await ws.send_str(json.dumps({"type": "controls", "values": _plain(client.controls)}))
    elif kind == "stop":
        if client.streamer is None:
            raise protocol.ProtocolError("stop: no stream was started", fatal=False)
        messages = await _run(app, _frame_messages, app, client, client.streamer.flush)
        await _send_frames(ws, client, messages)
        end = {"type": "end", "frames": client.frames, "dropped_chunks": client.dropped}
        await ws.send_str(json.dumps(end))
        client.streamer = None


def _plain(controls) -> dict:
    return {k: v for k, v in asdict(controls).items() if k != "seed"}


async def _on_chunk(app, ws, client: Client, data: bytes) -> None:
    if client.streamer is None:
        raise protocol.ProtocolError("audio chunk before 'start': send a start message first")
    capture_ms, samples = protocol.parse_chunk(data, client.seq, client.sample_rate)
    client.seq += 1
    now = clock()
    if client.first_at is None:
        client.first_at = now
    lag = now - (client.first_at + client.audio_s)  # > 0: read later than real time
    client.audio_s += samples.size / client.sample_rate
    limit = app[STATE].config.max_lag_s
    if limit > 0 and lag > limit:
        client.dropped += 1
        return
    client.capture_ms = capture_ms
    messages = await _run(app, _frame_messages, app, client, client.streamer.push, samples)
    await _send_frames(ws, client, messages)


def _frame_messages(app, client: Client, step, *args) -> list[bytes]:
    """The frames of ``step(*args)`` (the stream's push or flush) as binary messages in the
    client's format: one call on the worker thread."""
    frames = step(*args)
    if not frames:
        return []
    codes = np.stack([f.code for f in frames])
    mouth = controls_module.mouth_opening_iod(app[STATE].data, codes)
    messages = []
    for frame, opening in zip(frames, mouth, strict=True):
        fields = (frame.index, frame.time, client.capture_ms, frame.available_s, opening)
        messages.append(
            protocol.pack_frame(*fields, frame.image, client.last_frame, client.frame_format)
        )
        client.last_frame = frame.image
    return messages


async def _send_frames(ws, client: Client, messages: list[bytes]) -> None:
    for message in messages:
        if ws.closed:  # the page went away mid-stream: end this client's loop
            raise ConnectionResetError("the client has gone")
        await ws.send_bytes(message)  # (ConnectionResetError, too, ends the client's loop)
        client.frames += 1
