"""Seconds per training epoch of the six networks of paper 4.2 on corpus-sized data.

Data: 108 synthetic clips (the paper's training split size) whose lengths are
drawn around 231 frames (SAVEE clips at 60 fps), 40-dim (acoustic) or 148-dim
(phoneme) inputs, 16-dim codes; 6 validation clips. An epoch is what
``talkinghead.training.train`` does per epoch: one pass of RMSprop updates over
the training clips plus the validation loss. As a reference, the same BBF is
also timed the textbook way (``nn.LSTM(bidirectional=True)`` on
``pack_padded_sequence`` batches, random batches, ``nn.Dropout``).

    .venv/bin/python benchmarks/bench_training.py [--epochs 3] [--threads 1]

The numeric paths are pinned as in the workflow (``talkinghead.numerics``;
``TALKINGHEAD_NUMERIC_PIN=off`` in the environment: not). ``--pin-cost N`` measures what the
pin costs: N rounds of acoustic and phoneme BBF in fresh processes, pinned and unpinned in
alternating order, and the ratio of their median CPU seconds per epoch.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import time

from talkinghead import numerics

numerics.pin_environment()  # before numpy and torch load (TALKINGHEAD_NUMERIC_PIN=off: not)

import numpy as np  # noqa: E402
import torch  # noqa: E402
from torch import nn  # noqa: E402
from torch.nn.utils.rnn import pack_padded_sequence  # noqa: E402

from talkinghead.models import PAPER_WIDTHS, build_model, count_parameters  # noqa: E402
from talkinghead.training import TrainConfig, collate, random_batches, train  # noqa: E402

INPUT_DIMS = {"acoustic": 40, "phoneme": 148}


def make_clips(n_clips: int, n_in: int, seed: int) -> tuple[list, list]:
    rng = np.random.default_rng(seed)
    lengths = np.clip(rng.normal(231, 40, size=n_clips).round().astype(int), 120, 400)
    xs = [rng.normal(size=(n, n_in)).astype(np.float32) for n in lengths]
    ys = [rng.normal(size=(n, 16)).astype(np.float32) for n in lengths]
    return xs, ys


class PackedBBF(nn.Module):
    """The textbook BBF: packed sequences through bidirectional nn.LSTM layers."""

    def __init__(self, n_in: int, width: int):
        super().__init__()
        self.b1 = nn.LSTM(n_in, width // 2, bidirectional=True, batch_first=True)
        self.b2 = nn.LSTM(width, width // 2, bidirectional=True, batch_first=True)
        self.out = nn.Linear(width, 16)
        self.drop = nn.Dropout(0.5)

    def forward(self, packed):
        h, _ = self.b1(packed)
        h = h._replace(data=self.drop(h.data))
        h, _ = self.b2(h)
        return self.out(self.drop(h.data))


def time_packed_reference(xs, ys, n_in, width, epochs, batch_size, seed) -> tuple[list, list]:
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    model = PackedBBF(n_in, width)
    opt = torch.optim.RMSprop(model.parameters(), lr=1e-3, alpha=0.99, eps=1e-8)
    times, cpu = [], []
    for _ in range(epochs):
        t0, c0 = time.perf_counter(), time.process_time()
        for idx in random_batches(len(xs), batch_size, rng):
            x, lengths = collate([xs[i] for i in idx])
            y, _ = collate([ys[i] for i in idx])
            px = pack_padded_sequence(x, lengths, batch_first=True, enforce_sorted=False)
            py = pack_padded_sequence(y, lengths, batch_first=True, enforce_sorted=False)
            opt.zero_grad()
            loss = ((model(px) - py.data) ** 2).mean()
            loss.backward()
            opt.step()
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return times, cpu


def mark_cpu(marks: list[float]) -> None:
    marks.append(time.process_time())


def pin_cost(rounds: int, epochs: int, threads: int) -> None:
    """Per-epoch CPU seconds of acoustic and phoneme BBF, pinned against unpinned, each run in
    a fresh process (the pin must be set before torch loads), in alternating order."""
    cpu: dict[tuple[str, str], list[float]] = {}
    for r in range(rounds):
        for setting in ("on", "off") if r % 2 == 0 else ("off", "on"):
            env = os.environ | {numerics.SWITCH: setting}
            for name in numerics.PIN:
                env.pop(name, None)
            done = subprocess.run(
                [sys.executable, __file__, "--networks", "acoustic:BBF,phoneme:BBF"]
                + ["--no-reference", "--epochs", str(epochs), "--threads", str(threads)],
                env=env,
                capture_output=True,
                text=True,
                check=True,
            )
            for line in done.stdout.splitlines():
                fields = line.split()
                if fields and fields[0] in INPUT_DIMS and fields[1] == "BBF":
                    cpu.setdefault((fields[0], setting), []).append(float(fields[-1]))
    print(
        f"pin cost: {rounds} rounds x {epochs} epochs, median CPU s per epoch; load "
        f"{os.getloadavg()[0]:.2f}"
    )
    for kind in INPUT_DIMS:
        on, off = np.median(cpu[(kind, "on")]), np.median(cpu[(kind, "off")])
        print(f"  {kind:9s} BBF  pinned {on:.3f}  unpinned {off:.3f}  ratio {on / off:.3f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--epochs", type=int, default=3, help="epochs timed per network")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--batch-size", type=int, default=12)
    parser.add_argument("--batching", default="bucket", choices=["bucket", "random"])
    parser.add_argument("--device", default="cpu", choices=["cpu", "cuda", "auto"])
    parser.add_argument("--no-reference", action="store_true", help="skip the packed baseline")
    parser.add_argument(
        "--networks", default="", help="comma-separated kind:arch to time, e.g. acoustic:BBF"
    )
    parser.add_argument(
        "--pin-cost", type=int, default=0, metavar="N", help="pinned vs unpinned, N rounds"
    )
    args = parser.parse_args()
    if args.pin_cost:
        pin_cost(args.pin_cost, args.epochs, args.threads)
        return

    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"torch {torch.__version__}, threads {args.threads}, device {args.device}"
    )
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    print(f"numeric paths: {numerics.record()['pin']} ({numerics.SWITCH})")
    print(
        f"data: 108 training clips ~231 frames, 6 validation clips, batch {args.batch_size}, "
        f"batching {args.batching}; {args.epochs} epochs each; seconds per epoch"
    )
    print("wall: elapsed seconds; cpu: this process's CPU seconds (less hurt by other load)")
    print(
        f"{'input':9s} {'arch':4s} {'width':>5s} {'params':>9s} "
        f"{'wall min':>8s} {'wall med':>8s} {'cpu min':>8s} {'cpu med':>8s}"
    )
    data = {}
    for kind, n_in in INPUT_DIMS.items():
        data[kind] = (make_clips(108, n_in, seed=0), make_clips(6, n_in, seed=1))
    config = TrainConfig(
        lr=1e-3,
        max_epochs=args.epochs,
        patience=args.epochs + 1,
        batch_size=args.batch_size,
        batching=args.batching,
        threads=args.threads,
        device=args.device,
    )
    wanted = {tuple(item.split(":")) for item in args.networks.split(",") if item}
    for (kind, arch), width in sorted(PAPER_WIDTHS.items()):
        if wanted and (kind, arch) not in wanted:
            continue
        (tx, ty), (vx, vy) = data[kind]
        model = build_model(arch, INPUT_DIMS[kind], width, ty[0].shape[1], seed=0)
        cpu_marks: list[float] = []  # this process's CPU clock at the end of each epoch
        result = train(model, tx, ty, vx, vy, config, log=lambda _, m=cpu_marks: mark_cpu(m))
        wall = [row["seconds"] for row in result.history[1:]]
        cpu = np.diff(cpu_marks) if len(cpu_marks) > 1 else [float("nan")]
        print(
            f"{kind:9s} {arch:4s} {width:5d} {count_parameters(model):9d} "
            f"{min(wall):8.2f} {np.median(wall):8.2f} {min(cpu):8.2f} {np.median(cpu):8.2f}"
        )
    if not args.no_reference and args.device == "cpu":
        saved = torch.get_num_threads()
        torch.set_num_threads(args.threads)
        for kind in INPUT_DIMS:
            if wanted and (kind, "BBF") not in wanted:
                continue
            (tx, ty), _ = data[kind]
            width = PAPER_WIDTHS[(kind, "BBF")]
            times, cpu = time_packed_reference(
                tx, ty, INPUT_DIMS[kind], width, args.epochs, args.batch_size, seed=0
            )
            print(
                f"reference: packed nn.LSTM BBF {kind} {width}: wall min {min(times):.2f} s, "
                f"cpu min {min(cpu):.2f} s per epoch (training pass only)"
            )
        torch.set_num_threads(saved)
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
