"""CORR (paper 4.3) and companions."""

import numpy as np
import pytest

from talkinghead.errors import InputError
from talkinghead.metrics import (
    bootstrap_ci,
    corr_frame,
    corr_time,
    crossed_bootstrap,
    crossed_bootstrap_ci,
    per_clip_scores,
    rmse,
)


def clips(seed, n=6, dims=16):
    rng = np.random.default_rng(seed)
    return [rng.normal(size=(int(rng.integers(40, 120)), dims)) for _ in range(n)]


def noisy_copy(xs, noise, seed):
    rng = np.random.default_rng(seed)
    return [x + noise * rng.normal(size=x.shape) for x in xs]


def direct_corr_frame(pred, true):
    per_clip = []
    for p, t in zip(pred, true, strict=True):
        per_clip.append(np.mean([np.corrcoef(p[d], t[d])[0, 1] for d in range(len(p))]))
    return np.mean(per_clip)


def direct_corr_time(pred, true):
    per_clip = []
    for p, t in zip(pred, true, strict=True):
        per_clip.append(np.mean([np.corrcoef(p[:, k], t[:, k])[0, 1] for k in range(p.shape[1])]))
    return np.mean(per_clip)


def test_identical_sequences_score_one():
    xs = clips(0)
    assert corr_frame(xs, xs) == pytest.approx(1.0)
    assert corr_frame(xs, xs, centred=False) == pytest.approx(1.0)
    assert corr_time(xs, xs) == pytest.approx(1.0)
    assert rmse(xs, xs) == 0.0


def test_independent_noise_scores_about_zero():
    a = clips(1, n=20)
    rng = np.random.default_rng(2)
    b = [rng.normal(size=x.shape) for x in a]
    assert abs(corr_frame(a, b)) < 0.03
    assert abs(corr_time(a, b)) < 0.03
    assert rmse(a, b) == pytest.approx(np.sqrt(2), rel=0.05)


@pytest.mark.parametrize("noise", [0.5, 1.0, 3.0])
def test_agrees_with_direct_numpy(noise):
    true = clips(3)
    pred = noisy_copy(true, noise, seed=4)
    assert corr_frame(pred, true) == pytest.approx(direct_corr_frame(pred, true), abs=1e-12)
    assert corr_time(pred, true) == pytest.approx(direct_corr_time(pred, true), abs=1e-12)
    sq = np.concatenate([((p - t) ** 2).ravel() for p, t in zip(pred, true, strict=True)])
    assert rmse(pred, true) == pytest.approx(np.sqrt(sq.mean()))
    # More noise, lower correlation.
    assert 0.0 < corr_frame(pred, true) < 1.0


def test_cosine_differs_from_pearson_on_offset_codes():
    true = [x + 5.0 for x in clips(5)]
    pred = noisy_copy(true, 1.0, seed=6)
    cos = corr_frame(pred, true, centred=False)
    pearson = corr_frame(pred, true)
    p, t = pred[0][0], true[0][0]
    first_frame_cos = p @ t / np.linalg.norm(p) / np.linalg.norm(t)
    one_frame = corr_frame([pred[0][:1]], [true[0][:1]], centred=False)
    assert one_frame == pytest.approx(first_frame_cos)
    assert cos > pearson  # the shared offset inflates the uncentred score


def test_frame_correlation_ignores_per_frame_scale_and_offset():
    true = clips(7)
    rng = np.random.default_rng(8)
    pred = [t * rng.uniform(0.5, 3, size=(len(t), 1)) + rng.normal(size=(len(t), 1)) for t in true]
    assert corr_frame(pred, true) == pytest.approx(1.0)
    assert corr_frame([-p for p in pred], true) == pytest.approx(-1.0)


def test_constant_vectors_give_zero_not_nan():
    true = clips(9, n=2)
    constant = [np.full_like(t, 0.3) for t in true]
    assert corr_frame(constant, true) == 0.0
    assert corr_time(constant, true) == 0.0
    assert corr_frame(constant, constant) == 0.0
    # One constant frame among ordinary ones counts as 0 in its clip's mean.
    pred = [t.copy() for t in true]
    pred[0][0] = 1.0
    expected = ((len(true[0]) - 1) / len(true[0]) + 1.0) / 2
    assert corr_frame(pred, true) == pytest.approx(expected)


def test_mean_std_option_equals_standardising_first():
    rng = np.random.default_rng(10)
    mean, std = rng.normal(size=16), rng.uniform(0.1, 5, size=16)
    true = [x * std + mean for x in clips(11)]
    pred = noisy_copy(true, 0.5, seed=12)
    z = lambda xs: [(x - mean) / std for x in xs]  # noqa: E731
    assert corr_frame(pred, true, mean=mean, std=std) == pytest.approx(corr_frame(z(pred), z(true)))
    assert rmse(pred, true, mean=mean, std=std) == pytest.approx(rmse(z(pred), z(true)))
    assert corr_frame(pred, true) != pytest.approx(corr_frame(z(pred), z(true)))


def test_per_clip_scores_average_to_the_totals():
    true = clips(13)
    pred = noisy_copy(true, 1.0, seed=14)
    scores = per_clip_scores(pred, true)
    assert list(scores["n_frames"]) == [len(t) for t in true]
    assert scores["corr_frame"].mean() == pytest.approx(corr_frame(pred, true))
    assert scores["corr_cosine"].mean() == pytest.approx(corr_frame(pred, true, centred=False))
    assert scores["corr_time"].mean() == pytest.approx(corr_time(pred, true))
    assert scores["rmse"][2] == pytest.approx(rmse(pred[2:3], true[2:3]))


def test_bootstrap_ci():
    values = np.random.default_rng(15).normal(0.4, 0.1, size=30)
    low, high = bootstrap_ci(values, n_boot=2000, seed=1)
    assert low < values.mean() < high
    # About mean +- 1.96 standard errors.
    se = values.std(ddof=1) / np.sqrt(len(values))
    assert high - low == pytest.approx(2 * 1.96 * se, rel=0.2)
    assert bootstrap_ci(values, n_boot=2000, seed=1) == (low, high)
    narrow = bootstrap_ci(values, n_boot=2000, seed=1, ci=0.5)
    assert low < narrow[0] < narrow[1] < high
    assert bootstrap_ci([0.2, 0.2, 0.2]) == pytest.approx((0.2, 0.2))


BAD_INPUTS = [
    ("clip counts differ", lambda xs: corr_frame(xs, xs[:1]), "equally many .* got 2 and 1"),
    ("clip lengths differ", lambda xs: corr_frame([xs[0]], [xs[1]]), "clip 0: .* same .* shape"),
    (
        "NaN codes",
        lambda xs: rmse([np.full((3, 16), np.nan)], [np.zeros((3, 16))]),
        "clip 0: NaN or infinite",
    ),
    ("no scores", lambda xs: bootstrap_ci([]), "bootstrap_ci: need a non-empty"),
]


@pytest.mark.parametrize(
    "call, message", [c[1:] for c in BAD_INPUTS], ids=[c[0] for c in BAD_INPUTS]
)
def test_bad_inputs(call, message):
    with pytest.raises(InputError, match=message):
        call(clips(16, n=2))


def test_per_dimension_and_half_scores_agree_with_direct_numpy():
    true = clips(21, n=3)
    pred = noisy_copy(true, 1.0, seed=22)
    halves = {"shape": slice(0, 8), "appearance": slice(8, 16)}
    scores = per_clip_scores(pred, true, groups=halves)
    for i, (p, t) in enumerate(zip(pred, true, strict=True)):
        direct = [np.corrcoef(p[:, k], t[:, k])[0, 1] for k in range(16)]
        np.testing.assert_allclose(scores["corr_time_dims"][i], direct, atol=1e-12)
        assert scores["corr_time_shape"][i] == pytest.approx(np.mean(direct[:8]))
        assert scores["corr_frame_appearance"][i] == pytest.approx(
            direct_corr_frame([p[:, 8:]], [t[:, 8:]])
        )


def test_crossed_bootstrap_matches_a_direct_loop():
    values = np.random.default_rng(23).normal(0.5, 0.1, size=(3, 6))
    means = crossed_bootstrap(values, n_boot=300, seed=4)
    rng = np.random.default_rng(4)
    rows = rng.integers(0, 3, size=(300, 3))
    cols = rng.integers(0, 6, size=(300, 6))
    direct = [values[np.ix_(rows[b], cols[b])].mean() for b in range(300)]
    np.testing.assert_allclose(means, direct, atol=1e-12)
    low, high = crossed_bootstrap_ci(values, n_boot=300, seed=4)
    assert (low, high) == pytest.approx(tuple(np.quantile(direct, [0.025, 0.975])))
    assert low < values.mean() < high
    # A spread over seeds widens the interval beyond the clips' alone.
    shifted = values + np.array([[-0.2], [0.0], [0.2]])
    wide = crossed_bootstrap_ci(shifted, n_boot=300, seed=4)
    assert wide[1] - wide[0] > high - low
    with pytest.raises(InputError):
        crossed_bootstrap(np.zeros(5))
