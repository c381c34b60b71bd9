"""Sequence regressors from per-frame input features to facial codes (paper 2.2, 4.2).

A network is a stack of layers named by a layout string, one letter a layer:

- ``F``: fully connected layer, followed by ReLU unless it is the last layer;
- ``B``: bidirectional LSTM layer; its width is its *output* width, forward and
  backward halves concatenated (a 262-wide B layer has 131 cells each way);
- ``U``: unidirectional (causal) LSTM layer, width = hidden size; for streaming.

The last layer must be ``F`` (the output, a real vector: the facial code, ``n_out`` wide: the
AAM's shape plus appearance components, taken from the codes the network is trained on).
Dropout is applied to the output of every layer but the last, which for the
paper's three-layer layouts FBF, BFF and BBF is "the first and second layers".
All hidden layers have the same width (paper 4.2).

Padding never leaks: LSTMs run on padded (batch, frames, dims) tensors, which
is exact for the forward direction (padding lies after the real frames), and the
backward direction of a B layer reads each sequence reversed *within its own
length*, so its padding also lies after its real frames. (This is several
times faster on CPU than ``pack_padded_sequence``, whose backward pass falls
off the fused kernel when lengths differ; the result is the same.) Outputs at
padded frames are set to zero.

Streaming: a model of ``U`` and ``F`` layers only is causal, and
:meth:`SequenceRegressor.stream` runs it chunk by chunk with a
:class:`CausalState`, giving the same outputs as the full-sequence forward.

Input delay: ``input_delay = d`` frames makes output frame ``i`` read input rows up to
``i - d`` only (the first row stands in for rows before the start), so a streamed code can come
out ``d`` frame periods before its own input row is ready: the network is trained to anticipate
the face by ``d`` frames, trading some accuracy for ``d / fps`` seconds less latency.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch
from torch import nn

from talkinghead.errors import InputError

#: Layouts of the paper (section 2.2, Fig. 3).
PAPER_LAYOUTS = ("FBF", "BFF", "BBF")

#: Layer widths of paper 4.2: (input kind, layout) -> width. Acoustic input is
#: 40-dim (about 600,000 parameters), phoneme input 148-dim (about 2,450,000).
PAPER_WIDTHS = {
    ("acoustic", "FBF"): 312,
    ("acoustic", "BFF"): 418,
    ("acoustic", "BBF"): 262,
    ("phoneme", "FBF"): 624,
    ("phoneme", "BFF"): 806,
    ("phoneme", "BBF"): 516,
}

LAYER_KINDS = "BUF"


def parse_arch(arch: str) -> str:
    """Check a layout string (letters B/U/F, at least one, last F); return it upper-cased."""
    if not isinstance(arch, str) or not arch:
        raise InputError(f"network layout {arch!r}: expected a non-empty string of B/U/F")
    layout = arch.upper()
    bad = sorted(set(layout) - set(LAYER_KINDS))
    if bad:
        raise InputError(f"network layout {arch!r}: unknown layer letter(s) {bad}; use B, U, F")
    if layout[-1] != "F":
        raise InputError(f"network layout {arch!r}: the last (output) layer must be F")
    return layout


def _layer_sizes(layout: str, n_in: int, width: int, n_out: int) -> list[tuple[str, int, int]]:
    """(kind, input dims, output dims) of each layer."""
    sizes = []
    d_in = n_in
    for i, kind in enumerate(layout):
        d_out = n_out if i == len(layout) - 1 else width
        sizes.append((kind, d_in, d_out))
        d_in = d_out
    return sizes


def _check_sizes(layout: str, n_in: int, width: int, n_out: int) -> None:
    for name, value in (("n_in", n_in), ("width", width), ("n_out", n_out)):
        if not isinstance(value, int | np.integer) or value < 1:
            raise InputError(f"{name}={value!r}: expected a positive integer")
    if "B" in layout and width % 2:
        raise InputError(
            f"width={width} with layout {layout!r}: a B layer's width is its output width "
            "(forward and backward halves), so it must be even"
        )


def expected_parameters(arch: str, n_in: int, width: int, n_out: int) -> int:
    """Closed-form number of trainable parameters of ``build_model(arch, n_in, width, n_out)``.

    F (a -> b): a*b + b. U (a -> h): 4h(a + h) + 8h (PyTorch keeps two bias
    vectors). B (a -> w): two U layers of h = w/2 each.
    """
    layout = parse_arch(arch)
    _check_sizes(layout, n_in, width, n_out)

    def lstm(a: int, h: int) -> int:
        return 4 * h * (a + h) + 8 * h

    total = 0
    for kind, a, b in _layer_sizes(layout, n_in, width, n_out):
        if kind == "F":
            total += a * b + b
        elif kind == "U":
            total += lstm(a, b)
        else:
            total += 2 * lstm(a, b // 2)
    return total


def count_parameters(model: nn.Module) -> int:
    """Number of trainable parameters of a torch module."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)


def reverse_index(lengths: torch.Tensor, n_frames: int) -> torch.Tensor:
    """(batch * frames,) long index into a (batch * frames, dims) view of a batch.

    Frame t of row b is taken from frame L_b - 1 - t when t < L_b, else from t:
    each sequence is reversed within its own length and its padding stays at
    the end. The permutation is its own inverse.
    """
    t = torch.arange(n_frames, device=lengths.device).unsqueeze(0)
    lengths = lengths.unsqueeze(1)
    source = torch.where(t < lengths, lengths - 1 - t, t)
    row_start = torch.arange(len(lengths), device=lengths.device).unsqueeze(1) * n_frames
    return (source + row_start).reshape(-1)


def _take_frames(x: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """Frames of x (batch, frames, dims) reordered by a :func:`reverse_index` index."""
    return x.reshape(-1, x.shape[-1])[index].reshape(x.shape)


def inverted_dropout(h: torch.Tensor, rate: float) -> torch.Tensor:
    """Inverted dropout (like ``nn.functional.dropout`` in training mode).

    At rate 0.5 the keep mask comes from random bytes unpacked to bits, which
    is about 4x faster on CPU than Bernoulli draws (torch's dropout spends
    15 % of a BBF training epoch drawing masks).
    """
    if rate == 0.0:
        return h
    if rate == 0.5:
        n = h.numel()
        shifts = torch.arange(8, dtype=torch.uint8, device=h.device)
        random_bytes = torch.randint(0, 256, ((n + 7) // 8, 1), dtype=torch.uint8, device=h.device)
        keep = ((random_bytes >> shifts) & 1).reshape(-1)[:n].reshape(h.shape)
    else:
        keep = torch.rand_like(h) >= rate
    return h * keep.to(h.dtype) * (1.0 / (1.0 - rate))


class BidirectionalLSTM(nn.Module):
    """One BLSTM layer of output width ``width``: two LSTMs of ``width // 2`` cells."""

    def __init__(self, n_in: int, width: int):
        super().__init__()
        self.forward_lstm = nn.LSTM(n_in, width // 2, batch_first=True)
        self.backward_lstm = nn.LSTM(n_in, width // 2, batch_first=True)

    def forward(self, x: torch.Tensor, rev: torch.Tensor) -> torch.Tensor:
        """x (batch, frames, n_in), rev from :func:`reverse_index` -> (batch, frames, width)."""
        h_fwd, _ = self.forward_lstm(x)
        h_bwd, _ = self.backward_lstm(_take_frames(x, rev))
        return torch.cat([h_fwd, _take_frames(h_bwd, rev)], dim=-1)


@dataclass
class CausalState:
    """Carry-over between streamed chunks: (h, c) of each U layer (None for other layers)."""

    lstm: list[tuple[torch.Tensor, torch.Tensor] | None] = field(default_factory=list)
    frames_seen: int = 0  # input rows consumed so far


class SequenceRegressor(nn.Module):
    """Layer stack of a layout string; maps (batch, frames, n_in) to (batch, frames, n_out)."""

    def __init__(
        self,
        arch: str,
        n_in: int,
        width: int,
        n_out: int,
        dropout: float = 0.5,
        input_delay: int = 0,
    ):
        super().__init__()
        layout = parse_arch(arch)
        _check_sizes(layout, n_in, width, n_out)
        if not 0.0 <= float(dropout) < 1.0:
            raise InputError(f"dropout={dropout!r}: expected a rate in [0, 1)")
        if not isinstance(input_delay, int | np.integer) or input_delay < 0:
            raise InputError(f"input_delay={input_delay!r}: expected a whole number of frames >= 0")
        self.arch, self.n_in, self.width, self.n_out = layout, int(n_in), int(width), int(n_out)
        self.dropout_rate = float(dropout)
        self.input_delay = int(input_delay)
        layers = []
        for kind, a, b in _layer_sizes(layout, self.n_in, self.width, self.n_out):
            if kind == "F":
                layers.append(nn.Linear(a, b))
            elif kind == "U":
                layers.append(nn.LSTM(a, b, batch_first=True))
            else:
                layers.append(BidirectionalLSTM(a, b))
        self.layers = nn.ModuleList(layers)

    @property
    def causal(self) -> bool:
        """True when no layer looks ahead in time (no B layer)."""
        return "B" not in self.arch

    def hyperparameters(self) -> dict:
        """What :func:`build_model` needs to rebuild this network."""
        return {
            "arch": self.arch,
            "n_in": self.n_in,
            "width": self.width,
            "n_out": self.n_out,
            "dropout": self.dropout_rate,
            "input_delay": self.input_delay,
        }

    def _delayed(self, x: torch.Tensor) -> torch.Tensor:
        """Rows shifted ``input_delay`` frames later along dim 1 (the first row repeated in
        front), as many frames as ``x``."""
        d = self.input_delay
        if d == 0:
            return x
        return torch.cat([x[:, :1].expand(-1, d, -1), x], dim=1)[:, : x.shape[1]]

    def _after_layer(self, i: int, kind: str, h: torch.Tensor) -> torch.Tensor:
        if i == len(self.arch) - 1:
            return h
        if kind == "F":
            h = torch.relu(h)
        return inverted_dropout(h, self.dropout_rate) if self.training else h

    def forward(self, x: torch.Tensor, lengths: torch.Tensor | None = None) -> torch.Tensor:
        """x (batch, frames, n_in) float, lengths (batch,) real frames -> (batch, frames, n_out).

        ``lengths=None`` means every row is all real frames. Outputs at padded
        frames are zero.
        """
        if x.dim() != 3 or x.shape[-1] != self.n_in:
            raise InputError(
                f"input of shape {tuple(x.shape)}: expected (batch, frames, {self.n_in})"
            )
        n_batch, n_frames, _ = x.shape
        if lengths is None:
            lengths = torch.full((n_batch,), n_frames, dtype=torch.long)
        lengths = torch.as_tensor(lengths, dtype=torch.long).to(x.device)
        if lengths.shape != (n_batch,) or int(lengths.max()) > n_frames or int(lengths.min()) < 1:
            raise InputError(
                f"lengths {lengths.tolist()}: expected {n_batch} values in 1..{n_frames}"
            )
        mask = torch.arange(n_frames, device=x.device).unsqueeze(0) < lengths.unsqueeze(1)
        rev = reverse_index(lengths, n_frames) if "B" in self.arch else None
        h = self._delayed(x)
        for i, (kind, layer) in enumerate(zip(self.arch, self.layers, strict=True)):
            if kind == "F":
                h = layer(h)
            elif kind == "U":
                h, _ = layer(h)
            else:
                h = layer(h, rev)
            h = self._after_layer(i, kind, h)
        return h * mask.unsqueeze(-1).to(h.dtype)

    def initial_state(self) -> CausalState:
        """Empty streaming state (zero LSTM states are made on the first chunk)."""
        return CausalState(lstm=[None] * len(self.arch), frames_seen=0)

    @torch.no_grad()
    def stream(
        self, x_chunk: torch.Tensor | np.ndarray, state: CausalState | None = None
    ) -> tuple[torch.Tensor | np.ndarray, CausalState]:
        """Run a causal (U/F-only) model on the next chunk of frames.

        x_chunk: (batch, t, n_in) tensor, or (t, n_in) numpy array (then the
        output is a (t, n_out) numpy array). Feeding a sequence chunk by chunk
        gives the outputs of :meth:`forward` on the whole sequence. Runs without
        gradient tracking; call it in eval mode (dropout is active in train mode).

        With an ``input_delay`` of d frames the first chunk gives d more outputs than it
        has rows (frames 0..d-1 read the first row), so outputs run d frames ahead of the
        rows fed; the caller drops those past the end of the sequence.
        """
        if not self.causal:
            raise InputError(
                f"network layout {self.arch!r} has a bidirectional (B) layer: it needs the "
                "whole sequence and cannot stream; use U and F layers"
            )
        as_numpy = isinstance(x_chunk, np.ndarray)
        param = next(self.parameters())
        if as_numpy:
            if x_chunk.ndim != 2:
                raise InputError(f"chunk of shape {x_chunk.shape}: expected (frames, {self.n_in})")
            h = torch.as_tensor(x_chunk, dtype=param.dtype, device=param.device).unsqueeze(0)
        else:
            h = x_chunk
        if h.dim() != 3 or h.shape[-1] != self.n_in:
            raise InputError(f"chunk of shape {tuple(h.shape)}: expected (batch, t, {self.n_in})")
        state = state if state is not None else self.initial_state()
        if h.shape[1] == 0:
            empty = h.new_zeros(h.shape[0], 0, self.n_out)
            return (empty.squeeze(0).cpu().numpy() if as_numpy else empty), state
        n_rows = h.shape[1]
        if state.frames_seen == 0 and self.input_delay:
            h = torch.cat([h[:, :1].expand(-1, self.input_delay, -1), h], dim=1)
        new_lstm: list[tuple[torch.Tensor, torch.Tensor] | None] = []
        for i, (kind, layer) in enumerate(zip(self.arch, self.layers, strict=True)):
            hc = state.lstm[i] if i < len(state.lstm) else None
            if kind == "F":
                h = layer(h)
            else:
                h, hc = layer(h, hc) if hc is not None else layer(h)
            new_lstm.append(hc)
            h = self._after_layer(i, kind, h)
        new_state = CausalState(lstm=new_lstm, frames_seen=state.frames_seen + n_rows)
        if as_numpy:
            return h.squeeze(0).detach().cpu().numpy(), new_state
        return h, new_state


def build_model(
    arch: str,
    n_in: int,
    width: int,
    n_out: int,
    dropout: float = 0.5,
    seed: int | None = None,
    input_delay: int = 0,
) -> SequenceRegressor:
    """A network of layout ``arch`` (e.g. "BBF", "UUF"), hidden width ``width``; see
    :class:`SequenceRegressor` for ``input_delay``.

    With ``seed`` the initial weights come from that seed without touching the
    global torch random state; without it, from the global state. Weights use
    PyTorch's default initialisation.
    """
    if seed is None:
        return SequenceRegressor(arch, n_in, width, n_out, dropout, input_delay)
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(int(seed))
        return SequenceRegressor(arch, n_in, width, n_out, dropout, input_delay)
