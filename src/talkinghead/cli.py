"""The ``talkinghead`` command: speech in, talking head out (paper section 2, Fig. 1).

``talkinghead synthesize speech.wav -o head.mp4`` runs the trained acoustic network of a model
bundle over a recording and renders the AAM face with the recording's sound;
``talkinghead stream speech.wav -o head.mp4`` does the same through the low-latency streaming
mode (causal network, audio fed in chunks as from a live microphone) and reports its latency.
See ``talkinghead --help`` and ``talkinghead <command> --help``.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import threading
import time
import warnings
from pathlib import Path

from talkinghead import __version__, numerics
from talkinghead.errors import InputError

EXIT_OK = 0
EXIT_ERROR = 1  # anything unexpected (a bug): one line, no traceback
EXIT_BAD_INPUT = 2  # bad input file, option or model (also argparse's usage errors)
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143  # SIGTERM

DESCRIPTION = """\
Speech-driven talking heads with expression and intonation: turn any recording (WAV, FLAC,
MP3, or the audio track of a video; any sample rate, mono or stereo, any length) into an
expressive talking-head video, using a trained model bundle (acoustic network + AAM).
"""

EPILOG = f"""\
examples:
  talkinghead synthesize speech.wav -o head.mp4
  talkinghead synthesize talk.mp3 -o head.mp4 --size 640x512 --fps 25 --codes codes.csv
  talkinghead synthesize speech.flac --no-video --landmarks landmarks.npz
  talkinghead stream speech.wav -o head.mp4 --chunk-ms 10 --low-latency
  talkinghead synthesize speech.wav -o head.mp4 --blinks natural --expression 1.3
  talkinghead synthesize speech.wav -o head.mp4 --face photo.jpg   (any photo as the face)
  talkinghead serve          (then open http://127.0.0.1:8000/ in a browser)
  (`talkinghead synthesize --help`, `talkinghead stream --help`, `talkinghead serve --help`)

model:
  --model DIR names a model bundle folder (model.json, network.pt, causal.pt, aam.npz and
  controls.npz). The default is ${{TALKINGHEAD_MODEL}} if set, else results/synthetic/model in
  the current folder; make it with `make reproduce` or
  `snakemake --cores 2 results/synthetic/model/model.json`.

exit status:
  {EXIT_OK}    success
  {EXIT_ERROR}    unexpected internal error (reported in one line; set TALKINGHEAD_DEBUG=1 for
       the traceback)
  {EXIT_BAD_INPUT}    bad input: a missing, unreadable or empty file, a file with no audio, a bad
       option value, or a model bundle that is missing, corrupt or of an incompatible version
  {EXIT_INTERRUPTED}  interrupted (Ctrl-C)
  {EXIT_TERMINATED}  terminated (SIGTERM)
  On any error or interruption no output is left behind: outputs appear together at the end.

limits: recordings of 8 kHz to 192 kHz, at most --max-duration seconds (default 3600), with
  finite sample values within +-64; a WAV or FLAC file shorter than its header declares
  (truncated) is refused unless --allow-truncated.

A silent recording is not an error: it gives the face the network predicts for silence.
"""

SYNTH_HELP = """\
Turn a recording into a talking-head video: acoustic features of every frame, the acoustic
network over the whole utterance (bidirectional; --causal for the causal network), AAM
decoding, H.264 + AAC video with the input's sound. Long recordings run in bounded memory.
A progress bar is drawn on stderr when it is a terminal.
"""

STREAM_HELP = """\
Run the low-latency streaming mode over a file, simulating a live microphone: the audio
(resampled once to the model's rate) is pushed in chunks of --chunk-ms, features are computed
incrementally and the causal network steps through them with its state, frames are decoded as
they come out. Writes the same outputs as `synthesize` and prints a latency summary on stdout:
the algorithmic look-ahead, the computing time per chunk and the audio-in to frame-out latency.
Default (exact) mode waits until every feature row equals the offline one (look-ahead 133 ms
at 60 fps); --low-latency emits a row once its deltas are final (83 ms) with F0 from the audio
received so far (SWIPE' analyses shared by the rows 33 ms or more behind the audio it saw). A
causal network trained with an input delay of d frames (the workflow's default: 2) emits each
code d frame periods sooner: 50 ms of look-ahead in the low-latency mode.
"""

OUTPUT_TABLES = """\
tables: --codes/--landmarks write .csv (one row a frame: frame, time in s, values) or .npz
(codes: 'codes' (F,D), 'times', 'fps', 'names'; landmarks: 'landmarks' (F,68,2) x,y pixels in
the output frame, 'times', 'fps', 'frame_size' (H,W)). Code columns: p1..pS shape, a1..aA
appearance parameters, as many as the model's AAM has (8 + 8 by default; AAM units: standard
deviations of each component).
"""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line usage errors (exit status 2)."""

    def error(self, message):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _common_outputs(p: argparse.ArgumentParser) -> None:
    p.add_argument("input", help="speech recording: WAV, FLAC, MP3 or a video with sound")
    p.add_argument(
        "-o", "--output", metavar="OUT.mp4", help="video to write (.mp4: H.264 + AAC; .avi: MJPEG)"
    )
    p.add_argument(
        "--model",
        metavar="DIR",
        help="model bundle folder (default: $TALKINGHEAD_MODEL or results/synthetic/model)",
    )
    p.add_argument(
        "--size",
        metavar="WxH",
        help="output frame size in pixels, even numbers (default: the AAM's training frames; "
        "the face is scaled to fit)",
    )
    p.add_argument(
        "--codes",
        metavar="FILE",
        help="also write the code of every frame with time stamps (.csv or .npz)",
    )
    p.add_argument(
        "--landmarks",
        metavar="FILE",
        help="also write the 68 landmarks of every frame (.csv or .npz), e.g. to drive a robot "
        "face or a 3D rig",
    )
    p.add_argument("--no-video", action="store_true", help="write no video (only the tables)")
    p.add_argument(
        "--face",
        metavar="PHOTO",
        help="animate this photo instead of the model's own face (its landmarks are found "
        "automatically: needs `make annotate-env`; the video is framed around the head, see "
        "--face-frame)",
    )
    p.add_argument(
        "--face-index",
        type=int,
        metavar="N",
        help="with several faces in the photo, use the N-th largest (default 1)",
    )
    p.add_argument(
        "--face-frame",
        metavar="head|photo",
        help="with --face: 'head' (default) frames the video around the head (hair, ears, the "
        "top of the shoulders) at about the model's frame size, as fast as the model's own "
        "face; 'photo' keeps the whole photo (at most 800 px a side): slower, the time grows "
        "with its pixels",
    )
    p.add_argument(
        "--max-duration",
        type=float,
        default=3600.0,
        metavar="SECONDS",
        help="refuse longer recordings (default 3600 s; checked from the header before decoding)",
    )
    p.add_argument(
        "--allow-truncated",
        action="store_true",
        help="synthesize a WAV/FLAC file that ends before its header says, with a warning "
        "(default: refuse it as damaged)",
    )
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")
    from talkinghead.controls import add_arguments

    add_arguments(p)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``talkinghead`` command."""
    parser = _Parser(
        prog="talkinghead",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"talkinghead {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    synth = sub.add_parser(
        "synthesize",
        help="turn a recording into a talking-head video",
        description=SYNTH_HELP,
        epilog=OUTPUT_TABLES + "\n" + EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _common_outputs(synth)
    synth.add_argument(
        "--fps",
        type=float,
        help="output frame rate (default: the network's, 60). Another rate resamples the code "
        "sequence in time: each output frame centre gets the linear interpolation of the two "
        "network frames around it",
    )
    synth.add_argument(
        "--causal",
        action="store_true",
        help="use the causal acoustic network of the bundle instead of the bidirectional one",
    )
    stream = sub.add_parser(
        "stream",
        help="the same through the low-latency streaming mode, with a latency summary",
        description=STREAM_HELP,
        epilog=OUTPUT_TABLES + "\n" + EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _common_outputs(stream)
    stream.add_argument(
        "--chunk-ms",
        type=float,
        default=20.0,
        help="audio chunk pushed at a time, in milliseconds (default 20)",
    )
    stream.add_argument(
        "--low-latency",
        action="store_true",
        help="emit frames once their deltas are final (83 ms look-ahead) instead of waiting for "
        "the exact F0 (133 ms)",
    )
    stream.add_argument(
        "--latency-json", metavar="FILE", help="also write the latency summary as JSON"
    )
    serve = sub.add_parser(
        "serve",
        help="a local web app: microphone or dropped file in, live talking head out",
        description=SERVE_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _serve_options(serve)
    from talkinghead.annotate import command as annotate

    parser.commands = {
        "synthesize": synth,
        "stream": stream,
        "serve": serve,
        "annotate": annotate.add_parser(sub),
    }
    return parser


SERVE_HELP = """\
Serve one page that takes the microphone (or a dropped audio file), streams it over a
WebSocket to the causal network (the streaming mode of `talkinghead stream`, low-latency by
default) and draws the talking head live, with the sound, the measured latency and the
controls as sliders. Each browser tab has its own stream, up to --max-clients. The page
loads nothing from elsewhere. It binds 127.0.0.1; --host exposes it to others, with a
warning. Stop it with Ctrl-C. The control flags set the sliders' starting values; blinks
start natural here (a live face that never blinks looks wrong; the page switches them off).
"""


def _serve_options(p: argparse.ArgumentParser) -> None:
    from talkinghead.controls import add_arguments

    p.add_argument("--model", metavar="DIR", help="model bundle folder (as synthesize)")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8000, help="port (default 8000; 0: any free)")
    p.add_argument("--max-clients", type=int, default=4, help="streams at once (default 4), 1..64")
    p.add_argument(
        "--max-upload-mb", type=float, default=50.0, help="largest dropped file (default 50 MB)"
    )
    p.add_argument(
        "--exact",
        action="store_true",
        help="the exact streaming mode (133 ms look-ahead) instead of the low-latency one",
    )
    p.add_argument("--size", metavar="WxH", help="frame size (default: the AAM's)")
    p.add_argument(
        "--max-lag-ms",
        type=float,
        default=250.0,
        help="drop audio that reaches the server this late, to keep latency bounded when the "
        "CPU cannot keep up (default 250; 0: never)",
    )
    add_arguments(p, blinks="natural")


def _say(args, text: str) -> None:
    if not args.quiet:
        print(text, file=sys.stderr, flush=True)


def _check_outputs(args, parser) -> None:
    """Options, the input and every output path, before any work."""
    from talkinghead.outputs import check_outputs

    if args.no_video and args.output:
        parser.error("--no-video and -o/--output contradict each other")
    if not args.no_video and not args.output:
        parser.error("give -o OUT.mp4, or --no-video with --codes/--landmarks")
    if args.no_video and not (args.codes or args.landmarks):
        parser.error("--no-video without --codes or --landmarks leaves nothing to write")
    if args.output and Path(args.output).suffix.lower() not in (".mp4", ".avi"):
        raise InputError(f"{args.output}: the video must be a .mp4 or .avi file")
    for name in ("codes", "landmarks"):
        value = getattr(args, name)
        if value and Path(value).suffix.lower() not in (".csv", ".npz"):
            raise InputError(f"{value}: the {name} file must be .csv or .npz")
    if not 0 < args.max_duration <= 24 * 3600:
        raise InputError(f"--max-duration {args.max_duration:g}: expected 0 < seconds <= 86400")
    if not Path(args.input).is_file():
        raise InputError(f"{args.input}: no such file")
    if args.face_index is not None and not args.face:
        raise InputError("--face-index needs --face PHOTO")
    if args.face_frame is not None:
        from talkinghead.photo_face import check_face_frame

        check_face_frame(args.face_frame)
        if not args.face:
            raise InputError("--face-frame needs --face PHOTO")
    if args.face and args.size:
        raise InputError("--size and --face: the photo sets the frame size; give one")
    check_outputs(_outputs(args))


def _photo(args, bundle):
    """The ``--face`` photo, checked, annotated and framed (:mod:`talkinghead.photo_face`; the
    head frame at most the ``bundle``'s AAM frame's pixel count), or None."""
    if not args.face:
        return None
    from talkinghead.photo_face import load_photo_face

    index = 1 if args.face_index is None else args.face_index
    return load_photo_face(
        args.face,
        face_index=index,
        note=lambda line: _say(args, line),
        frame=args.face_frame or "head",
        pixels=int(bundle.aam.frame_size[0]) * int(bundle.aam.frame_size[1]),
    )


def _outputs(args) -> dict:
    """name -> path of every file the command writes."""
    named = {"video": args.output, "codes": args.codes, "landmarks": args.landmarks}
    named["latency"] = getattr(args, "latency_json", None)
    return {k: Path(v) for k, v in named.items() if v}


def _run_synthesize(args, parser) -> int:
    from talkinghead.bundle import load_bundle
    from talkinghead.controls import check_controls, from_args
    from talkinghead.outputs import parse_size
    from talkinghead.synthesize import synthesize

    _check_outputs(args, parser)
    size = parse_size(args.size) if args.size else None
    if args.fps is not None and not 0 < args.fps <= 240:
        raise InputError(f"--fps {args.fps:g}: expected a frame rate in (0, 240]")
    controls = from_args(args)
    bundle = load_bundle(args.model)
    check_controls(bundle, controls, args.causal)
    photo = _photo(args, bundle)
    t0 = time.perf_counter()
    result = synthesize(
        args.input,
        bundle,
        video=None if args.no_video else args.output,
        fps=args.fps,
        frame_size=size,
        codes_path=args.codes,
        landmarks_path=args.landmarks,
        causal=args.causal,
        progress=False if args.quiet else None,
        max_duration_s=args.max_duration,
        allow_truncated=args.allow_truncated,
        controls=controls,
        photo=photo,
    )
    seconds = time.perf_counter() - t0
    wrote = ", ".join(str(p) for p in result.outputs.values())
    _say(
        args,
        f"wrote {wrote}: {result.n_frames} frames at {result.fps:g} fps "
        f"({result.duration_s:.2f} s of audio) in {seconds:.2f} s "
        f"({result.duration_s / max(seconds, 1e-9):.1f}x real time)",
    )
    return EXIT_OK


def _run_stream(args, parser) -> int:
    import numpy as np

    from talkinghead.bundle import load_bundle
    from talkinghead.controls import check_controls, from_args
    from talkinghead.outputs import Progress, parse_size, write_outputs
    from talkinghead.streaming import Streamer, latency_summary, stream_signal
    from talkinghead.synthesize import load_speech

    _check_outputs(args, parser)
    size = parse_size(args.size) if args.size else None
    if not 1 <= args.chunk_ms <= 1000:
        raise InputError(f"--chunk-ms {args.chunk_ms:g}: expected 1..1000 milliseconds")
    controls = from_args(args)
    bundle = load_bundle(args.model)
    model, _ = bundle.network_for(causal=True)  # clear error if the bundle has none
    check_controls(bundle, controls, True)
    photo = _photo(args, bundle)
    speech = load_speech(
        args.input,
        bundle.sample_rate,
        max_duration_s=args.max_duration,
        allow_truncated=args.allow_truncated,
    )
    render = not args.no_video
    streamer = Streamer(
        bundle,
        render=render,
        frame_size=size,
        low_latency=args.low_latency,
        controls=None if controls.is_neutral() else controls,
        photo=photo,
    )
    size = streamer.frame_size or size or tuple(bundle.aam.frame_size)
    chunk = max(1, int(round(args.chunk_ms / 1000 * streamer.sample_rate)))
    bar = Progress(
        "streaming",
        max(1, int(np.ceil(speech.size / streamer.sample_rate * streamer.fps))),
        enabled=False if args.quiet else None,
    )
    frames = []  # StreamFrames without their images (codes are small)

    def images():
        for frame in stream_signal(streamer, speech, chunk):
            image, frame.image = frame.image, None
            frames.append(frame)
            bar.update(len(frames))
            if image is not None:
                yield image
        bar.close()

    mode = "low-latency" if args.low_latency else "exact"
    summary = []

    def write_latency(path):
        from dataclasses import asdict

        record = {"mode": mode, "network": model.arch, **asdict(summary[0])}
        path.write_text(json.dumps(record, indent=1))

    def codes():
        summary.append(latency_summary(streamer, frames, chunk))
        return np.stack([f.code for f in frames])

    wanted = _outputs(args)
    paths, extra = wanted, {"latency": write_latency} if "latency" in wanted else None
    if photo is not None:
        from talkinghead.photo_face import PhotoRenderer, photo_outputs

        renderer = streamer.photo_renderer or PhotoRenderer(bundle.aam, photo)
        paths, more = photo_outputs(
            wanted, renderer, streamer.fps, size, lambda: np.stack([f.code for f in frames])
        )
        extra = {**(extra or {}), **(more or {})} or None
    write_outputs(
        paths,
        bundle.aam,
        streamer.fps,
        size,
        (speech, streamer.sample_rate),
        codes=codes,
        frames=images(),
        extra=extra,
    )
    if not args.quiet:
        print(f"streaming ({mode} mode, network {model.arch}):")
        for line in summary[0].lines():
            print(f"  {line}")
    _say(args, "wrote " + ", ".join(str(p) for p in wanted.values()))
    return EXIT_OK


def _run_serve(args, parser) -> int:
    from talkinghead.bundle import load_bundle
    from talkinghead.controls import from_args
    from talkinghead.outputs import parse_size
    from talkinghead.serve import ServeConfig, serve

    controls = from_args(args)
    if not 0 <= args.port <= 65535:
        raise InputError(f"--port {args.port}: expected 0..65535")
    if not 1 <= args.max_clients <= 64:
        raise InputError(f"--max-clients {args.max_clients}: expected 1..64")
    if not 0 < args.max_upload_mb <= 2000:
        raise InputError(f"--max-upload-mb {args.max_upload_mb:g}: expected 0 < MB <= 2000")
    if not 0 <= args.max_lag_ms <= 60000:
        raise InputError(f"--max-lag-ms {args.max_lag_ms:g}: expected 0..60000")
    size = parse_size(args.size) if args.size else None
    bundle = load_bundle(args.model)
    config = ServeConfig(
        max_lag_s=args.max_lag_ms / 1000.0,
        frame_size=size,
        low_latency=not args.exact,
        max_clients=args.max_clients,
        max_upload_bytes=int(args.max_upload_mb * 1e6),
        controls=controls,
    )
    serve(bundle, args.host, args.port, config)
    return EXIT_OK


def _run_annotate(args, parser) -> int:
    from talkinghead.annotate import command

    return command.run(args)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``talkinghead``; returns the exit status (see ``talkinghead --help``).

    Never raises: usage errors, ``--help`` and ``--version`` return their status too.
    """
    try:
        return _main(argv)
    except SystemExit as exc:  # argparse: --help, --version, usage errors
        return exc.code if isinstance(exc.code, int) else (EXIT_OK if exc.code is None else 1)


def _main(argv: list[str] | None) -> int:
    numerics.pin_environment()  # before numpy or torch loads (see talkinghead.numerics)
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        return EXIT_BAD_INPUT
    run = {
        "synthesize": _run_synthesize,
        "stream": _run_stream,
        "serve": _run_serve,
        "annotate": _run_annotate,
    }[args.command]
    previous = _on_sigterm()
    try:
        numerics.numba_cache_fallback()
        with warnings.catch_warnings():
            warnings.showwarning = _show_warning
            return run(args, parser.commands[args.command])
    except _Terminated:
        print("talkinghead: terminated (SIGTERM); no output was written", file=sys.stderr)
        return EXIT_TERMINATED
    except InputError as exc:
        print(f"talkinghead: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"talkinghead: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("talkinghead: interrupted; no output was written", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:  # a bug: one line unless debugging
        if os.environ.get("TALKINGHEAD_DEBUG"):
            raise
        text = str(exc).splitlines()[0] if str(exc) else ""
        print(
            f"talkinghead: internal error: {type(exc).__name__}: {text} "
            "(set TALKINGHEAD_DEBUG=1 for the traceback)",
            file=sys.stderr,
        )
        return EXIT_ERROR
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _show_warning(message, category, filename, lineno, file=None, line=None):
    """Our warnings (an input read despite a defect) as one line; others as Python shows them."""
    from talkinghead.audio import TruncatedAudioWarning

    if issubclass(category, TruncatedAudioWarning):
        print(f"talkinghead: warning: {message}", file=sys.stderr)
    else:
        sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))


class _Terminated(BaseException):
    """Raised by the SIGTERM handler, so that outputs are cleaned up as on Ctrl-C."""


def _raise_terminated(signum, frame):
    raise _Terminated()


def _on_sigterm():
    """Make SIGTERM raise :class:`_Terminated` (main thread only); returns the old handler."""
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, _raise_terminated)


if __name__ == "__main__":
    sys.exit(main())
