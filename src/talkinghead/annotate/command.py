"""``talkinghead annotate VIDEO|IMAGE... -o OUTDIR``: 68-point landmarks with no manual step.

An image ``NAME.jpg`` gives ``OUTDIR/NAME.pts``; a video ``NAME.avi`` gives
``OUTDIR/NAME/<frame:05d>.pts`` for every ``--every``-th frame (0-based frame numbers), the
layout the ingest reads (``<Landmarks>/<speaker>/<clip>/<frame>.pts``). The detector (a face
mesh mapped to the iBUG points, :mod:`talkinghead.annotate.mapping`) runs in the optional
environment ``.venv-annotate``: ``make annotate-env`` installs it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from talkinghead.errors import InputError

EPILOG = """\
faces:
  A face is found with mediapipe's face mesh (models inside the wheel; nothing is downloaded),
  falling back to its full-range face detector for faces small in a large photo. With several
  faces the largest is used, and the command says so and where it is: --face N picks the N-th
  largest. An image with no face, or a face smaller than --min-iod pixels between the outer
  eye corners, is an error; in a video such frames are skipped and counted.

examples:
  talkinghead annotate photo.jpg -o landmarks/
  talkinghead annotate clip1.avi clip2.mp4 -o Landmarks/SPK --every 10
  talkinghead annotate group.jpg -o out/ --face 2
"""


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``annotate`` on the ``talkinghead`` sub-command parsers; returns its parser."""
    p = subparsers.add_parser(
        "annotate",
        help="place the 68 iBUG landmarks on photos or video frames automatically",
        description=__doc__.split("\n\n", 1)[1].replace("``", "").replace(":mod:", ""),
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("inputs", nargs="+", metavar="VIDEO|IMAGE", help="images or videos")
    p.add_argument("-o", "--output", required=True, metavar="OUTDIR", help="output folder")
    p.add_argument("--face", type=int, default=1, help="use the N-th largest face (default 1)")
    p.add_argument(
        "--every", type=int, default=1, help="annotate every N-th video frame (default 1)"
    )
    p.add_argument(
        "--min-iod",
        type=float,
        default=20.0,
        help="smallest face: pixels between the outer eye corners (default 20)",
    )
    p.add_argument("-q", "--quiet", action="store_true", help="no notes or summary")
    return p


def check_args(args: argparse.Namespace) -> None:
    """Options, inputs and the output folder, before any work (one line on the first problem)."""
    from talkinghead.io import check_writable

    if args.face < 1:
        raise InputError(f"--face {args.face}: expected 1 or more (1 = the largest face)")
    if args.every < 1:
        raise InputError(f"--every {args.every}: expected 1 or more")
    if args.min_iod < 0:
        raise InputError(f"--min-iod {args.min_iod:g}: expected 0 or more pixels")
    for name in args.inputs:
        path = Path(name)
        if not path.is_file():
            raise InputError(f"{path}: no such file")
        try:
            with open(path, "rb") as f:
                f.read(1)
        except OSError as exc:
            raise InputError(f"{path}: cannot read ({exc.strerror})") from None
    out = Path(args.output)
    if out.exists() and not out.is_dir():
        raise InputError(f"{out}: exists and is not a folder")
    check_writable(out / "probe.pts", "output folder")


def run(args: argparse.Namespace) -> int:
    """Check everything, then annotate in the optional environment; returns 0."""
    from talkinghead.annotate import env

    check_args(args)
    env.require()
    argv = [str(Path(p)) for p in args.inputs] + ["-o", str(args.output)]
    argv += ["--face", str(args.face), "--every", str(args.every), "--min-iod", str(args.min_iod)]
    env.run_detector(argv, quiet=args.quiet)
    return 0
