"""The numeric-path pin (talkinghead.numerics): one machine emulating others.

Each child process applies the pin the way the entry points do (before numpy or torch loads),
then trains the tiny config's networks of both inputs for a few epochs on fixed random data,
multiplies and decomposes a matrix with numpy's OpenBLAS and draws a warp with the compiled
kernel; it prints a hash of each. The libraries' own dispatch overrides stand in for other
CPUs. With the pin on, every override must leave every hash as it is; with it off, each
override that this CPU can run must move its library's hash (else the override proves nothing).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from talkinghead import numerics

from .conftest import default_config_with

CHILD = r"""
import json, os, sys
from talkinghead import numerics
numerics.pin_environment()
import hashlib
import numpy as np
import torch
from talkinghead.models import build_model
from talkinghead.training import TrainConfig, train
from talkinghead.warp import warp_triangles

widths = json.loads(sys.argv[1])
rng = np.random.default_rng(0)
out = {}
for inp, n_in in (("acoustic", 40), ("phonetic", 148)):
    xs = [rng.standard_normal((int(rng.integers(60, 120)), n_in)).astype(np.float32)
          for _ in range(10)]
    ys = [rng.standard_normal((len(x), 16)).astype(np.float32) for x in xs]
    model = build_model("BBF", n_in, widths[inp], 16, seed=0)
    train(model, xs[:7], ys[:7], xs[7:], ys[7:],
          TrainConfig(lr=0.001, max_epochs=2, patience=5, batch_size=4, seed=0, threads=1))
    digest = hashlib.sha256()
    for tensor in model.state_dict().values():
        digest.update(tensor.numpy().tobytes())
    out[inp] = digest.hexdigest()[:16]
a, b = rng.standard_normal((300, 200)), rng.standard_normal((200, 250))
blas = (a @ b).tobytes() + np.linalg.svd(a @ b)[1].tobytes()
out["openblas"] = hashlib.sha256(blas).hexdigest()[:16]
image = rng.uniform(0, 255, (64, 80, 3)).astype(np.float32)
src = np.array([[2.0, 3.0], [77.0, 4.0], [5.0, 60.0], [76.0, 61.0]])
canvas = np.zeros((64, 80, 3), np.uint8)
dst = src + rng.normal(0, 2.5, src.shape)
warp_triangles(image, src, dst, np.array([[0, 1, 2], [1, 2, 3]]), canvas)
out["numba"] = hashlib.sha256(canvas.tobytes()).hexdigest()[:16]
out["record"] = numerics.record()
print(json.dumps(out))
"""

#: Dispatch overrides standing in for other CPUs: variable -> (value, library it moves).
OVERRIDES = {
    "ATEN_CPU_CAPABILITY": ("default", ("acoustic", "phonetic")),
    "MKL_CBWR": ("COMPATIBLE", ("acoustic", "phonetic")),
    "ONEDNN_MAX_CPU_ISA": ("SSE41", ("acoustic", "phonetic")),
    "OPENBLAS_CORETYPE": ("Nehalem", ("openblas",)),
    "NUMBA_CPU_NAME": ("generic", ("numba",)),
}
#: Overrides not in the pin that must not get past it either (no effect asserted unpinned).
UNPINNED_KNOBS = {"MKL_ENABLE_INSTRUCTIONS": "SSE4_2"}
HASHES = ("acoustic", "phonetic", "openblas", "numba")

pytestmark = pytest.mark.skipif(
    not numerics.pin_possible(), reason="the pin needs an x86-64 CPU with AVX2 and FMA"
)


@pytest.fixture(scope="module")
def widths() -> dict:
    train = default_config_with("tiny.yaml")["train"]["widths"]
    return {inp: int(train[inp]["BBF"]) for inp in ("acoustic", "phonetic")}


def run_child(cache: Path, widths: dict, pin: bool, **overrides: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in numerics.PIN}
    env.update(overrides, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    env[numerics.SWITCH] = "on" if pin else "off"
    env["NUMBA_CACHE_DIR"] = str(cache)  # (numba keys its cache by the target CPU)
    done = subprocess.run(
        [sys.executable, "-c", CHILD, json.dumps(widths)],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def cache(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("numba")


@pytest.fixture(scope="module")
def baseline(cache, widths) -> dict:
    return run_child(cache, widths, pin=True)


def test_the_pin_holds_against_every_override(cache, widths, baseline):
    """Every library's dispatch override at once, even one asking for AVX-512 kernels this CPU
    may not have: with the pin on, the same weights, BLAS result and warp."""
    overrides = {name: value for name, (value, _) in OVERRIDES.items()} | UNPINNED_KNOBS
    overrides["ATEN_CPU_CAPABILITY"] = "avx512"
    emulated = run_child(cache, widths, pin=True, **overrides)
    assert {k: emulated[k] for k in HASHES} == {k: baseline[k] for k in HASHES}
    assert emulated["record"]["pin"] == numerics.BASELINE == baseline["record"]["pin"]


@pytest.mark.parametrize("name", list(OVERRIDES))
def test_without_the_pin_each_override_moves_its_library(cache, widths, baseline, name):
    value, moved = OVERRIDES[name]
    free = run_child(cache, widths, pin=False, **{name: value})
    assert free["record"]["pin"] == "off"
    for key in moved:
        assert free[key] != baseline[key], f"{name}={value} did not change {key}"


def test_unpinned_equals_pinned_on_an_avx2_only_cpu(cache, widths, baseline):
    """On a CPU whose widest kernels are AVX2 the pin changes nothing: its bytes are the
    machine's own (why the reference run stayed the same)."""
    flags = numerics.cpu_flags() or frozenset()
    if any(f.startswith("avx512") or f.startswith("amx") for f in flags):
        pytest.skip("this CPU has wider kernels than the pin's baseline")
    free = run_child(cache, widths, pin=False)
    assert {k: free[k] for k in HASHES} == {k: baseline[k] for k in HASHES}


def test_pin_environment_and_switch():
    env = {"MKL_CBWR": "COMPATIBLE"}
    assert numerics.pin_environment(env) == numerics.PIN
    assert env["MKL_CBWR"] == "AVX2,STRICT"
    assert numerics.record(env)["pin"] == "avx2"
    off = {numerics.SWITCH: "OFF", "MKL_CBWR": "COMPATIBLE"}
    assert numerics.pin_environment(off) == {}
    assert off["MKL_CBWR"] == "COMPATIBLE"
    assert numerics.record(off)["pin"] == "off"


def test_pin_refused_without_avx2_and_fma():
    assert not numerics.pin_possible(frozenset({"sse4_2", "avx"}))
    assert not numerics.pin_possible(frozenset({"avx2"}))  # no FMA
    assert numerics.pin_possible(frozenset({"avx2", "fma"})) == (numerics.cpu_flags() is not None)


def test_compare_records_says_whether_the_cpu_can_matter():
    pinned = {"pin": "avx2", "torch": "2.13.0+cpu", "numpy": "1.26.4", "machine": "x86_64"}
    assert numerics.compare_records(pinned, dict(pinned))["cpu_excluded"]
    for other, fragment in (
        (None, "recorded no numeric paths"),
        (pinned | {"pin": "off"}, "not pinned in this run"),
        (pinned | {"torch": "2.9.1+cpu"}, "torch 2.13.0+cpu -> 2.9.1+cpu"),
        (pinned | {"machine": "aarch64"}, "machine x86_64 -> aarch64"),
    ):
        result = numerics.compare_records(pinned, other)
        assert not result["cpu_excluded"] and fragment in result["why"], result
