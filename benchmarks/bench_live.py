"""Benchmark of ``talkinghead serve``: latency from audio capture to frame, live, on one core.

Model: the synthesis benchmark's real-size bundle (random-weight causal UUF 262 with the
workflow's input delay of 2 frames, a 320x256 AAM; ``benchmarks/bench_synthesize.py``).
Audio: CMU ARCTIC ``arctic_a0007`` (the pysptk sample, 4.0 s) at 44.1 kHz, then 1 s of digital
silence, in 10 ms chunks, paced in real time.

The server runs in its own process pinned to one CPU (``sched_setaffinity``; ``--cpu``), the
clients and Chromium on the others (as a browser on the user's own machine would), low-latency
mode, frames rendered at 320x256, no chunk dropped however far behind it falls
(``--max-lag-ms 0``, the default here: the figures are the pipeline's own). Two ways to
feed it:

- ``client`` (default): N Python WebSocket clients at once (``--clients 1 2``; their frames as
  the page's changed I420 rectangles, ``--frames rgb`` for whole RGB frames), each sending
  the recording chunk by chunk in real time with its capture time; latency of a frame =
  when the client has received it - when the sound at the frame's centre was captured
  (``capture_ms - (available_s - time) * 1000``, the protocol's own stamps);
- ``--browser``: headless Chromium with the recording as its fake microphone
  (``--use-file-for-fake-audio-capture``) on the page; latency = frame drawn in the canvas -
  sound at its centre captured (the page's own figures, ``window.__th.frames``).

Printed per run: median, 95th percentile and max latency over the frames after the first
second, frames received, the server's CPU use as a share of its core, the load average.
Target (issue 26): p95 <= 150 ms end to end on one core with 10 ms chunks.

``--model results/synthetic/model`` serves a trained bundle instead (the reproduced one), the
same measure.

Run: ``.venv/bin/python benchmarks/bench_live.py [--clients 1 2] [--browser] [--max-lag-ms 250]
[--model DIR]``
"""

from __future__ import annotations

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import asyncio  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

warnings.simplefilter("ignore")

from bench_synthesize import SR, load_utterance, make_bundle  # noqa: E402

from talkinghead.serve import protocol  # noqa: E402

CHUNK_S = 0.010
SERVER = """
import os, sys
os.sched_setaffinity(0, {%d})
import torch
torch.set_num_threads(1)
from talkinghead.bundle import load_bundle
from talkinghead.serve import ServeConfig, serve
config = ServeConfig(max_clients=8, max_lag_s=float(sys.argv[2]))
serve(load_bundle(sys.argv[1]), "127.0.0.1", 0, config)
"""


def start_server(bundle: Path, cpu: int, max_lag_s: float) -> tuple[subprocess.Popen, int]:
    proc = subprocess.Popen(
        [sys.executable, "-c", SERVER % cpu, str(bundle), str(max_lag_s)],
        stdout=subprocess.PIPE,
        text=True,
    )
    line = proc.stdout.readline()
    if "serving on" not in line:
        proc.kill()
        raise SystemExit(f"the server did not start: {line!r}")
    return proc, int(line.split(":")[2].split("/")[0])


def cpu_of(pid: int) -> float:
    """User + system CPU seconds of a process so far."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


DROPPED: list[int] = []  # chunks the server dropped, per client run


async def one_client(port: int, signal: np.ndarray, frames_as: str = "yuv-rect") -> list[float]:
    import aiohttp

    latencies = []
    n = int(round(CHUNK_S * SR))
    async with aiohttp.ClientSession() as session:
        async with session.ws_connect(f"ws://127.0.0.1:{port}/ws", max_msg_size=1 << 24) as ws:
            start = {"type": "start", "sample_rate": SR, "frames": frames_as}
            await ws.send_str(json.dumps(start))
            ready = json.loads((await ws.receive()).data)
            frame_size = tuple(ready["frame_size"])

            async def receive():
                image = None  # (yuv-rect: the frame each message's rectangle goes into)
                async for msg in ws:
                    if msg.type == aiohttp.WSMsgType.BINARY:
                        got = time.perf_counter() * 1000.0
                        head, image = protocol.unpack_frame(msg.data, frame_size, frames_as, image)
                        centre = head["capture_ms"] - (head["available_s"] - head["time"]) * 1e3
                        if head["time"] >= 1.0:
                            latencies.append(got - centre)
                    elif json.loads(msg.data)["type"] in ("end", "error"):
                        DROPPED.append(json.loads(msg.data).get("dropped_chunks", 0))
                        return

            task = asyncio.create_task(receive())
            t0 = time.perf_counter()
            for seq, pos in enumerate(range(0, signal.size, n)):
                due = t0 + (seq + 1) * CHUNK_S  # the chunk is complete at its last sample
                await asyncio.sleep(max(0.0, due - time.perf_counter()))
                stamp = time.perf_counter() * 1000.0
                await ws.send_bytes(protocol.pack_chunk(seq, stamp, signal[pos : pos + n]))
            await ws.send_str(json.dumps({"type": "stop"}))
            await task
    return latencies


def browser_run(port: int, signal: np.ndarray, folder: Path) -> list[float]:
    import soundfile
    from playwright.sync_api import sync_playwright

    from talkinghead.serve import fake_microphone_args

    wav = folder / "mic.wav"
    soundfile.write(wav, signal, SR, subtype="PCM_16")
    args = fake_microphone_args(wav)
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path="/usr/bin/chromium", args=args)
        page = browser.new_page()
        page.goto(f"http://127.0.0.1:{port}/")
        page.wait_for_function("window.__th.state === 'idle'", timeout=60000)
        page.click("#mic")
        frames = int((signal.size / SR + 0.5) * 60)
        page.wait_for_function(f"window.__th.frames.length >= {frames}", timeout=120000)
        rows = page.evaluate("window.__th.frames")
        browser.close()
    return [r["latency"] for r in rows if r["time"] >= 1.0]


def report(label: str, latencies: list[float], cpu_share: float, cpu_per_audio: float) -> None:
    x = np.asarray(latencies)
    print(
        f"{label}: {x.size} frames; latency median {np.median(x):.1f} ms, 95th percentile "
        f"{np.percentile(x, 95):.1f} ms, max {x.max():.1f} ms; server CPU {100 * cpu_share:.0f}% "
        f"of its core over the run, {cpu_per_audio:.2f} CPU s per second of audio per client "
        f"(under 1/clients keeps one core real time); load average {os.getloadavg()[0]:.2f}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clients", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--browser", action="store_true", help="also a headless Chromium run")
    parser.add_argument("--cpu", type=int, default=0, help="the CPU the server is pinned to")
    parser.add_argument(
        "--frames",
        choices=protocol.FRAME_FORMATS,
        default="yuv-rect",
        help="how the Python clients take their frames (default yuv-rect, as the page does)",
    )
    parser.add_argument(
        "--model",
        type=Path,
        help="a bundle folder to serve (e.g. results/synthetic/model after make reproduce) "
        "instead of the benchmark's random-weight one",
    )
    parser.add_argument(
        "--max-lag-ms",
        type=float,
        default=0.0,
        help="the server's --max-lag-ms (default 0: nothing dropped, the pipeline's own "
        "latency; 250 shows the live default, which drops audio when behind)",
    )
    args = parser.parse_args()
    speech, _ = load_utterance()
    signal = np.concatenate([speech, np.zeros(SR, np.float32)]).astype(np.float32)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        bundle = args.model if args.model else make_bundle(folder / "model", speech)
        proc, port = start_server(bundle, args.cpu, args.max_lag_ms / 1000.0)
        others = os.sched_getaffinity(0) - {args.cpu}
        if others:  # the clients (and Chromium, their child) off the server's core
            os.sched_setaffinity(0, others)
        print(
            f"server on CPU {args.cpu}; clients on CPU(s) "
            f"{', '.join(map(str, sorted(others))) or 'the same one (a one-CPU machine)'}"
        )
        try:
            for n in args.clients:
                c0, t0 = cpu_of(proc.pid), time.perf_counter()

                async def many(n=n):
                    clients = (one_client(port, signal, args.frames) for _ in range(n))
                    return await asyncio.gather(*clients)

                runs = asyncio.run(many())
                cpu, wall = cpu_of(proc.pid) - c0, time.perf_counter() - t0
                per_audio = cpu / (n * signal.size / SR)
                latencies = [x for r in runs for x in r]
                report(f"{n} client(s), 10 ms chunks", latencies, cpu / wall, per_audio)
                if args.max_lag_ms:
                    chunks = -(-signal.size // int(round(CHUNK_S * SR)))
                    print(f"  chunks dropped to keep up, per client: {DROPPED[-n:]} of {chunks}")
            if args.browser:
                c0, t0 = cpu_of(proc.pid), time.perf_counter()
                latencies = browser_run(port, signal, folder)
                cpu, wall = cpu_of(proc.pid) - c0, time.perf_counter() - t0
                per_audio = cpu / (signal.size / SR)  # (the page streams a little more)
                report("headless Chromium page, fake microphone", latencies, cpu / wall, per_audio)
        finally:
            proc.terminate()
            proc.wait(10)


if __name__ == "__main__":
    main()
