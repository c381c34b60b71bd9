"""Training loop: masking, learning, determinism, early stopping, checkpoints."""

import csv

import numpy as np
import pytest
import torch

from talkinghead.errors import InputError
from talkinghead.models import build_model
from talkinghead.training import (
    NormStats,
    TrainConfig,
    code_split,
    code_width,
    collate,
    fit_stats,
    load_checkpoint,
    masked_sse,
    plot_history,
    predict,
    predict_codes,
    save_checkpoint,
    select_learning_rate,
    train,
    write_history_tsv,
)


def masked_mse(pred, target, lengths):
    """Mean squared error over real frames and all dims: the training loss (its sum of squares,
    :func:`masked_sse`, over the frames and dims it covers)."""
    return masked_sse(pred, target, lengths) / (lengths.sum() * pred.shape[-1])


def synthetic_clips(n_clips, seed, n_in=4, n_out=3, lag=2, lead=0):
    """y_t = A x_{t-lag} + B x_{t+lead}, smoothed over 3 frames; clip lengths vary.

    A and B are the same for every seed; ``seed`` draws the clips.
    """
    mapping = np.random.default_rng(1234)
    a = mapping.normal(size=(n_out, n_in))
    b = mapping.normal(size=(n_out, n_in)) if lead else np.zeros((n_out, n_in))
    rng = np.random.default_rng(seed)
    xs, ys = [], []
    for _ in range(n_clips):
        t = int(rng.integers(25, 60))
        x = rng.normal(size=(t, n_in))
        past = np.vstack([np.zeros((lag, n_in)), x[: t - lag]])
        future = np.vstack([x[lead:], np.zeros((lead, n_in))]) if lead else np.zeros_like(x)
        y = past @ a.T + future @ b.T
        y = np.apply_along_axis(lambda c: np.convolve(c, np.ones(3) / 3, mode="same"), 0, y)
        xs.append(x.astype(np.float32))
        ys.append(y.astype(np.float32))
    return xs, ys


def standardised(xs, ys, x_stats, y_stats):
    return [x_stats.apply(x) for x in xs], [y_stats.apply(y) for y in ys]


@pytest.fixture(scope="module")
def data():
    tx, ty = synthetic_clips(40, seed=0)
    vx, vy = synthetic_clips(8, seed=1)
    x_stats, y_stats = fit_stats(tx), fit_stats(ty)
    tx, ty = standardised(tx, ty, x_stats, y_stats)
    vx, vy = standardised(vx, vy, x_stats, y_stats)
    return tx, ty, vx, vy, x_stats, y_stats


def test_masked_loss_and_gradients_equal_unpadded():
    model = build_model("BBF", 3, 8, 2, dropout=0.0, seed=0)
    rng = np.random.default_rng(0)
    xs = [rng.normal(size=(n, 3)).astype(np.float32) for n in (11, 4, 7)]
    ys = [rng.normal(size=(n, 2)).astype(np.float32) for n in (11, 4, 7)]

    x, lengths = collate(xs)
    y, _ = collate(ys)
    x[1, 4:] = 50.0  # padding content must not matter
    y[1, 4:] = -50.0
    model.zero_grad()
    padded = masked_mse(model(x, lengths), y, lengths)
    padded.backward()
    grads_padded = [p.grad.clone() for p in model.parameters()]

    # The same loss from the clips one at a time: frame-weighted mean of their MSEs.
    model.zero_grad()
    n_total = sum(len(c) for c in xs)
    alone = 0.0
    for a, b in zip(xs, ys, strict=True):
        a, b, n = torch.from_numpy(a)[None], torch.from_numpy(b)[None], torch.tensor([len(a)])
        alone = alone + masked_mse(model(a), b, n) * int(n) / n_total
    alone.backward()
    torch.testing.assert_close(padded, alone, rtol=1e-5, atol=1e-7)
    for gp, p in zip(grads_padded, model.parameters(), strict=True):
        torch.testing.assert_close(gp, p.grad, rtol=1e-4, atol=1e-6)


def test_network_learns_lagged_mapping(data):
    tx, ty, vx, vy, *_ = data
    model = build_model("FBF", 4, 24, 3, dropout=0.0, seed=0)
    result = train(model, tx, ty, vx, vy, TrainConfig(lr=0.01, max_epochs=40, patience=40))
    baseline = float(np.mean(np.concatenate(vy) ** 2))  # predicting the training mean (0)
    assert result.history[0]["val_loss"] > 0.5 * baseline
    assert result.best_val_loss < 0.25 * baseline
    assert result.history[-1]["train_loss"] < 0.2 * result.history[1]["train_loss"]
    assert not result.diverged


def test_bidirectional_beats_causal_on_future_dependence():
    tx, ty = synthetic_clips(40, seed=2, lag=0, lead=3)
    vx, vy = synthetic_clips(8, seed=3, lag=0, lead=3)
    config = TrainConfig(lr=0.01, max_epochs=25, patience=25)
    losses = {}
    for arch in ("BF", "UF"):
        model = build_model(arch, 4, 16, 3, dropout=0.0, seed=0)
        losses[arch] = train(model, tx, ty, vx, vy, config).best_val_loss
    assert losses["BF"] < 0.5 * losses["UF"]


def test_same_seed_same_numbers_other_seed_different(data):
    tx, ty, vx, vy, *_ = data
    config = TrainConfig(lr=0.003, max_epochs=3, patience=5, batch_size=7, seed=5)

    def run(cfg):
        model = build_model("BBF", 4, 8, 3, seed=cfg.seed)
        result = train(model, tx, ty, vx, vy, cfg)
        return [(r["train_loss"], r["val_loss"]) for r in result.history], predict(model, vx)

    h1, p1 = run(config)
    h2, p2 = run(config)
    assert h1 == h2
    for a, b in zip(p1, p2, strict=True):
        assert np.array_equal(a, b)
    h3, _ = run(TrainConfig(lr=0.003, max_epochs=3, patience=5, batch_size=7, seed=6))
    assert h3 != h1


def test_random_batching_runs_and_is_deterministic(data):
    tx, ty, vx, vy, *_ = data
    config = TrainConfig(lr=0.003, max_epochs=2, batching="random", batch_size=5)
    runs = []
    for _ in range(2):
        model = build_model("FBF", 4, 8, 3, seed=0)
        runs.append([r["train_loss"] for r in train(model, tx, ty, vx, vy, config).history])
    assert runs[0] == runs[1]


def test_early_stopping_keeps_best_epoch(data):
    tx, ty, vx, vy, *_ = data
    # A large rate makes the validation loss wander, so patience ends the run.
    model = build_model("FBF", 4, 16, 3, seed=0)
    result = train(model, tx, ty, vx, vy, TrainConfig(lr=0.05, max_epochs=60, patience=3))
    val = [r["val_loss"] for r in result.history]
    assert result.best_epoch == int(np.argmin(val))
    assert result.best_val_loss == min(val)
    if result.stopped_early:
        assert result.history[-1]["epoch"] - result.best_epoch == 3
    assert len(result.history) <= 61
    for key, value in model.state_dict().items():
        assert torch.equal(value, result.best_state[key])
    # The restored model reproduces the best validation loss.
    pred = predict(model, vx)
    mse = np.mean(np.concatenate([(p - y) ** 2 for p, y in zip(pred, vy, strict=True)]))
    assert mse == pytest.approx(result.best_val_loss, rel=1e-4)


def test_divergence_is_flagged_and_initial_weights_kept(data):
    tx, ty, vx, vy, *_ = data
    model = build_model("FBF", 4, 8, 3, seed=0)
    initial = {k: v.clone() for k, v in model.state_dict().items()}
    result = train(model, tx, ty, vx, vy, TrainConfig(lr=1e30, max_epochs=5, patience=5))
    assert result.diverged and not result.stopped_early
    assert not np.isfinite(result.history[-1]["train_loss"])
    assert result.best_epoch == 0
    for k, v in model.state_dict().items():
        assert torch.equal(v, initial[k])
    assert all(np.isfinite(p).all() for p in predict(model, vx))


def test_select_learning_rate_prefers_the_working_rate(data):
    tx, ty, vx, vy, *_ = data
    config = TrainConfig(max_epochs=8, patience=8)
    selection = select_learning_rate(
        "FBF", 4, 12, tx, ty, vx, vy, candidates=[1e30, 1e-7, 0.01], config=config
    )
    assert selection.best_lr == 0.01
    assert list(selection.results) == [1e30, 1e-7, 0.01]
    assert selection.results[1e30].diverged
    assert (selection.model.n_in, selection.model.n_out) == (4, 3)  # the codes' width
    best = selection.results[0.01].best_val_loss
    assert best == min(r.best_val_loss for r in selection.results.values())
    rows = selection.history_rows()
    assert {r["lr"] for r in rows} == {1e30, 1e-7, 0.01}
    # Same initial weights for every candidate.
    first = [r["val_loss"] for r in rows if r["epoch"] == 0]
    assert first[0] == first[1] == first[2]


def test_predict_keeps_order_and_lengths(data):
    _, _, vx, _, *_ = data
    model = build_model("BBF", 4, 8, 3, seed=0)
    out = predict(model, vx, batch_size=3)
    assert [len(o) for o in out] == [len(x) for x in vx]
    with torch.no_grad():
        alone = model.eval()(torch.from_numpy(vx[5])[None])[0].numpy()
    np.testing.assert_allclose(out[5], alone, rtol=1e-5, atol=1e-6)


def test_norm_stats_round_trip_and_constant_dims():
    rng = np.random.default_rng(0)
    xs = [rng.normal(3.0, 2.0, size=(50, 3)) for _ in range(4)]
    for x in xs:
        x[:, 2] = 7.0  # constant dimension
    stats = fit_stats(xs)
    z = np.concatenate([stats.apply(x) for x in xs])
    np.testing.assert_allclose(z[:, :2].mean(0), 0, atol=1e-6)
    np.testing.assert_allclose(z[:, :2].std(0), 1, atol=1e-5)
    assert np.all(z[:, 2] == 0) and stats.std[2] == 1.0
    np.testing.assert_allclose(stats.invert(stats.apply(xs[0])), xs[0], atol=1e-5)
    again = NormStats.from_dict(stats.to_dict())
    np.testing.assert_array_equal(again.mean, stats.mean)


def test_checkpoint_round_trip(tmp_path, data):
    _, _, vx, _, x_stats, y_stats = data
    model = build_model("FBF", 4, 8, 3, seed=4)
    meta = {
        "input_stats": x_stats,
        "code_stats": y_stats,
        "features": {"kind": "acoustic", "fps": 60.0},
        "lr": 0.01,
        "n_shape": 2,
    }
    path = tmp_path / "sub" / "net.pt"
    save_checkpoint(path, model, meta)
    loaded, got = load_checkpoint(path)
    assert (got["arch"], got["n_in"], got["width"], got["n_out"]) == ("FBF", 4, 8, 3)
    assert code_split(got, "net.pt") == (2, 1)
    assert got["features"] == {"kind": "acoustic", "fps": 60.0}
    np.testing.assert_array_equal(got["input_stats"].mean, x_stats.mean)
    np.testing.assert_array_equal(got["code_stats"].std, y_stats.std)
    for a, b in zip(predict(model, vx), predict(loaded, vx), strict=True):
        np.testing.assert_array_equal(a, b)
    assert list(tmp_path.joinpath("sub").iterdir()) == [path]  # no temp file left
    # The checkpoint alone maps raw features to codes in code units.
    raw = [x_stats.invert(x) for x in vx[:2]]
    codes = predict_codes(loaded, raw, got["input_stats"], got["code_stats"])
    direct = predict(model, vx[:2])
    for c, d in zip(codes, direct, strict=True):
        np.testing.assert_allclose(c, y_stats.invert(d), rtol=1e-4, atol=1e-5)


def test_bad_checkpoints_give_input_error(tmp_path, data):
    *_, x_stats, y_stats = data
    with pytest.raises(InputError, match="no such file"):
        load_checkpoint(tmp_path / "missing.pt")
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"this is not a checkpoint" * 10)
    with pytest.raises(InputError, match="corrupt"):
        load_checkpoint(junk)

    model = build_model("FBF", 4, 8, 3)
    good = tmp_path / "good.pt"
    save_checkpoint(good, model, {"input_stats": x_stats, "code_stats": y_stats, "n_shape": 1})
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(good.read_bytes()[:200])
    with pytest.raises(InputError, match="corrupt"):
        load_checkpoint(truncated)

    payload = torch.load(good, weights_only=True)
    assert payload["version"] == 1
    old_key = {k: v for k, v in payload.items() if k != "version"} | {"format_version": 1}
    torch.save(old_key, tmp_path / "old_key.pt")  # checkpoints written before the key's rename
    assert load_checkpoint(tmp_path / "old_key.pt")[1]["arch"] == "FBF"
    payload["version"] = 99
    torch.save(payload, tmp_path / "future.pt")
    with pytest.raises(InputError, match="version"):
        load_checkpoint(tmp_path / "future.pt")

    payload = torch.load(good, weights_only=True)
    payload["meta"]["width"] = 10  # weights no longer fit
    torch.save(payload, tmp_path / "mismatch.pt")
    with pytest.raises(InputError, match="incompatible"):
        load_checkpoint(tmp_path / "mismatch.pt")

    torch.save({"something": 1}, tmp_path / "other.pt")
    with pytest.raises(InputError, match="not a talkinghead"):
        load_checkpoint(tmp_path / "other.pt")

    with pytest.raises(InputError, match="lacks"):
        save_checkpoint(tmp_path / "x.pt", model, {"input_stats": x_stats})


def test_checkpoint_records_the_code_split(tmp_path, data):
    """The code's shape/appearance split travels in the checkpoint's meta: required when
    saving, checked against the network's width, and an old checkpoint without it loads but
    refuses to say its split."""
    *_, x_stats, y_stats = data
    model = build_model("FBF", 4, 8, 3)
    meta = {"input_stats": x_stats, "code_stats": y_stats}
    with pytest.raises(InputError, match=r"lacks \['n_shape'\]"):
        save_checkpoint(tmp_path / "x.pt", model, meta)
    for bad in (0, 3, 2.5, True):
        with pytest.raises(InputError, match="n_shape"):
            save_checkpoint(tmp_path / "x.pt", model, meta | {"n_shape": bad})
    assert not (tmp_path / "x.pt").exists()
    save_checkpoint(tmp_path / "net.pt", model, meta | {"n_shape": 1})
    assert code_split(load_checkpoint(tmp_path / "net.pt")[1], "net.pt") == (1, 2)
    payload = torch.load(tmp_path / "net.pt", weights_only=True)
    payload["meta"]["n_shape"] = 5  # more shape components than the network has outputs
    torch.save(payload, tmp_path / "tampered.pt")
    with pytest.raises(InputError, match="tampered.pt: n_shape=5 does not split 3-dim"):
        load_checkpoint(tmp_path / "tampered.pt")
    del payload["meta"]["n_shape"]  # a checkpoint trained before issue 29
    torch.save(payload, tmp_path / "old.pt")
    old_meta = load_checkpoint(tmp_path / "old.pt")[1]
    with pytest.raises(InputError, match="old.pt: .*shape/appearance split.*train it again"):
        code_split(old_meta, "old.pt")


def test_code_width_is_the_codes_second_dimension():
    assert code_width([np.zeros((5, 16)), np.zeros((2, 16))]) == 16
    assert code_width([np.zeros((5, 6))]) == 6
    for bad in ([], [np.zeros((5, 16)), np.zeros((5, 12))], [np.zeros(5)]):
        with pytest.raises(InputError, match="one width"):
            code_width(bad)


def test_history_tsv_and_plot(tmp_path, data):
    tx, ty, vx, vy, *_ = data
    model = build_model("FBF", 4, 8, 3, seed=0)
    result = train(model, tx, ty, vx, vy, TrainConfig(lr=0.01, max_epochs=3, patience=3))
    path = tmp_path / "history.tsv"
    write_history_tsv(path, result.history)
    with open(path) as f:
        rows = list(csv.DictReader(f, delimiter="\t"))
    assert [int(r["epoch"]) for r in rows] == [0, 1, 2, 3]
    assert float(rows[2]["val_loss"]) == pytest.approx(result.history[2]["val_loss"], rel=1e-6)
    fig = plot_history({"lr 0.01": result.history, "again": result.history}, title="t")
    assert len(fig.axes[0].lines) == 4


def test_train_refuses_bad_data(data):
    tx, ty, vx, vy, *_ = data
    model = build_model("FBF", 4, 8, 3)
    with pytest.raises(InputError):
        train(model, tx[:3], ty[:2], vx, vy)
    with pytest.raises(InputError):
        train(model, [np.zeros((5, 4), np.float32)], [np.zeros((6, 3), np.float32)], vx, vy)
    with pytest.raises(InputError):
        train(build_model("FBF", 5, 8, 3), tx, ty, vx, vy)
    with pytest.raises(InputError):
        TrainConfig(batching="sorted")
