"""The numeric code paths, pinned: the same bytes from every x86-64 machine with AVX2.

The numeric libraries pick their SIMD kernels by the CPU they find, and kernels of different
widths round differently: the same training on an AVX-512 machine and on an AVX2 machine gives
different weights. Each library has a switch that caps or fixes that choice; :data:`PIN` sets
all of them to the AVX2 baseline that every x86-64 CPU of the last decade has:

========================  ==============  =============================================
variable                  value           library, what it fixes
========================  ==============  =============================================
``MKL_CBWR``              ``AVX2,STRICT`` torch's MKL: the AVX2 code branch, results
                                          independent of memory alignment (conditional
                                          numerical reproducibility)
``ONEDNN_MAX_CPU_ISA``    ``AVX2``        torch's oneDNN (LSTM, linear layers): no
                                          AVX-512 / AMX kernels
``ATEN_CPU_CAPABILITY``   ``avx2``        torch's own vectorised kernels
``OPENBLAS_CORETYPE``     ``Haswell``     numpy's and scipy's OpenBLAS: Haswell kernels
                                          (AAM PCA, encoding, features)
``NUMBA_CPU_NAME``        ``haswell``     the compiled warp: code generated for Haswell
                                          (AVX2 + FMA), not for the host
========================  ==============  =============================================

Measured on an AVX2 machine (AMD EPYC, torch 2.13.0+cpu): every pinned value gives the same
bytes as that machine's own choice, so a pinned run there equals an unpinned one; each
variable set to another CPU's value (``ATEN_CPU_CAPABILITY=default``, ``MKL_CBWR=COMPATIBLE``,
``ONEDNN_MAX_CPU_ISA=SSE41``, ``OPENBLAS_CORETYPE=Nehalem``, ``NUMBA_CPU_NAME=generic``)
changes the result; ``MKL_ENABLE_INSTRUCTIONS`` does not get past ``MKL_CBWR``
(``tests/test_numerics.py`` checks all of this).

The variables must be in the environment before the libraries load (numpy reads
``OPENBLAS_CORETYPE`` when it is imported), so the pin is set by the entry points, never by
importing this package: the workflow sets it in the Snakemake process (``common.smk``), whose
jobs inherit it; the ``talkinghead`` command sets it before it imports numpy.

One switch turns it off, for speed on machines with wider kernels: ``TALKINGHEAD_NUMERIC_PIN=off``
in the environment (anything else, or nothing, means on). A CPU without AVX2 and FMA cannot
take the pin; it then stays off, and :func:`record` says so.

:func:`record` is what a run writes beside its results (training checkpoints, the reference
file), so that a comparison of two runs can tell whether a difference can come from the CPU.
"""

from __future__ import annotations

import os
import platform
import sys
import tempfile
from collections.abc import Mapping, MutableMapping
from pathlib import Path

from talkinghead.errors import InputError
from talkinghead.io import check_writable

#: The pinned variables and their values (see the module docstring).
PIN: dict[str, str] = {
    "MKL_CBWR": "AVX2,STRICT",
    "ONEDNN_MAX_CPU_ISA": "AVX2",
    "ATEN_CPU_CAPABILITY": "avx2",
    "OPENBLAS_CORETYPE": "Haswell",
    "NUMBA_CPU_NAME": "haswell",
}
#: The environment variable that turns the pin off (value ``off``).
SWITCH = "TALKINGHEAD_NUMERIC_PIN"
#: The baseline's name, as records give it.
BASELINE = "avx2"
#: CPU flags (``/proc/cpuinfo``) the baseline needs.
REQUIRED_FLAGS = ("avx2", "fma")


def cpu_flags(cpuinfo: str | os.PathLike = "/proc/cpuinfo") -> frozenset[str] | None:
    """The CPU's feature flags, or None where they cannot be read (not Linux, not x86)."""
    try:
        text = Path(cpuinfo).read_text(errors="replace")
    except OSError:
        return None
    for line in text.splitlines():
        if line.startswith("flags"):
            return frozenset(line.partition(":")[2].split())
    return None


def pin_wanted(environ: Mapping[str, str] = os.environ) -> bool:
    """Whether the switch asks for the pin (anything but ``off``)."""
    return environ.get(SWITCH, "").strip().lower() != "off"


def pin_possible(flags: frozenset[str] | None = None) -> bool:
    """Whether this machine can run the pinned paths: x86-64 with AVX2 and FMA."""
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return False
    flags = cpu_flags() if flags is None else flags
    return flags is not None and all(f in flags for f in REQUIRED_FLAGS)


def pin_environment(environ: MutableMapping[str, str] = os.environ) -> dict[str, str]:
    """Set :data:`PIN` in ``environ`` unless the switch is off or the CPU cannot take it.

    Overrides what the variables held (a user's own ``MKL_CBWR`` included; turn the pin off to
    keep them). Returns the variables set (empty when none). Call before numpy or torch is
    imported in this process, or set it in the environment of the processes that will.
    """
    if not pin_wanted(environ) or not pin_possible():
        return {}
    environ.update(PIN)
    return dict(PIN)


def record(environ: Mapping[str, str] = os.environ) -> dict[str, object]:
    """What the numeric paths of this process are: ``pin`` (``"avx2"`` when every pinned
    variable holds its value, else ``"off"``), the variables' values (None when unset), the
    torch and numpy versions and the machine's architecture. The same on every machine that
    runs the pin with the same packages."""
    values = {name: environ.get(name) for name in PIN}
    pinned = all(values[name] == value for name, value in PIN.items())
    out: dict[str, object] = {
        "pin": BASELINE if pinned else "off",
        "environment": values,
        "machine": platform.machine(),
    }
    for module in ("torch", "numpy"):
        if module in sys.modules:
            out[module] = str(getattr(sys.modules[module], "__version__", "unknown"))
    return out


def compare_records(reference: Mapping | None, ours: Mapping | None) -> dict[str, object]:
    """Whether a difference between two runs' training outputs can come from the CPU.

    ``reference``/``ours``: :func:`record` dicts (None: not recorded). Returns ``cpu_excluded``
    (True when both ran the same pin with the same torch and numpy on the same architecture: a
    difference then comes from the code, the data or the packages, not from the CPU's SIMD
    dispatch) and ``why`` (a sentence)."""
    if not reference or not ours:
        which = "the reference" if not reference else "this run"
        why = f"{which} recorded no numeric paths: a difference may come from the CPU"
        return {"cpu_excluded": False, "why": why}
    if reference.get("pin") != BASELINE or ours.get("pin") != BASELINE:
        runs = (("the reference", reference), ("this run", ours))
        off = [name for name, run in runs if run.get("pin") != BASELINE]
        why = (
            f"the numeric paths were not pinned in {' and '.join(off)} "
            f"({SWITCH}=off or a CPU without AVX2/FMA): a difference may come from the CPU"
        )
        return {"cpu_excluded": False, "why": why}
    moved = [k for k in ("torch", "numpy", "machine") if reference.get(k) != ours.get(k)]
    if moved:
        detail = ", ".join(f"{k} {reference.get(k)} -> {ours.get(k)}" for k in moved)
        why = f"both pinned to {BASELINE}, but {detail}: a difference may come from that"
        return {"cpu_excluded": False, "why": why}
    why = (
        f"both pinned to {BASELINE} with torch {ours.get('torch')} and numpy {ours.get('numpy')} "
        f"on {ours.get('machine')}: a difference cannot come from the CPU's SIMD dispatch"
    )
    return {"cpu_excluded": True, "why": why}


def writable_dir(folder: Path) -> bool:
    """Whether a file can be created in ``folder`` (or in the nearest existing folder above it,
    which would hold it). A folder that cannot even be looked at counts as not writable."""
    try:
        check_writable(Path(folder) / ".talkinghead-probe")
    except (InputError, OSError):  # PermissionError from exists() under an unreadable parent
        return False
    return True


def numba_cache_fallback(environ: MutableMapping[str, str] = os.environ) -> None:
    """numba caches the compiled drawing kernel next to the package, else in the user's cache
    folder; when neither can be written (a read-only install and home folder) it would stop
    with "cannot cache function". Then cache in a temporary folder instead
    (``NUMBA_CACHE_DIR``). Must run before numba is imported."""
    if environ.get("NUMBA_CACHE_DIR") or "numba" in sys.modules:
        return
    here = Path(__file__).resolve().parent / "__pycache__"
    xdg = environ.get("XDG_CACHE_HOME")
    try:
        user = Path(xdg) if xdg else Path.home() / ".cache"
    except (KeyError, RuntimeError):  # no home folder at all
        user = None
    if writable_dir(here) or (user is not None and writable_dir(user / "numba")):
        return
    uid = os.getuid() if hasattr(os, "getuid") else 0
    environ["NUMBA_CACHE_DIR"] = str(Path(tempfile.gettempdir()) / f"talkinghead-numba-{uid}")
