"""Networks of paper 2.2 / 4.2: sizes, padding, streaming, dropout."""

import numpy as np
import pytest
import torch
from torch import nn

from talkinghead.errors import InputError
from talkinghead.models import (
    PAPER_LAYOUTS,
    PAPER_WIDTHS,
    BidirectionalLSTM,
    build_model,
    count_parameters,
    expected_parameters,
    inverted_dropout,
    parse_arch,
)

INPUT_DIMS = {"acoustic": 40, "phoneme": 148}


@pytest.mark.parametrize("kind,arch", sorted(PAPER_WIDTHS))
def test_paper_networks_match_formula_and_paper_size(kind, arch):
    width = PAPER_WIDTHS[(kind, arch)]
    model = build_model(arch, INPUT_DIMS[kind], width, 16)
    n = count_parameters(model)
    assert n == expected_parameters(arch, INPUT_DIMS[kind], width, 16)
    paper_size = 600_000 if kind == "acoustic" else 2_450_000
    # The paper chose the widths to make the counts "about" equal.
    assert abs(n - paper_size) / paper_size < 0.15


def test_measured_counts():
    assert count_parameters(build_model("BBF", 40, 262, 16)) == 599_472
    assert count_parameters(build_model("BBF", 148, 516, 16)) == 2_452_048


@pytest.mark.parametrize("arch", ["F", "UF", "UUF", "FUF", "BUF", "BBBF", "FFFF", "ubf"])
def test_formula_for_other_layouts(arch):
    for n_in, width, n_out in [(7, 10, 3), (40, 24, 16)]:
        model = build_model(arch, n_in, width, n_out)
        assert count_parameters(model) == expected_parameters(arch, n_in, width, n_out)


def test_layer_structure_of_fbf():
    model = build_model("FBF", 40, 312, 16)
    first, middle, last = model.layers
    assert isinstance(first, nn.Linear) and first.out_features == 312
    assert isinstance(middle, BidirectionalLSTM)
    assert middle.forward_lstm.hidden_size == 156 and middle.backward_lstm.hidden_size == 156
    assert isinstance(last, nn.Linear) and (last.in_features, last.out_features) == (312, 16)
    y = model.eval()(torch.randn(2, 9, 40))
    assert y.shape == (2, 9, 16)


@pytest.mark.parametrize(
    "arch,width,message",
    [("BBB", 8, "last"), ("BXF", 8, "unknown"), ("", 8, "non-empty"), ("BF", 7, "even")],
)
def test_bad_layouts_are_refused(arch, width, message):
    with pytest.raises(InputError, match=message):
        build_model(arch, 5, width, 3)


def test_parse_arch_upper_cases():
    assert parse_arch("bbf") == "BBF"


@pytest.mark.parametrize("arch", PAPER_LAYOUTS + ("UUF",))
def test_padding_never_leaks(arch):
    """A padded batch gives each clip what it gets alone (eval mode)."""
    torch.manual_seed(0)
    model = build_model(arch, 6, 10, 4, seed=1).eval()
    lengths = [13, 5, 9, 1]
    clips = [torch.randn(n, 6) for n in lengths]
    batch = torch.zeros(4, 13, 6)
    for i, c in enumerate(clips):
        batch[i, : len(c)] = c
        batch[i, len(c) :] = 100.0  # garbage in the padding must not matter
    with torch.no_grad():
        out = model(batch, torch.tensor(lengths))
        for i, c in enumerate(clips):
            alone = model(c.unsqueeze(0))[0]
            torch.testing.assert_close(out[i, : len(c)], alone, rtol=1e-5, atol=1e-6)
            assert torch.all(out[i, len(c) :] == 0)


def test_bidirectional_layer_sees_the_future():
    """Changing a late frame changes early outputs for B, not for the causal U."""
    x = torch.randn(1, 12, 3)
    x2 = x.clone()
    x2[0, -1] += 5.0
    for arch, should_change in [("BF", True), ("UF", False)]:
        model = build_model(arch, 3, 8, 2, seed=0).eval()
        with torch.no_grad():
            changed = not torch.allclose(model(x)[0, 0], model(x2)[0, 0])
        assert changed == should_change


@pytest.mark.parametrize("arch", ["UUF", "FUF", "UFF", "F"])
def test_streaming_equals_full_forward(arch):
    model = build_model(arch, 5, 12, 3, seed=2).eval()
    x = torch.randn(2, 41, 5)
    with torch.no_grad():
        full = model(x)
        state, pieces = None, []
        bounds = [0, 1, 2, 9, 9, 10, 30, 41]  # includes an empty chunk
        for a, b in zip(bounds[:-1], bounds[1:], strict=True):
            y, state = model.stream(x[:, a:b], state)
            pieces.append(y)
    torch.testing.assert_close(torch.cat(pieces, dim=1), full, rtol=1e-5, atol=1e-6)
    assert state.frames_seen == 41


def test_streaming_numpy_frames():
    model = build_model("UUF", 4, 6, 2, seed=3).eval()
    x = np.random.default_rng(0).normal(size=(20, 4)).astype(np.float32)
    state, out = None, []
    for t in range(20):  # one frame at a time
        y, state = model.stream(x[t : t + 1], state)
        out.append(y)
    with torch.no_grad():
        full = model(torch.from_numpy(x).unsqueeze(0))[0].numpy()
    np.testing.assert_allclose(np.concatenate(out), full, rtol=1e-5, atol=1e-6)


def test_input_delay_reads_rows_late_offline_and_streamed(tmp_path):
    """Frame i of a network with input delay d sees rows up to i - d (row 0 before the start),
    the same whether run whole, streamed, padded in a batch or reloaded from a checkpoint."""
    from talkinghead.training import NormStats, load_checkpoint, save_checkpoint

    delayed = build_model("UUF", 5, 8, 3, dropout=0.0, seed=4, input_delay=2).eval()
    plain = build_model("UUF", 5, 8, 3, dropout=0.0, seed=4).eval()
    x = torch.randn(1, 25, 5)
    shifted = torch.cat([x[:, :1], x[:, :1], x[:, :-2]], dim=1)
    with torch.no_grad():
        full = delayed(x)
        torch.testing.assert_close(full, plain(shifted))
        # the future never leaks: changing rows >= 10 leaves frames < 12 alone
        x2 = x.clone()
        x2[:, 10:] += 1.0
        torch.testing.assert_close(delayed(x2)[:, :12], full[:, :12])
        assert not torch.allclose(delayed(x2)[:, 12:], full[:, 12:])
        # in a padded batch, the shorter sequence is delayed within its own length
        batch = torch.cat([x, torch.cat([x[:, :15], torch.zeros(1, 10, 5)], dim=1)])
        out = delayed(batch, torch.tensor([25, 15]))
        torch.testing.assert_close(out[1:, :15], delayed(x[:, :15]))
    state, pieces = None, []
    for a, b in ((0, 1), (1, 4), (4, 25)):
        y, state = delayed.stream(x[:, a:b], state)
        pieces.append(y)
    streamed = torch.cat(pieces, dim=1)
    assert streamed.shape[1] == 27  # d outputs ahead of the rows fed
    torch.testing.assert_close(streamed[:, :25], full, rtol=1e-5, atol=1e-6)
    meta = {
        "input_stats": NormStats(np.zeros(5), np.ones(5)),
        "code_stats": NormStats(np.zeros(3), np.ones(3)),
        "n_shape": 1,
    }
    save_checkpoint(tmp_path / "d.pt", delayed, meta)
    assert load_checkpoint(tmp_path / "d.pt")[0].input_delay == 2
    with pytest.raises(InputError, match="input_delay"):
        build_model("UUF", 5, 8, 3, input_delay=-1)


def test_streaming_refuses_bidirectional():
    model = build_model("BBF", 4, 6, 2).eval()
    with pytest.raises(InputError, match="bidirectional"):
        model.stream(torch.zeros(1, 3, 4))


@pytest.mark.parametrize("rate", [0.5, 0.3])
def test_dropout_rate_and_scale(rate):
    torch.manual_seed(0)
    h = torch.ones(200, 300)
    out = inverted_dropout(h, rate)
    kept = (out != 0).float().mean().item()
    assert abs(kept - (1 - rate)) < 0.01
    torch.testing.assert_close(out[out != 0], torch.full_like(out[out != 0], 1 / (1 - rate)))


def test_dropout_only_in_training_mode():
    model = build_model("BBF", 4, 8, 2, seed=0)
    x = torch.randn(2, 7, 4)
    model.train()
    a, b = model(x), model(x)
    assert not torch.allclose(a, b)
    model.eval()
    torch.testing.assert_close(model(x), model(x))
    quiet = build_model("BBF", 4, 8, 2, dropout=0.0, seed=0).train()
    torch.testing.assert_close(quiet(x), quiet(x))


def test_seeded_build_is_repeatable_and_leaves_global_rng():
    torch.manual_seed(123)
    expected_next = torch.rand(1)
    torch.manual_seed(123)
    a = build_model("FBF", 5, 8, 3, seed=7)
    b = build_model("FBF", 5, 8, 3, seed=7)
    assert torch.rand(1).item() == expected_next.item()
    for pa, pb in zip(a.parameters(), b.parameters(), strict=True):
        assert torch.equal(pa, pb)
    c = build_model("FBF", 5, 8, 3, seed=8)
    assert not torch.equal(next(a.parameters()), next(c.parameters()))


def test_bad_input_shapes():
    model = build_model("FBF", 5, 8, 3)
    with pytest.raises(InputError):
        model(torch.zeros(2, 3, 4))
    with pytest.raises(InputError):
        model(torch.zeros(2, 3, 5), torch.tensor([3, 4]))
