"""The AAM's accuracy measures (talkinghead.aam.accuracy) on small known cases."""

import numpy as np
import pytest

from talkinghead import aam
from talkinghead.errors import InputError
from talkinghead.metrics import corr_time


def _face(rng, n):
    base = rng.uniform(20, 80, size=(68, 2))
    base[36:42] += [-15, 0]  # left eye
    base[42:48] += [15, 0]  # right eye
    return base + rng.normal(0, 1, size=(n, 68, 2))


def test_reconstruction_rmse_in_grey_levels():
    a = np.zeros((2, 4, 4, 3), np.uint8)
    b = a.copy()
    b[0] = 10  # half the frames 10 grey levels off
    assert aam.reconstruction_rmse(b, a) == pytest.approx(np.sqrt(50.0))
    assert aam.reconstruction_rmse(a, a) == 0.0
    with pytest.raises(InputError, match="shapes"):
        aam.reconstruction_rmse(a[:1], a)


def test_fit_accuracy_is_the_landmark_error_and_the_code_correlation():
    rng = np.random.default_rng(4)
    truth = {"b1": _face(rng, 5), "a1": _face(rng, 3)}
    codes = {c: rng.normal(size=(len(t), 4)) for c, t in truth.items()}
    fits = {
        c: {"landmarks": truth[c] + 0.5, "codes": codes[c] + rng.normal(0, 0.1, codes[c].shape)}
        for c in truth
    }
    errors, corr = aam.fit_accuracy(fits, truth, codes)
    assert errors.shape == (8,)  # every frame, clips in the order of the fits
    first = aam.landmark_errors(fits["b1"]["landmarks"], truth["b1"])
    np.testing.assert_allclose(errors[:5], first)
    assert corr == corr_time([fits["a1"]["codes"], fits["b1"]["codes"]], [codes["a1"], codes["b1"]])
    assert 0.9 < corr < 1.0
