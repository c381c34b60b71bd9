"""The optional environment of the detector, ``.venv-annotate``, seen from the main one.

The main environment never imports mediapipe: it runs ``python -m talkinghead.annotate.mesh``
with the optional environment's interpreter (``$TALKINGHEAD_ANNOTATE_PYTHON``, else
``.venv-annotate/bin/python`` at the repository's root), this package's source first on the path.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from talkinghead.errors import InputError

SRC = Path(__file__).resolve().parents[2]
ROOT = SRC.parent
INSTALL = "make annotate-env"
_NOISE = ("W0000", "I0000", "INFO:", "WARNING: All log messages", "E0000")


class DetectorError(InputError):
    """The detector refused an input (no face, several faces, unreadable file...)."""


def python_path() -> Path:
    """The optional environment's interpreter (it may not exist)."""
    given = os.environ.get("TALKINGHEAD_ANNOTATE_PYTHON")
    return Path(given) if given else ROOT / ".venv-annotate" / "bin" / "python"


def require() -> Path:
    """The interpreter, or one :class:`InputError` line naming the command that installs it."""
    path = python_path()
    if not path.is_file():
        raise InputError(
            f"automatic landmarks need the optional environment ({path} not found): run `{INSTALL}`"
        )
    return path


def interpreter_and_environment() -> tuple[Path, dict[str, str]]:
    """The optional environment's interpreter (:func:`require`) and the process environment
    that puts this package's source first on its path."""
    python = require()
    environ = dict(
        os.environ, PYTHONPATH=os.pathsep.join([str(SRC), os.environ.get("PYTHONPATH", "")])
    )
    return python, environ


def run_detector(argv: list[str], threads: int | None = None, quiet: bool = False) -> None:
    """Run the detector's command line in the optional environment.

    ``threads=1`` pins it to one core (for speed per core). Its notes (several faces) go to
    stderr unless ``quiet``; its one-line refusals raise :class:`DetectorError`.
    """
    python, environ = interpreter_and_environment()
    pin = None
    if threads == 1:
        core = min(os.sched_getaffinity(0))

        def pin():
            os.sched_setaffinity(0, {core})

    done = subprocess.run(
        [str(python), "-m", "talkinghead.annotate.mesh", *argv],
        env=environ,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=pin,
        check=False,
    )
    lines = [ln for ln in done.stderr.splitlines() if ln.strip() and not ln.startswith(_NOISE)]
    prefix = "talkinghead annotate: error: "
    errors = [ln[len(prefix) :] for ln in lines if ln.startswith(prefix)]
    if done.returncode == 2 and errors:
        raise DetectorError(errors[-1])
    if done.returncode != 0:
        raise RuntimeError(f"the detector failed (exit {done.returncode}): {(lines or [''])[-1]}")
    if not quiet:
        for line in lines:
            print(line, file=sys.stderr)
