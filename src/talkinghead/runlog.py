"""Logging for the workflow's scripts: every rule's messages go to its ``log:`` file.

``with rule_log(snakemake) as log:`` sends Python logging (and warnings) to the
rule's log file and to stderr; an :class:`InputError` raised inside is written as
one clear line (no traceback) and the script exits non-zero, so Snakemake reports
the rule as failed and removes its incomplete outputs.
"""

from __future__ import annotations

import contextlib
import logging
import sys
import warnings
from collections.abc import Iterator

from talkinghead.errors import InputError


@contextlib.contextmanager
def rule_log(smk, name: str | None = None) -> Iterator[logging.Logger]:
    """Set up logging to ``smk.log[0]`` for the duration of a rule's script."""
    logger = logging.getLogger(name or f"talkinghead.{smk.rule}")
    logger.setLevel(logging.INFO)
    handlers: list[logging.Handler] = [logging.StreamHandler(sys.stderr)]
    if len(smk.log):
        handlers.append(logging.FileHandler(smk.log[0], mode="w"))
    fmt = logging.Formatter("%(asctime)s %(levelname)s %(message)s", "%H:%M:%S")
    root = logging.getLogger()
    for h in handlers:
        h.setFormatter(fmt)
        root.addHandler(h)
    root.setLevel(logging.INFO)
    logging.captureWarnings(True)
    warnings.filterwarnings("ignore", message="pkg_resources is deprecated")
    try:
        yield logger
    except InputError as exc:
        logger.error("%s", exc)
        for h in handlers:
            h.flush()
        sys.exit(1)
    except Exception:
        logger.exception("unexpected error (a bug: please report it with this log)")
        raise
    finally:
        for h in handlers:
            root.removeHandler(h)
            h.close()
