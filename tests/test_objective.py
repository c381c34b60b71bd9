"""Objective stand-ins on constructed signals whose answers are known."""

from __future__ import annotations

import numpy as np
import pytest

from talkinghead import objective as ob
from talkinghead.errors import InputError
from talkinghead.landmarks import interocular_distance, mouth_opening
from talkinghead.savee import EMOTION_CODES


def _smooth_noise(rng: np.random.Generator, n: int, width: int = 7) -> np.ndarray:
    kernel = np.hanning(width + 2)[1:-1]
    x = np.convolve(rng.standard_normal(n + 4 * width), kernel / kernel.sum(), mode="same")
    return x[2 * width : 2 * width + n]


def _delayed(x_long: np.ndarray, n: int, delay: int, start: int = 20) -> np.ndarray:
    """``y[t] = x[t - delay]`` cut from a longer signal (no wrap-around)."""
    return x_long[start - delay : start - delay + n]


def _shapes_with_opening(opening: np.ndarray, seed: int = 0) -> np.ndarray:
    """(F, 68, 2) shapes: a fixed face, outer eye corners 24 px apart, given inner-lip gap."""
    rng = np.random.default_rng(seed)
    base = rng.uniform(10, 50, size=(68, 2))
    base[36], base[45] = (20.0, 30.0), (44.0, 30.0)
    base[[61, 62, 63], 1] = 40.0
    shapes = np.repeat(base[None], len(opening), axis=0)
    shapes[:, [65, 66, 67], 1] = 40.0 + np.asarray(opening)[:, None]
    return shapes


def test_lag_of_shifted_signal():
    rng = np.random.default_rng(1)
    long = _smooth_noise(rng, 300)
    ref = _delayed(long, 200, 0)
    for delay in (3, -2, 0):
        sig = _delayed(long, 200, delay)
        lag, peak = ob.peak_lag(*ob.lagged_correlation(ref, sig, 8))
        assert lag == delay
        assert peak == pytest.approx(1.0)
    lags, corr = ob.lagged_correlation(ref, _delayed(long, 200, 3), 8)
    assert list(lags) == list(range(-8, 9))
    assert np.argmax(corr) == 8 + 3
    assert corr[8] < 0.99  # lag 0 is not the best


def test_lag_degenerate_inputs():
    lags, corr = ob.lagged_correlation(np.ones(50), np.arange(50.0), 3)
    assert np.all(np.isnan(corr))
    assert np.isnan(ob.peak_lag(*ob.lagged_correlation(np.ones(50), np.arange(50.0), 10))[0])
    with pytest.raises(InputError, match="lengths differ"):
        ob.lagged_correlation(np.zeros(10), np.zeros(11), 2)


def test_mouth_loudness_correlation():
    rng = np.random.default_rng(2)
    energy = _smooth_noise(rng, 120)
    assert ob.mouth_loudness_correlation(2 * energy + 1, energy) == pytest.approx(1.0)
    assert ob.mouth_loudness_correlation(-energy, energy) == pytest.approx(-1.0)
    other = _smooth_noise(np.random.default_rng(99), 120)
    ref = np.corrcoef(other, energy)[0, 1]
    assert ob.mouth_loudness_correlation(other, energy) == pytest.approx(ref)


def test_mouth_landmark_distance():
    opening = np.abs(_smooth_noise(np.random.default_rng(3), 40)) * 5
    true = _shapes_with_opening(opening)
    assert np.allclose(interocular_distance(true), 24.0)
    pred = true.copy()
    pred[:, 48:68] += (3.0, 4.0)  # 5 px
    pred[:, :17] += 10.0  # the jaw does not count
    assert ob.mouth_landmark_distance(pred, true) == pytest.approx(5.0 / 24.0)
    assert ob.mouth_landmark_distance(true, true) == 0.0
    with pytest.raises(InputError, match="shapes differ"):
        ob.mouth_landmark_distance(pred[:-1], true)


def test_motion_variance_ratio():
    rng = np.random.default_rng(4)
    codes = rng.standard_normal((200, 6)).cumsum(axis=0) * 0.1 + rng.standard_normal((200, 6))
    kernel = np.ones(9) / 9
    smooth = np.stack(
        [np.convolve(np.pad(c, 4, mode="edge"), kernel, "valid") for c in codes.T], axis=1
    )
    assert ob.motion_variance_ratio(smooth, codes) < 0.8
    assert ob.motion_variance_ratio(codes, codes) == pytest.approx(1.0)
    assert ob.motion_variance_ratio(codes + 5.0, codes) == pytest.approx(1.0)
    assert ob.motion_variance_ratio(2 * codes, codes) == pytest.approx(4.0)
    shapes = rng.standard_normal((30, 68, 2))
    assert ob.motion_variance_ratio(0.5 * shapes, shapes) == pytest.approx(0.25)


def _class_clips(rng, n_per_class, classes, frames=60, dims=4, spread_only=False):
    """Codes whose class shows in the mean (or, with ``spread_only``, in the std)."""
    clips, labels = {}, {}
    for k, code in enumerate(classes):
        for j in range(n_per_class):
            if spread_only:
                x = rng.standard_normal((frames, dims)) * (0.5 + 1.5 * k)
            else:
                centre = np.zeros(dims)
                centre[k % dims] = 6.0 * (1 + k // dims)
                x = centre + rng.standard_normal((frames, dims))
            name = f"{code}{j + 1}"
            clips[name], labels[name] = x, code
    return clips, labels


def test_clip_features():
    codes = np.array([[1.0, 10.0], [3.0, 10.0], [5.0, 16.0]])
    f = ob.clip_features(codes)
    assert f.tolist() == pytest.approx([3.0, 12.0, np.std([1, 3, 5]), np.std([10, 10, 16])])
    with pytest.raises(InputError, match="frames>=2"):
        ob.clip_features(np.zeros((1, 3)))


def test_classifier_separates_separated_classes():
    rng = np.random.default_rng(5)
    train, train_lab = _class_clips(rng, 8, EMOTION_CODES)
    test, test_lab = _class_clips(rng, 4, EMOTION_CODES)
    clf = ob.train_emotion_classifier(train, train_lab)
    assert clf.classes == EMOTION_CODES
    pred = ob.predict_emotions(clf, test)
    assert pred == test_lab
    # Chance-level input (every clip the same noise level, no offset) is not separable.
    noise = {f"x{i}": rng.standard_normal((60, 4)) for i in range(70)}
    guess = ob.predict_emotions(clf, noise)
    assert len(set(guess.values())) <= 3


def test_classifier_uses_spread_features():
    rng = np.random.default_rng(6)
    classes = ("a", "n", "sa")
    train, train_lab = _class_clips(rng, 6, classes, spread_only=True)
    test, test_lab = _class_clips(rng, 5, classes, spread_only=True)
    clf = ob.train_emotion_classifier(train, train_lab)
    pred = ob.predict_emotions(clf, test)
    assert np.mean([pred[c] == test_lab[c] for c in test]) >= 0.9


def test_emotion_confusion_and_classifier():
    cm = ob.emotion_confusion(["a", "a", "h", "n"], ["a", "h", "h", "a"])
    assert cm.sum() == 4 and np.trace(cm) == 2
    i = {c: k for k, c in enumerate(EMOTION_CODES)}
    assert cm[i["a"], i["h"]] == 1 and cm[i["n"], i["a"]] == 1
    with pytest.raises(InputError, match="not in"):
        ob.emotion_confusion(["zz"], ["a"])
    rng = np.random.default_rng(7)
    train, lab = _class_clips(rng, 6, ("a", "h"))
    clf = ob.train_emotion_classifier(train, lab)
    test, tlab = _class_clips(rng, 3, ("a", "h"))
    swapped = {c: test[c.replace("a", "H").replace("h", "a").replace("H", "h")] for c in test}
    for clips, right in ((test, 3), (swapped, 0)):
        pred = ob.predict_emotions(clf, clips)
        cm = ob.emotion_confusion([tlab[c] for c in sorted(pred)], [pred[c] for c in sorted(pred)])
        assert np.trace(cm) == 2 * right and cm.sum() == 6
    assert cm[i["a"], i["h"]] == 3


def _three_methods(rng, clips_lab, frames=150):
    """Original; proposed = original 2 frames late; phoneme = smoothed and flattened codes."""
    codes = {"original": {}, "proposed": {}, "phoneme": {}}
    shapes = {"original": {}, "proposed": {}, "phoneme": {}}
    energy = {}
    offsets = {"a": 4.0, "h": -4.0}
    for clip, emo in clips_lab.items():
        long = np.abs(_smooth_noise(rng, frames + 40)) * 8
        open_orig = _delayed(long, frames, 0)
        energy[clip] = _delayed(long, frames, -1)  # the voice leads the mouth by 1 frame
        open_prop = _delayed(long, frames, 2)
        kernel = np.ones(11) / 11
        open_phon = np.convolve(np.pad(open_orig, 5, mode="edge"), kernel, "valid")
        base = np.stack([open_orig, np.full(frames, offsets[emo])], axis=1)
        base = base + 0.3 * rng.standard_normal((frames, 2))
        codes["original"][clip] = base
        codes["proposed"][clip] = np.stack([open_prop, base[:, 1]], axis=1)
        codes["phoneme"][clip] = np.stack([open_phon, np.zeros(frames)], axis=1)
        for m, o in (("original", open_orig), ("proposed", open_prop), ("phoneme", open_phon)):
            shapes[m][clip] = _shapes_with_opening(o)
    return codes, shapes, energy


def test_objective_table():
    rng = np.random.default_rng(8)
    lab = {f"{e}{i}": e for e in ("a", "h") for i in range(1, 5)}
    codes, shapes, energy = _three_methods(rng, lab)
    train_codes, _, _ = _three_methods(
        rng, {f"{e}{i}": e for e in ("a", "h") for i in range(5, 11)}
    )
    train_lab = {f"{e}{i}": e for e in ("a", "h") for i in range(5, 11)}
    clf = ob.train_emotion_classifier(train_codes["original"], train_lab)
    table = ob.objective_table(
        {"proposed": codes["proposed"], "original": codes["original"], "phoneme": codes["phoneme"]},
        shapes,
        energy,
        lab,
        classifier=clf,
        fps=60.0,
        max_lag=6,
    )
    assert list(table.index) == ["original", "proposed", "phoneme"]
    assert list(table.columns) == ob.COLUMNS
    assert "not human" in table.attrs["note"]
    assert (table["n_clips"] == 8).all()
    orig, prop, phon = (table.loc[m] for m in ("original", "proposed", "phoneme"))
    for col in ("lag_vs_original_frames", "mouth_distance_iod", "code_variance_ratio"):
        assert np.isnan(orig[col])
    assert prop["lag_vs_original_frames"] == 2
    assert prop["lag_vs_original_ms"] == pytest.approx(2000 / 60)
    assert prop["peak_corr_vs_original"] == pytest.approx(1.0)
    assert abs(phon["lag_vs_original_frames"]) <= 2  # a centred smoothing: no real delay
    assert phon["peak_corr_vs_original"] < 0.99
    assert orig["lag_vs_energy_frames"] == 1
    assert prop["lag_vs_energy_frames"] == 3
    assert orig["emotion_accuracy"] == 1.0 and prop["emotion_accuracy"] == 1.0
    assert phon["emotion_accuracy"] == 0.5  # every clip gets the same answer
    assert phon["landmark_variance_ratio"] < 0.9 and phon["code_variance_ratio"] < 0.6
    assert prop["landmark_variance_ratio"] == pytest.approx(1.0, abs=0.25)
    # Mouth distance: the mean inner-lip gap difference over the 3 moved points of 20, per iod.
    gaps = {
        c: np.abs(mouth_opening(shapes["proposed"][c]) - mouth_opening(shapes["original"][c]))
        for c in lab
    }
    expect = np.mean([np.mean(g) * 3 / 20 / 24 for g in gaps.values()])
    assert prop["mouth_distance_iod"] == pytest.approx(expect)
    assert orig["mouth_energy_corr"] > phon["mouth_energy_corr"] > 0.3
    no_clf = ob.objective_table(codes, shapes, energy, lab)
    assert no_clf["emotion_accuracy"].isna().all()


def test_objective_table_checks_inputs():
    rng = np.random.default_rng(9)
    lab = {"a1": "a", "h1": "h"}
    codes, shapes, energy = _three_methods(rng, lab)
    with pytest.raises(InputError, match="reference method 'truth'"):
        ob.objective_table(codes, shapes, energy, lab, reference="truth")
    partial = dict(codes, phoneme={"a1": codes["phoneme"]["a1"]})
    with pytest.raises(InputError, match="codes of 'phoneme' do not cover.*h1"):
        ob.objective_table(partial, shapes, energy, lab)
    short = dict(energy, a1=energy["a1"][:-3])
    with pytest.raises(InputError, match="energy frames"):
        ob.objective_table(codes, shapes, short, lab)
