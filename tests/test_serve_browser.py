"""``talkinghead serve`` in a real headless Chromium with a recording as its fake microphone:
frames arrive, the mouth follows the speech and closes in its silences, a slider changes the
face, closing the tab frees the server's stream."""

from __future__ import annotations

import json
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from talkinghead.serve import fake_microphone_args, protocol
from talkinghead.video import yuv420_to_rgb

CHROMIUM = "/usr/bin/chromium"
SR, FPS = 16000, 60.0  # the conftest bundle's

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        not Path(CHROMIUM).is_file(),
        reason=f"{CHROMIUM} is missing (Debian package 'chromium'): no browser to run the page",
    ),
]


def start_server(bundle, **config) -> tuple[int, threading.Event]:
    """``serve`` on a free loopback port in a daemon thread; returns the port and the event
    that stops it."""
    from talkinghead.serve import ServeConfig, serve

    ports, ready, stop = [], threading.Event(), threading.Event()

    def listening(port):
        ports.append(port)
        ready.set()

    thread = threading.Thread(
        target=serve,
        args=(bundle, "127.0.0.1", 0, ServeConfig(**config)),
        kwargs={"ready": listening, "stop": stop},
        daemon=True,
    )
    thread.start()
    assert ready.wait(60), "the server did not start"
    return ports[0], stop


def status(port: int) -> dict:
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/status", timeout=10) as answer:
        return json.load(answer)


def recording(speechlike, seconds: float = 2.5) -> np.ndarray:
    """0.8 s of digital silence, ``seconds`` of speech-like bursts, 1.5 s of digital silence."""
    speech = speechlike(np.random.default_rng(4), seconds)
    lead, tail = np.zeros(int(0.8 * SR), np.float32), np.zeros(int(1.5 * SR), np.float32)
    return np.concatenate([lead, speech, tail])


def wait_for(page, condition: str, timeout_s: float):
    page.wait_for_function(condition, timeout=timeout_s * 1000)


def test_the_page_with_a_fake_microphone(bundle, speechlike, tmp_path, capsys):
    sync_api = pytest.importorskip("playwright.sync_api")
    import soundfile

    from talkinghead.controls import Controls, frame_levels_db

    signal = recording(speechlike)
    wav = tmp_path / "mic.wav"
    soundfile.write(wav, signal, SR, subtype="PCM_16")
    # (max_lag_s 0: every chunk is heard, however loaded the test machine is)
    port, stop = start_server(bundle, controls=Controls(), max_clients=2, max_lag_s=0.0)
    seconds = signal.size / SR
    with sync_api.sync_playwright() as pw:
        args = fake_microphone_args(wav)
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=args)
        page = browser.new_page()
        page.goto(f"http://127.0.0.1:{port}/")
        wait_for(page, "window.__th.state === 'idle'", 30)
        page.click("#mic")
        # the whole file and some of its repeated silent last buffer
        wait_for(page, f"window.__th.frames.length >= {int((seconds + 0.5) * FPS)}", 60)
        frames = page.evaluate("window.__th.frames")
        sent = page.evaluate("window.__th.acks")[0]["values"]  # the sliders' start: neutral
        assert {k: sent[k] for k in ("expression", "upper_face", "mouth_open", "blink_rate")} == {
            "expression": 1.0,
            "upper_face": 1.0,
            "mouth_open": 0.0,
            "blink_rate": 20.0,
        }
        assert status(port) == {"clients": 1, "streams": 1, "max_clients": 2}
        # a slider: the mouth-open offset; the face changes in the frames after it
        acks = len(page.evaluate("window.__th.acks"))
        page.evaluate(
            "() => { const s = document.getElementById('control-mouth_open');"
            " s.value = 0.2; s.dispatchEvent(new Event('input')); }"
        )
        wait_for(page, f"window.__th.acks.length > {acks}", 30)
        ack = page.evaluate("window.__th.acks")[-1]
        assert ack["values"]["mouth_open"] == 0.2
        wait_for(page, f"window.__th.frames.length >= {ack['frames'] + 40}", 30)
        moved = page.evaluate("window.__th.frames")[ack["frames"] + 10 : ack["frames"] + 40]
        errors = page.evaluate("window.__th.errors")
        # the page's own YUV -> RGB of a rectangle, against the project's (video.yuv420_to_rgb)
        i420 = np.random.default_rng(5).integers(0, 256, (6, 4), dtype=np.uint8)  # 4x4
        message = bytes(protocol.FRAME_HEADER.size) + protocol.pack_rect(i420, None)
        shown = page.evaluate(
            "(bytes) => { const b = new Uint8Array(bytes).buffer; drawRect(b); const out = [];"
            " for (let r = 0; r < 4; r++) for (let k = 0; k < 4; k++) for (let c = 0; c < 3; c++)"
            " out.push(image.data[4 * (r * image.width + k) + c]); return out; }",
            list(message),
        )
        page.close()  # closing the tab frees the stream (once the chunks already sent are done)
        for _ in range(600):
            if status(port)["clients"] == 0:
                break
            time.sleep(0.1)
        freed = status(port)
        browser.close()
    stop.set()
    latency = np.array([f["latency"] for f in frames[int(FPS) :]])
    with capsys.disabled():
        print(
            f"\n  page latency over {latency.size} frames: median {np.median(latency):.0f} ms, "
            f"95th percentile {np.percentile(latency, 95):.0f} ms"
        )
    assert errors == []
    expected = yuv420_to_rgb(i420).astype(int).ravel()
    assert np.abs(np.array(shown) - expected).max() <= 1, (shown, expected)
    assert freed == {"clients": 0, "streams": 0, "max_clients": 2}
    indices = [f["index"] for f in frames]
    assert indices == list(range(len(frames)))  # every frame, in order
    mouth = np.array([f["mouth"] for f in frames])
    # the file's speech, found in the frames at the lag where it matches best (the fake
    # device starts playing when it is opened, before the page's first chunk)
    loud = frame_levels_db(signal, SR, int(seconds * FPS), FPS) > -40
    best = max(
        range(0, int(0.6 * FPS)),
        key=lambda lag: np.corrcoef(mouth[: loud.size - lag], loud[lag:])[0, 1],
    )
    speaking = np.zeros(mouth.size, bool)
    speaking[: loud.size - best] = loud[best:]
    silent_tail = mouth[-30:]  # the repeated digital silence at the end
    r = np.corrcoef(mouth[: loud.size - best], loud[best:])[0, 1]
    assert r > 0.5, r  # the mouth moves with the speech
    assert np.percentile(mouth[speaking], 75) > silent_tail.max() + 0.05
    assert silent_tail.max() - silent_tail.min() < 0.01  # closed and still in silence
    lead = mouth[: max(1, int(0.5 * FPS) - best)]
    assert lead.max() < np.percentile(mouth[speaking], 75)
    after = np.array([f["mouth"] for f in moved])
    np.testing.assert_allclose(after, silent_tail.mean() + 0.2, atol=0.02)
    assert (
        abs(np.mean([f["mean"] for f in moved]) - np.mean([f["mean"] for f in frames[-30:]])) > 0.1
    )
    assert np.all(latency > 0)  # (the figures are the benchmark's: benchmarks/bench_live.py)
