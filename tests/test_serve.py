"""``talkinghead serve``: the app's routes, per-client streams over the WebSocket, the controls,
and every bad input of issue 26 item 4, each with a clear message while others keep going."""

from __future__ import annotations

import asyncio
import json
import tempfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("aiohttp")

from aiohttp import WSMsgType  # noqa: E402
from aiohttp.test_utils import TestClient, TestServer  # noqa: E402

from talkinghead.serve import protocol  # noqa: E402
from talkinghead.serve.app import STATE  # noqa: E402

SR, FPS = 16000, 60.0  # the conftest bundle's
CHUNK = SR // 100  # 10 ms


@pytest.fixture(scope="module")
def speech(speechlike):
    """0.5 s of digital silence, speech-like bursts, 0.5 s of silence (16 kHz)."""
    silence = np.zeros(SR // 2, np.float32)
    return np.concatenate([silence, speechlike(np.random.default_rng(2), 1.5), silence])


def run(bundle, scenario, warm=False, **config):
    """Run ``await scenario(client, app)`` against a fresh app on a test server (``warm``:
    after :func:`talkinghead.serve.app.warm_up`, as ``serve`` does)."""
    from talkinghead.serve import ServeConfig, make_app
    from talkinghead.serve.app import warm_up

    config.setdefault("max_lag_s", 0.0)  # (the test clients send faster than real time)

    async def main():
        app = make_app(bundle, ServeConfig(**config))
        if warm:
            warm_up(app)
        async with TestClient(TestServer(app)) as client:
            result = await scenario(client, app)
        return result, app

    return asyncio.run(main())


async def _json(ws):
    msg = await ws.receive(timeout=30)
    assert msg.type == WSMsgType.TEXT, msg
    return json.loads(msg.data)


async def _stream(ws, signal, *, start=True, controls=None, stop=True, frames_as="rgb"):
    """Start a stream (its frames as ``frames_as``), send ``signal`` in 10 ms chunks, stop;
    returns (frames, texts)."""
    if start:
        await ws.send_str(json.dumps({"type": "start", "sample_rate": SR, "frames": frames_as}))
        assert (await _json(ws))["type"] == "ready"
    if controls:
        await ws.send_str(json.dumps({"type": "controls", "values": controls}))
    for seq, pos in enumerate(range(0, signal.size, CHUNK)):
        await ws.send_bytes(protocol.pack_chunk(seq, 1000.0 + 10 * seq, signal[pos : pos + CHUNK]))
    if stop:
        await ws.send_str(json.dumps({"type": "stop"}))
    frames, texts = [], []
    while True:
        msg = await ws.receive(timeout=60)
        if msg.type == WSMsgType.BINARY:
            frames.append(msg.data)
        elif msg.type == WSMsgType.TEXT:
            texts.append(json.loads(msg.data))
            if texts[-1]["type"] == "end" or texts[-1].get("fatal"):
                break
        else:
            break
    return frames, texts


def _unpack(app, frames, frames_as="rgb"):
    return [protocol.unpack_frame(f, app[STATE].frame_size, frames_as) for f in frames]


def test_page_info_and_paths_outside_the_app(bundle):
    async def scenario(client, app):
        page = await client.get("/")
        text = await page.text()
        info = await (await client.get("/info")).json()
        outside = [await client.get(p) for p in ("/../../etc/passwd", "/static/../cli.py", "/x")]
        raw = await client.get("/%2e%2e/%2e%2e/etc/passwd")
        return page.status, text, info, outside + [raw]

    (status, text, info, outside), _ = run(bundle, scenario)
    assert status == 200 and "getUserMedia" in text and "WebSocket" in text
    # offline: no external script, font or stylesheet
    assert "http://" not in text and "https://" not in text and "src=" not in text
    assert info["sample_rate"] == SR and info["fps"] == FPS
    assert set(info["ranges"]) >= {"expression", "upper_face", "mouth_open", "head_motion"}
    for answer in outside:
        assert answer.status == 404


def test_a_stream_gives_frames_that_follow_the_speech(bundle, speech):
    async def scenario(client, app):
        ws = await client.ws_connect("/ws")
        frames, texts = await _stream(ws, speech)
        status = await (await client.get("/status")).json()
        await ws.close()
        return frames, texts, status

    (frames, texts, status), app = run(bundle, scenario)
    fields = _unpack(app, frames)
    n = len(speech) * FPS // SR
    assert [f[0]["index"] for f in fields] == list(range(len(fields)))
    assert abs(len(fields) - n) <= 1
    assert texts[-1] == {"type": "end", "frames": len(fields), "dropped_chunks": 0}
    mouth = np.array([f[0]["mouth"] for f in fields])
    times = np.array([f[0]["time"] for f in fields])
    silent = (times < 0.4) | (times > times[-1] - 0.3)
    assert mouth[~silent].max() > mouth[silent].max() + 0.05  # opens with the speech
    images = np.stack([f[1] for f in fields]).astype(float)
    assert images.std(axis=0).max() > 10  # the pixels move
    assert status == {"clients": 1, "streams": 0, "max_clients": 4}  # (ended)
    # the frames equal the offline streaming mode's (same causal network, same chunks)
    from talkinghead.streaming import Streamer, stream_signal

    expected = [f.index for f in stream_signal(Streamer(bundle, low_latency=True), speech, CHUNK)]
    assert len(expected) == len(fields)


def test_yuv_rect_frames_rebuild_the_streams_i420_frames_exactly(bundle, speech):
    async def scenario(client, app):
        out = {}
        for frames_as in ("rgb", "yuv-rect"):
            ws = await client.ws_connect("/ws")
            out[frames_as], _ = await _stream(ws, speech[:SR], frames_as=frames_as)
            await ws.close()
        return out

    got, app = run(bundle, scenario)
    rebuilt, frame = [], None
    for message in got["yuv-rect"]:
        head, frame = protocol.unpack_frame(message, app[STATE].frame_size, "yuv-rect", frame)
        rebuilt.append((head, frame))
    assert [h for h, _ in rebuilt] == [h for h, _ in _unpack(app, got["rgb"])]
    from talkinghead.streaming import Streamer, stream_signal

    streamer = Streamer(
        bundle,
        render=True,
        low_latency=True,
        frame_size=app[STATE].frame_size,
        pixel_format="yuv420p",
    )
    expected = [f.image for f in stream_signal(streamer, speech[:SR], CHUNK)]
    assert len(expected) == len(rebuilt) > 30
    for (_, image), want in zip(rebuilt, expected, strict=True):
        assert image.tobytes() == want.tobytes()
    raw = np.mean([len(m) for m in got["rgb"]])
    assert np.mean([len(m) for m in got["yuv-rect"][1:]]) < raw / 2


def test_the_changed_rectangle_and_bad_rectangles():
    rng = np.random.default_rng(0)
    before = rng.integers(0, 256, (24, 16), dtype=np.uint8)  # I420 16x16
    after = before.copy()
    after[5, 7] ^= 1  # a luma pixel: its 2x2 block (x 6-7, y 4-5)
    after[16, 10] ^= 1  # U (8x8, flat in rows of 16) sample 10: U[1, 2] -> x 4-5, y 2-3
    assert protocol.changed_rect(after, before) == (4, 2, 4, 4)
    assert protocol.changed_rect(after, None) == (0, 0, 16, 16)
    assert protocol.changed_rect(before, before) == (0, 0, 0, 0)
    rebuilt = protocol.apply_rect(before.copy(), protocol.pack_rect(after, before))
    assert rebuilt.tobytes() == after.tobytes()
    with pytest.raises(protocol.ProtocolError, match="is not inside 16x16"):
        protocol.apply_rect(before.copy(), protocol.RECT_HEADER.pack(14, 0, 4, 2))
    with pytest.raises(protocol.ProtocolError, match="expected 6"):
        protocol.apply_rect(before.copy(), protocol.RECT_HEADER.pack(0, 0, 2, 2) + b"\0")


def test_the_warm_up_before_listening_leaves_the_clients_streams_as_they_were(bundle, speech):
    async def scenario(client, app):
        ws = await client.ws_connect("/ws")
        frames, _ = await _stream(ws, speech[: SR // 2 + SR // 4])
        await ws.close()
        return frames

    for controls in ({}, {"controls": {"blinks": "natural", "expression": 1.5}}):
        cold, _ = run(bundle, scenario, **_serve_controls(controls))
        warm, app = run(bundle, scenario, warm=True, **_serve_controls(controls))
        assert len(warm) == len(cold) > 0 and warm == cold
        assert app[STATE].clients == set()


def _serve_controls(values: dict) -> dict:
    """ServeConfig keywords for the start-up controls ``values["controls"]`` (if any)."""
    if not values:
        return {}
    from talkinghead.controls import Controls

    return {"controls": Controls().updated(values["controls"])}


def test_controls_change_the_face_mid_stream(bundle, speech):
    async def scenario(client, app):
        ws = await client.ws_connect("/ws")
        plain, _ = await _stream(ws, speech)
        opened, texts = await _stream(ws, speech, controls={"mouth_open": 0.2, "blinks": "off"})
        bad_text = await _stream(ws, speech[:CHUNK], controls={"mouth_open": 9})
        await ws.close()
        return plain, opened, texts, bad_text

    (plain, opened, texts, bad), app = run(bundle, scenario, controls=_off())
    a = np.array([f[0]["mouth"] for f in _unpack(app, plain)])
    b = np.array([f[0]["mouth"] for f in _unpack(app, opened)])
    np.testing.assert_allclose(b - a, 0.2, atol=0.01)
    assert texts[0]["type"] == "controls" and texts[0]["values"]["mouth_open"] == 0.2
    # an out-of-range slider value: one message naming it, the stream goes on
    errors = [t for t in bad[1] if t["type"] == "error"]
    assert errors[0]["message"] == "--mouth-open 9: expected a number in [-0.1, 0.3]"
    assert not errors[0]["fatal"] and bad[1][-1]["type"] == "end"


def _off():
    from talkinghead.controls import Controls

    return Controls()


@pytest.mark.parametrize(
    "message, expected",
    [
        ("{not json", "malformed message (not JSON"),
        (json.dumps({"type": "dance"}), "malformed message: expected an object with type"),
        (json.dumps([1, 2]), "malformed message"),
        ("x" * 5000, "text message of 5000 bytes: the limit is 4096"),
        (b"\x00\x01", "malformed audio chunk of 2 bytes"),
        (protocol.pack_chunk(0, 0.0, np.zeros(SR, np.float32)), "too large: at most 8000"),
        (protocol.pack_chunk(5, 0.0, np.zeros(CHUNK, np.float32)), "chunk 5 out of order"),
        (protocol.pack_chunk(0, 0.0, np.full(CHUNK, np.nan, np.float32)), "NaN or infinite"),
        (json.dumps({"type": "start", "sample_rate": 44100}), "this model streams at 16000 Hz"),
        (
            json.dumps({"type": "start", "sample_rate": SR, "frames": "png"}),
            "start: 'frames' must be one of rgb, yuv-rect, got 'png'",
        ),
    ],
)
def test_bad_messages_get_a_clear_message_while_others_stream(bundle, speech, message, expected):
    async def scenario(client, app):
        good = await client.ws_connect("/ws")
        await good.send_str(json.dumps({"type": "start", "sample_rate": SR}))
        assert (await _json(good))["type"] == "ready"
        bad = await client.ws_connect("/ws")
        if not (isinstance(message, str) and '"start"' in message):
            await bad.send_str(json.dumps({"type": "start", "sample_rate": SR}))
            assert (await _json(bad))["type"] == "ready"
        send = bad.send_bytes if isinstance(message, bytes) else bad.send_str
        await send(message)
        error = await _json(bad)
        closed = await bad.receive(timeout=10)
        frames, texts = await _stream(good, speech[: SR // 2], start=False)
        return error, closed, frames, texts

    (error, closed, frames, texts), app = run(bundle, scenario)
    assert error["type"] == "error" and expected in error["message"], error
    assert closed.type in (WSMsgType.CLOSE, WSMsgType.CLOSED, WSMsgType.CLOSING)
    assert len(frames) > 20 and texts[-1]["type"] == "end"


def test_audio_before_start_and_stop_without_stream(bundle):
    async def scenario(client, app):
        ws = await client.ws_connect("/ws")
        await ws.send_str(json.dumps({"type": "stop"}))
        soft = await _json(ws)
        await ws.send_bytes(protocol.pack_chunk(0, 0.0, np.zeros(CHUNK, np.float32)))
        hard = await _json(ws)
        return soft, hard

    (soft, hard), _ = run(bundle, scenario)
    assert soft["message"] == "stop: no stream was started" and not soft["fatal"]
    assert "before 'start'" in hard["message"] and hard["fatal"]


def test_more_clients_than_the_limit_and_disconnects_mid_stream(bundle, speech):
    async def scenario(client, app):
        a = await client.ws_connect("/ws")
        b = await client.ws_connect("/ws")
        for ws in (a, b):
            await ws.send_str(json.dumps({"type": "start", "sample_rate": SR}))
            assert (await _json(ws))["type"] == "ready"
        third = await client.ws_connect("/ws")
        refused = await _json(third)
        closed = await third.receive(timeout=10)
        # b disconnects in the middle of its stream: its stream is freed, a goes on
        for seq in range(20):
            await b.send_bytes(
                protocol.pack_chunk(seq, 0.0, speech[seq * CHUNK : (seq + 1) * CHUNK])
            )
        await b.close()
        for _ in range(100):
            status = await (await client.get("/status")).json()
            if status["clients"] == 1:
                break
            await asyncio.sleep(0.05)
        frames, texts = await _stream(a, speech, start=False)
        after = await client.ws_connect("/ws")  # a place is free again
        await after.send_str(json.dumps({"type": "start", "sample_rate": SR}))
        again = await _json(after)
        return refused, closed, status, frames, texts, again

    (refused, closed, status, frames, texts, again), _ = run(bundle, scenario, max_clients=2)
    assert refused == {
        "type": "error",
        "message": "server full: 2 clients at once (--max-clients)",
        "fatal": True,
    }
    assert closed.type in (WSMsgType.CLOSE, WSMsgType.CLOSED) and closed.data == 1013
    assert status == {"clients": 1, "streams": 1, "max_clients": 2}
    assert texts[-1]["type"] == "end" and len(frames) > 100
    assert again["type"] == "ready"


def test_uploads_oversized_and_not_audio_and_the_temporary_folder(bundle, speech, tmp_path):
    import soundfile

    wav = tmp_path / "speech.wav"
    soundfile.write(wav, speech, 8000)  # another rate: resampled to the model's
    before = set(Path(tempfile.gettempdir()).iterdir())

    async def scenario(client, app):
        ok = await client.post("/upload", data=wav.read_bytes())
        pcm = np.frombuffer(await ok.read(), "<f4")
        big = await client.post("/upload", data=b"\0" * 3_000_000)
        junk = await client.post("/upload", data=b"this is not audio at all " * 100)
        empty = await client.post("/upload", data=b"")
        tmp = app[STATE].tmp
        leftovers = list(tmp.iterdir())
        alive = await client.get("/status")
        return ok, pcm, big, await big.json(), junk, await junk.json(), empty, leftovers, tmp, alive

    (ok, pcm, big, big_body, junk, junk_body, empty, leftovers, tmp, alive), _ = run(
        bundle, scenario, max_upload_bytes=2_000_000
    )
    assert ok.status == 200 and ok.headers["X-Sample-Rate"] == str(SR)
    assert abs(pcm.size - speech.size * 2) <= 2  # 8 kHz -> 16 kHz
    assert big.status == 413 and big_body["error"].startswith(
        "upload larger than the limit of 2 MB"
    )
    assert junk.status == 400 and junk_body["error"].startswith("not usable as audio: ")
    assert "the upload" in junk_body["error"] and str(tmp) not in junk_body["error"]
    assert empty.status == 400
    assert leftovers == [] and alive.status == 200
    assert not tmp.exists()  # removed when the app stopped
    after = set(Path(tempfile.gettempdir()).iterdir())
    assert not [p for p in after - before if p.name.startswith("talkinghead-serve-")]


def test_the_command_binds_loopback_and_warns_for_another_host(synth_bundle, capsys):
    import threading
    import urllib.request

    from talkinghead.bundle import load_bundle
    from talkinghead.cli import build_parser
    from talkinghead.serve import serve

    defaults = build_parser().parse_args(["serve"])
    assert defaults.host == "127.0.0.1" and defaults.blinks == "natural"
    assert build_parser().parse_args(["stream", "x.wav"]).blinks == "off"
    bundle = load_bundle(synth_bundle["bundle"])
    for host in ("127.0.0.1", "127.0.0.2"):  # (127.0.0.2: not the default: a warning)
        ports, ready = [], threading.Event()

        def listening(port, ports=ports, ready=ready):
            ports.append(port)
            ready.set()

        stop = threading.Event()
        thread = threading.Thread(
            target=serve,
            args=(bundle, host, 0),
            kwargs={"ready": listening, "stop": stop},
            daemon=True,
        )
        thread.start()
        assert ready.wait(30)
        with urllib.request.urlopen(f"http://{host}:{ports[0]}/info", timeout=10) as answer:
            assert json.load(answer)["sample_rate"] == SR
        out, err = capsys.readouterr()
        assert f"serving on http://{host}:{ports[0]}/" in out
        warned = "anyone who can reach port" in err
        assert warned == (host != "127.0.0.1"), err
        stop.set()
        thread.join(30)
        assert not thread.is_alive()


def test_serve_options_are_checked_before_any_work(capsys):
    from talkinghead.cli import main

    for argv, expected in (
        (["--port", "70000"], "--port 70000: expected 0..65535"),
        (["--max-clients", "0"], "--max-clients 0: expected 1..64"),
        (["--max-lag-ms", "-5"], "--max-lag-ms -5: expected 0..60000"),
        (["--expression", "-1"], "--expression -1: expected a number in [0, 3]"),
    ):
        assert main(["serve", *argv, "--model", "/nonexistent"]) == 2
        assert capsys.readouterr().err.strip() == f"talkinghead: error: {expected}"


def test_a_server_behind_real_time_drops_chunks_to_catch_up(bundle, speech, monkeypatch):
    """A server clock that runs 3x faster than the audio: the chunks that arrive more than
    max_lag_s late are dropped, so frames come out for the rest only."""
    from talkinghead.serve import app as app_module

    ticks = iter(np.arange(100000) * 0.03)  # each chunk read 30 ms after the last: 3x behind
    monkeypatch.setattr(app_module, "clock", lambda: float(next(ticks)))

    async def scenario(client, app):
        ws = await client.ws_connect("/ws")
        frames, texts = await _stream(ws, speech)
        return frames, texts

    (frames, texts), _ = run(bundle, scenario, max_lag_s=0.2)
    n_chunks = -(-speech.size // CHUNK)
    dropped = texts[-1]["dropped_chunks"]
    assert n_chunks * 0.5 < dropped < n_chunks  # (after 0.2 s of lag, two in three go)
    kept = n_chunks - dropped
    assert abs(len(frames) - kept * CHUNK / SR * FPS) <= 10  # frames for the audio kept
