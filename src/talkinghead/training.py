"""Training the sequence regressors (paper 2.2, 4.2): masked MSE, RMSprop, early stopping.

Conventions:

- :func:`train` takes *already standardised* arrays: a list of (frames, n_in)
  inputs and a list of (frames, n_out) codes, one entry a clip (a whole clip is
  one sequence). Use :func:`fit_stats` on the training split and
  :meth:`NormStats.apply`; map predictions back with :meth:`NormStats.invert`.
- The loss is the mean squared error over the real (unpadded) frames and all
  code dimensions; a minibatch's loss is the mean over its frames, an epoch's
  the mean over all its frames.
- RMSprop with the paper's alpha = 0.99 (their gamma), eps = 1e-8; the paper's
  learning rates are 0.1 (acoustic input) and 0.001 (phoneme input).
  :func:`select_learning_rate` trains one network per candidate rate and keeps
  the one with the lowest validation loss.
- Early stopping: after each epoch the validation loss is computed (eval mode,
  no dropout); training stops after ``patience`` epochs without improvement or
  at ``max_epochs``; the best weights are put back into the model.
- History row 0 is the untrained network (both losses in eval mode); rows
  1.. are epochs (train loss averaged over the epoch's minibatches, with
  dropout; val loss in eval mode).
- Reproducible: :func:`train` seeds python's and torch's global generators
  (dropout) and a numpy Generator (batch order) from ``seed``, sets the thread
  count and ``torch.use_deterministic_algorithms(True)`` (an op without a
  deterministic version raises) for its duration, and restores them afterwards.
  On one machine with the same thread count a run is bit-identical. Another CPU picks other
  SIMD kernels in MKL/oneDNN and rounds differently unless the numeric paths are pinned
  (:mod:`talkinghead.numerics`, on by default in the workflow and the command line); another
  thread count may round differently too.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import os
import random
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch

from talkinghead import numerics
from talkinghead.errors import InputError
from talkinghead.io import atomic_output, check_header, file_header, plain_value
from talkinghead.models import SequenceRegressor, build_model

CHECKPOINT_FORMAT = "talkinghead-sequence-regressor"
CHECKPOINT_VERSION = 1

#: Default candidates for choosing the learning rate on the validation split.
DEFAULT_LR_CANDIDATES = (0.1, 0.01, 0.001, 0.0001)


# --------------------------------------------------------------------------- normalisation


@dataclass
class NormStats:
    """Per-dimension mean and standard deviation, (dims,) each."""

    mean: np.ndarray
    std: np.ndarray

    def apply(self, x: np.ndarray) -> np.ndarray:
        """(frames, dims) -> standardised (frames, dims) float32."""
        return ((np.asarray(x, dtype=np.float64) - self.mean) / self.std).astype(np.float32)

    def invert(self, z: np.ndarray) -> np.ndarray:
        """Standardised (frames, dims) -> original units, float64."""
        return np.asarray(z, dtype=np.float64) * self.std + self.mean

    def to_dict(self) -> dict:
        return {"mean": [float(v) for v in self.mean], "std": [float(v) for v in self.std]}

    @classmethod
    def from_dict(cls, d: dict) -> NormStats:
        try:
            mean = np.asarray(d["mean"], dtype=np.float64)
            std = np.asarray(d["std"], dtype=np.float64)
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(
                f"normalisation statistics {d!r}: need lists 'mean' and 'std'"
            ) from exc
        if mean.shape != std.shape or mean.ndim != 1 or not np.all(std > 0):
            raise InputError("normalisation statistics: mean/std must be equal-length, std > 0")
        return cls(mean, std)


def fit_stats(sequences: Sequence[np.ndarray], min_std: float = 1e-6) -> NormStats:
    """Mean and std over all frames of all sequences (frames, dims) each.

    A dimension whose std is below ``min_std`` (constant, e.g. an unused
    one-hot entry) gets std 1, so standardising only centres it.
    """
    if len(sequences) == 0:
        raise InputError("fit_stats: no sequences given")
    frames = np.concatenate([np.asarray(s, dtype=np.float64) for s in sequences], axis=0)
    if frames.ndim != 2 or not np.all(np.isfinite(frames)):
        raise InputError(f"fit_stats: expected finite (frames, dims) arrays, got {frames.shape}")
    mean = frames.mean(axis=0)
    std = frames.std(axis=0)
    std = np.where(std < min_std, 1.0, std)
    return NormStats(mean, std)


# --------------------------------------------------------------------------- configuration


@dataclass
class TrainConfig:
    """Settings of one training run (defaults: see the report; paper 4.2 where it says)."""

    lr: float = 0.001
    max_epochs: int = 100
    patience: int = 10
    min_delta: float = 0.0  # an improvement must lower the val loss by more than this
    batch_size: int = 12
    alpha: float = 0.99  # RMSprop smoothing (the paper's gamma)
    eps: float = 1e-8
    clip_grad_norm: float | None = None  # max global gradient norm; None = no clipping
    batching: str = "bucket"  # "bucket": length-sorted fixed batches, "random": reshuffled
    seed: int = 0
    threads: int = 1
    device: str = "cpu"  # "cpu", "cuda" or "auto" (cuda when available)

    def __post_init__(self):
        if self.batching not in ("bucket", "random"):
            raise InputError(f"batching={self.batching!r}: expected 'bucket' or 'random'")
        if self.device not in ("cpu", "cuda", "auto"):
            raise InputError(f"device={self.device!r}: expected 'cpu', 'cuda' or 'auto'")
        for name in ("max_epochs", "batch_size", "threads"):
            if int(getattr(self, name)) < 1:
                raise InputError(f"{name}={getattr(self, name)!r}: expected a positive integer")
        if self.patience < 1:
            raise InputError(f"patience={self.patience!r}: expected a positive integer")
        if not self.lr > 0:
            raise InputError(f"lr={self.lr!r}: expected a positive learning rate")


def resolve_device(device: str) -> torch.device:
    """ "cpu" | "cuda" | "auto" -> torch.device ("auto": cuda when available)."""
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if device == "cuda" and not torch.cuda.is_available():
        raise InputError("device='cuda' requested but torch sees no CUDA device")
    if device not in ("cpu", "cuda"):
        raise InputError(f"device={device!r}: expected 'cpu', 'cuda' or 'auto'")
    return torch.device(device)


@dataclass
class TrainResult:
    """What :func:`train` returns; the model itself holds the best weights afterwards."""

    history: list[dict]  # rows: epoch, train_loss, val_loss, seconds
    best_epoch: int
    best_val_loss: float
    best_state: dict  # state_dict (CPU tensors) of the best epoch
    diverged: bool = False  # a non-finite loss stopped the run
    stopped_early: bool = False
    config: dict = field(default_factory=dict)


# --------------------------------------------------------------------------- batches


def _check_pairs(xs: Sequence[np.ndarray], ys: Sequence[np.ndarray], where: str) -> None:
    if len(xs) == 0 or len(xs) != len(ys):
        raise InputError(
            f"{where}: need equally many (>0) inputs and targets, got {len(xs)}/{len(ys)}"
        )
    for i, (x, y) in enumerate(zip(xs, ys, strict=True)):
        if x.ndim != 2 or y.ndim != 2 or len(x) != len(y) or len(x) == 0:
            raise InputError(
                f"{where}: clip {i} has input {x.shape} and target {y.shape}; "
                "expected (frames, dims) with the same number (>0) of frames"
            )
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            raise InputError(f"{where}: clip {i} holds NaN or infinite values")


def code_width(codes: Sequence[np.ndarray]) -> int:
    """The width ``D`` shared by the ``(frames, D)`` code arrays ``codes`` (one a clip): the
    output width of a network trained on them. :class:`InputError` if there are none or
    their widths differ."""
    widths = sorted({int(np.shape(c)[1]) if np.ndim(c) == 2 else -1 for c in codes})
    if not widths or widths[0] < 1 or len(widths) > 1:
        found = widths or "no codes"
        raise InputError(f"codes: expected (frames, D) arrays of one width D >= 1, got {found}")
    return widths[0]


def check_code_split(n_shape, n_code: int, where: str) -> int:
    """``n_shape`` as an int if it splits a ``n_code``-wide code into shape components
    ``0..n_shape`` and at least one appearance component after them, else
    :class:`InputError` naming ``where``."""
    if isinstance(n_shape, bool) or not isinstance(n_shape, int | np.integer):
        raise InputError(f"{where}: n_shape is {n_shape!r}, expected a whole number")
    if not 0 < int(n_shape) < int(n_code):
        raise InputError(
            f"{where}: n_shape={n_shape} does not split {n_code}-dim codes into shape and "
            f"appearance components (it must lie in 1..{int(n_code) - 1})"
        )
    return int(n_shape)


def bucket_batches(lengths: Sequence[int], batch_size: int) -> list[np.ndarray]:
    """Indices sorted by length (stable) and cut into batches of ``batch_size``."""
    order = np.argsort(np.asarray(lengths), kind="stable")
    return [order[i : i + batch_size] for i in range(0, len(order), batch_size)]


def random_batches(n: int, batch_size: int, rng: np.random.Generator) -> list[np.ndarray]:
    """A random permutation of range(n) cut into batches of ``batch_size``."""
    order = rng.permutation(n)
    return [order[i : i + batch_size] for i in range(0, n, batch_size)]


def collate(
    sequences: Sequence[np.ndarray], device: torch.device | str = "cpu"
) -> tuple[torch.Tensor, torch.Tensor]:
    """(frames_i, dims) arrays -> zero-padded (batch, max frames, dims), lengths."""
    lengths = torch.tensor([len(s) for s in sequences], dtype=torch.long)
    padded = np.zeros((len(sequences), int(lengths.max()), sequences[0].shape[1]), np.float32)
    for i, s in enumerate(sequences):
        padded[i, : len(s)] = s
    return torch.from_numpy(padded).to(device), lengths.to(device)


def collate_batches(
    xs: Sequence[np.ndarray],
    ys: Sequence[np.ndarray],
    index_batches: Sequence[np.ndarray],
    device: torch.device | str = "cpu",
) -> list[tuple[torch.Tensor, torch.Tensor, torch.Tensor]]:
    """(x padded, lengths, y padded) for each batch of clip indices."""
    batches = []
    for idx in index_batches:
        x, lengths = collate([xs[i] for i in idx], device)
        y, _ = collate([ys[i] for i in idx], device)
        batches.append((x, lengths, y))
    return batches


def masked_sse(pred: torch.Tensor, target: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
    """Sum of squared errors over real frames (pred, target: batch x frames x dims)."""
    mask = torch.arange(pred.shape[1], device=pred.device).unsqueeze(0) < lengths.unsqueeze(1)
    return ((pred - target) ** 2 * mask.unsqueeze(-1).to(pred.dtype)).sum()


def evaluate_loss(
    model: SequenceRegressor,
    batches: Sequence[tuple[torch.Tensor, torch.Tensor, torch.Tensor]],
) -> float:
    """Masked MSE of the model in eval mode over batches from :func:`collate_batches`."""
    was_training = model.training
    model.eval()
    total, count = 0.0, 0
    with torch.no_grad():
        for x, lengths, y in batches:
            total += float(masked_sse(model(x, lengths), y, lengths))
            count += int(lengths.sum()) * y.shape[-1]
    model.train(was_training)
    return total / count


# --------------------------------------------------------------------------- training


class _TorchSettings:
    """Set threads and deterministic algorithms for a block; restore afterwards."""

    def __init__(self, threads: int):
        self.threads = threads

    def __enter__(self):
        self.saved = (torch.get_num_threads(), torch.are_deterministic_algorithms_enabled())
        torch.set_num_threads(self.threads)
        torch.use_deterministic_algorithms(True)
        return self

    def __exit__(self, *exc):
        torch.set_num_threads(self.saved[0])
        torch.use_deterministic_algorithms(self.saved[1])
        return False


def train(
    model: SequenceRegressor,
    train_x: Sequence[np.ndarray],
    train_y: Sequence[np.ndarray],
    val_x: Sequence[np.ndarray],
    val_y: Sequence[np.ndarray],
    config: TrainConfig | None = None,
    log: Callable[[str], None] | None = None,
) -> TrainResult:
    """Train ``model`` in place on standardised clips; keep and restore the best epoch.

    train_x/val_x: lists of (frames, n_in); train_y/val_y: lists of (frames, n_out).
    ``log``, if given, gets one line per epoch.
    """
    config = config or TrainConfig()
    _check_pairs(train_x, train_y, "training data")
    _check_pairs(val_x, val_y, "validation data")
    if train_x[0].shape[1] != model.n_in or train_y[0].shape[1] != model.n_out:
        raise InputError(
            f"training data has {train_x[0].shape[1]} input / {train_y[0].shape[1]} output dims; "
            f"the network expects {model.n_in} / {model.n_out}"
        )
    device = resolve_device(config.device)
    with _TorchSettings(config.threads):
        random.seed(config.seed)
        torch.manual_seed(config.seed)
        rng = np.random.default_rng(config.seed)
        model.to(device)
        optimiser = torch.optim.RMSprop(
            model.parameters(), lr=config.lr, alpha=config.alpha, eps=config.eps
        )
        # Length-sorted batches are padded least; they are built once and reused.
        train_lengths = [len(x) for x in train_x]
        sorted_batches = collate_batches(
            train_x, train_y, bucket_batches(train_lengths, config.batch_size), device
        )
        val_batches = collate_batches(
            val_x, val_y, bucket_batches([len(x) for x in val_x], config.batch_size), device
        )

        def snapshot() -> dict:
            return {k: v.detach().cpu().clone() for k, v in model.state_dict().items()}

        t0 = time.perf_counter()
        best_epoch, best_val, best_state = 0, evaluate_loss(model, val_batches), snapshot()
        history = [
            {
                "epoch": 0,
                "train_loss": evaluate_loss(model, sorted_batches),
                "val_loss": best_val,
                "seconds": time.perf_counter() - t0,
            }
        ]
        diverged = stopped_early = False
        for epoch in range(1, config.max_epochs + 1):
            t0 = time.perf_counter()
            if config.batching == "bucket":
                batches = [sorted_batches[j] for j in rng.permutation(len(sorted_batches))]
            else:
                index_batches = random_batches(len(train_x), config.batch_size, rng)
                batches = collate_batches(train_x, train_y, index_batches, device)
            model.train()
            total, count = 0.0, 0
            for x, lengths, y in batches:
                optimiser.zero_grad(set_to_none=True)
                sse = masked_sse(model(x, lengths), y, lengths)
                n_values = int(lengths.sum()) * y.shape[-1]
                (sse / n_values).backward()
                if config.clip_grad_norm is not None:
                    torch.nn.utils.clip_grad_norm_(model.parameters(), config.clip_grad_norm)
                optimiser.step()
                total += float(sse.detach())
                count += n_values
            train_loss = total / count
            val_loss = evaluate_loss(model, val_batches)
            seconds = time.perf_counter() - t0
            history.append(
                {"epoch": epoch, "train_loss": train_loss, "val_loss": val_loss, "seconds": seconds}
            )
            if log is not None:
                log(f"epoch {epoch:4d}  train {train_loss:.5f}  val {val_loss:.5f}")
            if not (math.isfinite(train_loss) and math.isfinite(val_loss)):
                diverged = True
                break
            if val_loss < best_val - config.min_delta:
                best_epoch, best_val, best_state = epoch, val_loss, snapshot()
            elif epoch - best_epoch >= config.patience:
                stopped_early = True
                break
        model.load_state_dict(best_state)
        model.eval()
    return TrainResult(
        history=history,
        best_epoch=best_epoch,
        best_val_loss=best_val,
        best_state=best_state,
        diverged=diverged,
        stopped_early=stopped_early,
        config=asdict(config),
    )


@dataclass
class LRSelection:
    """Outcome of :func:`select_learning_rate`."""

    best_lr: float
    model: SequenceRegressor  # trained with best_lr, best epoch's weights
    results: dict[float, TrainResult]  # one per candidate, in the given order

    def history_rows(self) -> list[dict]:
        """All candidates' histories as rows with an ``lr`` column (for a TSV)."""
        return [{"lr": lr, **row} for lr, res in self.results.items() for row in res.history]


def select_learning_rate(
    arch: str,
    n_in: int,
    width: int,
    train_x: Sequence[np.ndarray],
    train_y: Sequence[np.ndarray],
    val_x: Sequence[np.ndarray],
    val_y: Sequence[np.ndarray],
    candidates: Sequence[float] = DEFAULT_LR_CANDIDATES,
    config: TrainConfig | None = None,
    dropout: float = 0.5,
    log: Callable[[str], None] | None = None,
) -> LRSelection:
    """Train one network per candidate learning rate; keep the lowest best val loss.

    Every candidate starts from the same initial weights (``config.seed``); the network's
    output width is the codes' (``train_y``'s second dimension).
    Runs are ranked by their best validation loss; a run that diverged
    (non-finite loss) competes with the best weights it had before, which is
    the untrained network if it diverged at once. Ties go to the earlier
    candidate.
    """
    config = config or TrainConfig()
    if len(candidates) == 0:
        raise InputError("select_learning_rate: no candidate learning rates given")
    results: dict[float, TrainResult] = {}
    best: tuple[float, float, SequenceRegressor] | None = None
    n_out = code_width(train_y)
    for lr in candidates:
        model = build_model(arch, n_in, width, n_out, dropout, seed=config.seed)
        run_config = dataclasses.replace(config, lr=float(lr))
        if log is not None:
            log(f"{arch} width {width}: lr {lr}")
        result = train(model, train_x, train_y, val_x, val_y, run_config, log=log)
        results[float(lr)] = result
        if best is None or result.best_val_loss < best[0]:
            best = (result.best_val_loss, float(lr), model)
    return LRSelection(best_lr=best[1], model=best[2], results=results)


# --------------------------------------------------------------------------- prediction


def predict(
    model: SequenceRegressor,
    sequences: Sequence[np.ndarray],
    batch_size: int = 12,
) -> list[np.ndarray]:
    """Outputs (frames_i, n_out) float32 for each input (frames_i, n_in), in eval mode.

    Inputs must be standardised like the training inputs; outputs are in
    standardised code units (map back with ``NormStats.invert``).
    """
    for i, s in enumerate(sequences):
        if s.ndim != 2 or s.shape[1] != model.n_in or len(s) == 0:
            raise InputError(
                f"predict: sequence {i} has shape {s.shape}; expected (frames, {model.n_in})"
            )
    device = next(model.parameters()).device
    out: list[np.ndarray | None] = [None] * len(sequences)
    was_training = model.training
    model.eval()
    with torch.no_grad():
        for idx in bucket_batches([len(s) for s in sequences], batch_size):
            x, lengths = collate([sequences[i] for i in idx], device)
            y = model(x, lengths).cpu().numpy()
            for row, i in enumerate(idx):
                out[i] = y[row, : len(sequences[i])].copy()
    model.train(was_training)
    return out


def predict_codes(
    model: SequenceRegressor,
    features: Sequence[np.ndarray],
    input_stats: NormStats,
    code_stats: NormStats,
    batch_size: int = 12,
) -> list[np.ndarray]:
    """Raw input features (frames_i, n_in) -> facial codes (frames_i, n_out) in code units.

    Standardises with ``input_stats``, predicts, and maps back with
    ``code_stats`` (e.g. the stats stored in a checkpoint's meta).
    """
    standardised = [input_stats.apply(f) for f in features]
    return [code_stats.invert(z) for z in predict(model, standardised, batch_size)]


# --------------------------------------------------------------------------- checkpoints

REQUIRED_META = ("input_stats", "code_stats")
#: The meta key of the code's split (issue 29): the network's first ``n_shape`` outputs are the
#: AAM's shape components, the other ``n_out - n_shape`` its appearance components.
SPLIT_KEY = "n_shape"


def save_checkpoint(path: str | os.PathLike, model: SequenceRegressor, meta: dict) -> None:
    """Write weights + everything needed to use them, atomically.

    ``meta`` must hold ``input_stats`` and ``code_stats`` (NormStats or their dicts) and
    ``n_shape`` (the code's split, :data:`SPLIT_KEY`) and may hold anything plain (e.g.
    ``features``: the feature config, ``input_kind``, ``lr``, ``best_epoch``). The network's
    arch, n_in, width, n_out and dropout are taken from the model; ``numerics`` (unless meta
    has it) is this process's numeric paths (:func:`talkinghead.numerics.record`), the pin the
    weights were computed under.
    """
    missing = [k for k in (*REQUIRED_META, SPLIT_KEY) if k not in meta]
    if missing:
        raise InputError(f"save_checkpoint {path}: meta lacks {missing}")
    check_code_split(meta[SPLIT_KEY], model.n_out, f"save_checkpoint {path}")
    stored_meta = plain_value(dict(meta), "checkpoint meta value")
    for key in REQUIRED_META:
        NormStats.from_dict(stored_meta[key])  # validates
    stored_meta.update(model.hyperparameters())
    stored_meta.setdefault("numerics", numerics.record())
    payload = file_header(
        CHECKPOINT_FORMAT,
        CHECKPOINT_VERSION,
        meta=stored_meta,
        state_dict={k: v.detach().cpu() for k, v in model.state_dict().items()},
    )
    with atomic_output(path, "checkpoint") as tmp, open(tmp, "wb") as f:
        torch.save(payload, f)


def load_checkpoint(path: str | os.PathLike) -> tuple[SequenceRegressor, dict]:
    """Read a checkpoint -> (model on CPU in eval mode, meta).

    In the returned meta, ``input_stats`` and ``code_stats`` are NormStats; ``n_shape`` (the
    code's split) is checked against the network's width when present (checkpoints written
    before issue 29 lack it: :func:`code_split` then raises). A missing, corrupt or
    incompatible file raises InputError.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"checkpoint {path}: no such file")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for a damaged file
        raise InputError(
            f"checkpoint {path}: unreadable or corrupt ({exc.__class__.__name__})"
        ) from exc
    if isinstance(payload, dict) and "version" not in payload and "format_version" in payload:
        payload["version"] = payload["format_version"]  # the key's old name (same contents)
    where = f"checkpoint {path}"
    check_header(payload, CHECKPOINT_FORMAT, CHECKPOINT_VERSION, where, "train it again")
    meta = dict(payload.get("meta") or {})
    try:
        model = build_model(
            meta["arch"],
            meta["n_in"],
            meta["width"],
            meta["n_out"],
            meta["dropout"],
            input_delay=int(meta.get("input_delay", 0)),
        )
        model.load_state_dict(payload["state_dict"])
        for key in REQUIRED_META:
            meta[key] = NormStats.from_dict(meta[key])
    except (KeyError, RuntimeError, InputError, TypeError) as exc:
        raise InputError(f"checkpoint {path}: incompatible contents ({exc})") from exc
    if len(meta["input_stats"].mean) != model.n_in or len(meta["code_stats"].mean) != model.n_out:
        raise InputError(f"checkpoint {path}: normalisation statistics do not fit the network")
    if SPLIT_KEY in meta:
        check_code_split(meta[SPLIT_KEY], model.n_out, where)
    model.eval()
    return model, meta


def code_split(meta: dict, where: str) -> tuple[int, int]:
    """``(n_shape, n_appearance)``: the split of the codes a checkpoint's network predicts,
    from its meta (:func:`load_checkpoint`'s; ``n_shape`` and ``n_out``). A checkpoint
    written before the split was recorded (issue 29) raises :class:`InputError` naming
    ``where``: train it again."""
    if SPLIT_KEY not in meta:
        raise InputError(
            f"{where}: its metadata does not record the code's shape/appearance split "
            f"({SPLIT_KEY!r}; checkpoints trained before issue 29); train it again"
        )
    n_out = int(meta["n_out"])
    n_shape = check_code_split(meta[SPLIT_KEY], n_out, where)
    return n_shape, n_out - n_shape


# --------------------------------------------------------------------------- history


def write_history_tsv(path: str | os.PathLike, rows: Sequence[dict]) -> None:
    """Write history rows (dicts with the same keys) as a tab-separated table (all or
    nothing)."""
    if len(rows) == 0:
        raise InputError(f"write_history_tsv {path}: no rows")
    with atomic_output(path, "history table") as tmp, open(tmp, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]), delimiter="\t", lineterminator="\n")
        writer.writeheader()
        for row in rows:
            writer.writerow(
                {k: (f"{v:.8g}" if isinstance(v, float) else v) for k, v in row.items()}
            )


def plot_history(history: Sequence[dict] | dict, title: str | None = None):
    """Loss curves (log scale) -> matplotlib Figure.

    ``history``: rows from :class:`TrainResult`, or a dict label -> rows to
    overlay several runs (e.g. ``{f"lr {lr}": r.history for lr, r in sel.results.items()}``).
    Solid lines: training loss; dashed: validation loss.
    """
    from matplotlib.figure import Figure

    runs = history if isinstance(history, dict) else {"": history}
    fig = Figure(figsize=(6.4, 4.0), layout="constrained")
    ax = fig.add_subplot()
    for i, (label, rows) in enumerate(runs.items()):
        colour = f"C{i % 10}"
        epochs = [r["epoch"] for r in rows]
        sep = " " if label else ""
        ax.plot(
            epochs, [r["train_loss"] for r in rows], "-", color=colour, label=f"{label}{sep}train"
        )
        ax.plot(epochs, [r["val_loss"] for r in rows], "--", color=colour, label=f"{label}{sep}val")
    ax.set_yscale("log")
    ax.set_xlabel("epoch")
    ax.set_ylabel("MSE (standardised codes)")
    if title:
        ax.set_title(title)
    ax.legend(fontsize="small")
    return fig


def patience_of(settings: dict, inp: str) -> int:
    """Early-stopping patience (epochs) of feature set ``inp``'s networks: ``train.patience``,
    one number for every input or one per feature set (``{acoustic: 10, phonetic: 6}``)."""
    patience = settings["patience"]
    if isinstance(patience, dict):
        if inp not in patience:
            raise InputError(f"train.patience: no entry for input {inp!r} (has {sorted(patience)})")
        patience = patience[inp]
    return int(patience)


def train_config(settings: dict, inp: str, lr: float, seed: int, threads: int) -> TrainConfig:
    """A :class:`TrainConfig` from the workflow's ``train`` section for feature set ``inp``'s
    networks (its patience, :func:`patience_of`)."""
    return TrainConfig(
        lr=float(lr),
        max_epochs=int(settings["max_epochs"]),
        patience=patience_of(settings, inp),
        batch_size=int(settings["batch_size"]),
        seed=int(seed),
        threads=int(threads),
        device=settings["device"],
    )


def chosen_learning_rate(settings: dict, inp: str, lr_table: str | None) -> float:
    """The rate chosen on the validation split (``lr_<inp>.tsv``), else the paper's."""
    if lr_table:
        import pandas as pd

        table = pd.read_csv(lr_table, sep="\t")
        return float(table.loc[table["chosen"].astype(bool), "lr"].iloc[0])
    return float(settings["learning_rate"][inp])


def lr_candidates(settings: dict, inp: str) -> list[float]:
    """Learning rates probed for input ``inp``: ``lr_candidates`` and the paper's rate,
    highest first."""
    return sorted({*settings["lr_candidates"], settings["learning_rate"][inp]}, reverse=True)


def lr_selection_table(results: dict, best_lr: float, paper_lr: float):
    """One row per probed rate (``results``: rate -> training result): ``lr, paper,
    best_val_loss, best_epoch, diverged, final_train_loss, chosen`` (``lr_<inp>.tsv``)."""
    import pandas as pd

    rows = [
        {
            "lr": lr,
            "paper": lr == paper_lr,
            "best_val_loss": r.best_val_loss,
            "best_epoch": r.best_epoch,
            "diverged": r.diverged,
            "final_train_loss": r.history[-1]["train_loss"],
            "chosen": lr == best_lr,
        }
        for lr, r in results.items()
    ]
    return pd.DataFrame(rows)
