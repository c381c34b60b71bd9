"""benchmarks/bench_annotate.py's refinement experiment: the fixed development / held-out split
and the per-point offset diagnostic (numpy only; the detector is not run)."""

from __future__ import annotations

import importlib.util

import numpy as np

from talkinghead.annotate import mapping

from .conftest import REPO

_spec = importlib.util.spec_from_file_location(
    "bench_annotate", REPO / "benchmarks" / "bench_annotate.py"
)
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)


def test_development_clips_are_other_clips_spread_over_every_emotion(tmp_path):
    folder = tmp_path / "GroundTruth" / "SYN"
    folder.mkdir(parents=True)
    clips = [f"{e}{i}" for e in ("a", "d", "h", "n") for i in range(1, 11)]
    for clip in clips:
        (folder / f"{clip}.npz").write_bytes(b"")
    held, dev = bench.spread_clips(tmp_path, 6)
    assert len(held) == len(dev) == 6
    assert not set(held) & set(dev)
    assert {c[0] for c in held} == {c[0] for c in dev} == {"a", "d", "h", "n"}
    # fixed before any measurement: the same split on a rerun
    assert bench.spread_clips(tmp_path, 6) == (held, dev)
    # fewer clips than asked: all of them held out, none left for development
    held_all, dev_none = bench.spread_clips(tmp_path, 100)
    assert sorted(held_all) == sorted(clips) and dev_none == []


def test_offset_learned_on_one_set_is_removed_from_another():
    rng = np.random.default_rng(0)
    base = rng.uniform(0, 100, (68, 2))

    def faces(n):
        truths = np.stack([base * s + rng.normal(0, 1, 2) for s in rng.uniform(0.8, 1.2, n)])
        iod = np.linalg.norm(truths[:, 36] - truths[:, 45], axis=-1)[:, None, None]
        noise = rng.normal(0, 0.001, truths.shape) * iod
        return truths, truths + offset * iod + noise

    offset = rng.normal(0, 0.03, (68, 2))  # a fixed error of each point, in IODs
    dev_truths, dev_points = faces(200)
    truths, points = faces(50)
    bias = bench.mean_bias(dev_points, dev_truths)
    np.testing.assert_allclose(bias, offset, atol=3e-4)
    before = np.median(mapping.normalised_errors(points, truths))
    after = np.median(mapping.normalised_errors(bench.less_bias(points, truths, bias), truths))
    assert before > 0.02 and after < 0.003
