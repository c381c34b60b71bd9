"""Training time of the default target list, projected from timed epochs (one thread each).

Times ``--epochs`` epochs of every network the default config trains (the paper's six, the
phones-only baseline, the causal network) and of the learning-rate probe's BBF, on data of the
corpus's size (``bench_training.make_clips``), and projects the job-seconds of training: per
network, between ``patience + 1`` epochs (the fewest early stopping allows) and ``max_epochs``
(the cap), plus the untrained network's evaluation; times the number of seeds; plus the probes
(``lr_candidates`` x ``lr_probe_epochs`` per feature set). Wall time on 2 cores is half the
job-seconds at best (two single-thread jobs at a time).

    .venv/bin/python benchmarks/project_training.py [--epochs 2] [--config config/config.yaml]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
import yaml
from bench_training import make_clips

from talkinghead.models import build_model
from talkinghead.networks import INPUTS
from talkinghead.training import TrainConfig, patience_of, train

REPO = Path(__file__).resolve().parents[1]
#: Input dims on the default corpus: 40 acoustic; phonetic 3*41+3+7; phones without the 7.
INPUT_DIMS = {"acoustic": 40, "phonetic": 133, "phones": 126}


def networks(train_cfg: dict) -> list[tuple[str, str, int, int]]:
    """(input, layout, width, input delay) of every network trained once per seed."""
    nets = [
        (inp, arch, train_cfg["widths"][inp][arch], 0)
        for inp in train_cfg["inputs"]
        for arch in train_cfg["archs"]
    ]
    if "phonetic" in train_cfg["inputs"]:
        nets += [
            ("phones", a, train_cfg["widths"]["phonetic"][a], 0) for a in train_cfg["phones_only"]
        ]
    causal = train_cfg["causal"]
    if causal["enabled"]:
        nets.append(("acoustic", causal["arch"], causal["width"], causal["input_delay"]))
    return nets


def cpu_per_epoch(inp: str, arch: str, width: int, delay: int, epochs: int) -> float:
    (tx, ty), (vx, vy) = make_clips(108, INPUT_DIMS[inp], 0), make_clips(6, INPUT_DIMS[inp], 1)
    model = build_model(arch, INPUT_DIMS[inp], width, ty[0].shape[1], seed=0, input_delay=delay)
    marks: list[float] = []
    config = TrainConfig(lr=1e-3, max_epochs=epochs, patience=epochs + 1)
    train(model, tx, ty, vx, vy, config, log=lambda _: marks.append(time.process_time()))
    return float(np.median(np.diff(marks))) if len(marks) > 1 else float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--epochs", type=int, default=3, help="epochs timed per network (>= 2)")
    parser.add_argument("--config", default=str(REPO / "config" / "config.yaml"))
    args = parser.parse_args()
    cfg = yaml.safe_load(Path(args.config).read_text())["train"]
    seeds, high_epochs = len(cfg["seeds"]), cfg["max_epochs"]
    print(f"load average before: {os.getloadavg()[0]:.2f}; {seeds} seeds; epochs per network "
          f"from patience + 1 to {high_epochs}; CPU-seconds, one thread")  # fmt: skip
    low = high = 0.0
    for inp, arch, width, delay in networks(cfg):
        t = cpu_per_epoch(inp, arch, width, delay, args.epochs)
        # the fewest epochs early stopping allows: the patience of the input's feature set
        low_epochs = patience_of(cfg, INPUTS[inp].hyper_features) + 1
        # + the untrained network's evaluation (about a third of an epoch)
        low += seeds * t * (low_epochs + 0.33)
        high += seeds * t * (high_epochs + 0.33)
        print(f"{inp:9s} {arch:4s} {width:4d}: {t:5.2f} CPU-s per epoch")
    probes = 0.0
    if cfg["select_lr"]:
        for inp in cfg["inputs"]:
            n_rates = len({*cfg["lr_candidates"], cfg["learning_rate"][inp]})
            t = cpu_per_epoch(inp, "BBF", cfg["widths"][inp]["BBF"], 0, args.epochs)
            probes += t * n_rates * (cfg["lr_probe_epochs"] + 0.33)
    print(f"networks: {low:,.0f} .. {high:,.0f} job-s; probes (one seed): {probes:,.0f} job-s")
    print(f"training on 2 cores, at best: {(low + probes) / 2 / 60:.1f} .. "
          f"{(high + probes) / 2 / 60:.1f} min")  # fmt: skip
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
