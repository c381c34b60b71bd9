"""``talkinghead serve``: a local web app that turns the microphone (or a dropped file) into
a live talking head, with the controls of :mod:`talkinghead.controls` as sliders.

Why aiohttp: one 1.8 MB wheel (and six small pure or C-accelerated ones) with an HTTP and
WebSocket server built in, on asyncio; gradio would bring 30 MB and 28 packages, a hub
client among them, for one page. The page (``static/index.html``) is plain HTML and
JavaScript in one file, with no external script, font or stylesheet, so it works offline.

It binds 127.0.0.1 unless ``host`` says otherwise; then :func:`serve` warns that anyone who
can reach the port can use it. The application: :mod:`talkinghead.serve.app`; the messages:
:mod:`talkinghead.serve.protocol`.
"""

from __future__ import annotations

import asyncio
import sys

from talkinghead.serve.app import ServeConfig, make_app, warm_up

LOOPBACK = ("127.0.0.1", "localhost", "::1")

__all__ = ["LOOPBACK", "ServeConfig", "fake_microphone_args", "make_app", "serve"]


def fake_microphone_args(wav) -> list[str]:
    """Headless Chromium flags that make the recording ``wav`` the page's microphone (for the
    browser test and the latency benchmark): played once (``%noloop``; then its last buffer
    repeats, so it must end in digital silence), the permission granted without asking. Any
    option after ``%`` other than ``noloop`` crashes Chromium at start-up."""
    from talkinghead.study import BROWSER_ARGS

    return [
        *BROWSER_ARGS,
        "--use-fake-device-for-media-stream",
        "--use-fake-ui-for-media-stream",
        f"--use-file-for-fake-audio-capture={wav}%noloop",
        "--autoplay-policy=no-user-gesture-required",
    ]


def serve(
    bundle, host: str = "127.0.0.1", port: int = 8000, config=None, ready=None, stop=None
) -> None:
    """Run the app until interrupted (Ctrl-C or SIGTERM), or until the ``threading.Event``
    ``stop`` is set; prints its address on stdout and, for a ``host`` other than loopback, a
    warning on stderr. ``ready(port)`` is called once it listens (tests). The temporary
    folder is removed on the way out."""
    from aiohttp import web

    if host not in LOOPBACK:
        print(
            f"talkinghead: warning: serving on {host}: anyone who can reach port {port} can "
            "use this server (its microphone streams and its CPU); use the default "
            "127.0.0.1 to keep it on this machine",
            file=sys.stderr,
            flush=True,
        )
    app = make_app(bundle, config)
    warm_up(app)

    async def run():
        runner = web.AppRunner(app, handle_signals=False, access_log=None)
        await runner.setup()
        try:
            site = web.TCPSite(runner, host, port)
            await site.start()
            bound = site._server.sockets[0].getsockname()[1] if site._server else port
            print(f"serving on http://{host}:{bound}/ (Ctrl-C to stop)", flush=True)
            if ready is not None:
                ready(bound)
            while stop is None or not stop.is_set():
                await asyncio.sleep(0.1 if stop is not None else 3600)
        finally:
            await runner.cleanup()

    try:
        asyncio.run(run())
    except KeyboardInterrupt:
        print("talkinghead: stopped", file=sys.stderr)
