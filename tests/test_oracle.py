"""The oracle budget of the synthetic corpus (talkinghead.oracle)."""

from __future__ import annotations

import numpy as np
import pytest

from talkinghead import oracle
from talkinghead.errors import InputError
from talkinghead.simulated import Couplings, clip_paths, generate_clip, plan_clip

TEXT = "Bob paints yellow boats."
SHORT = dict(lead_silence_s=0.15, trail_silence_s=0.15)
CLIPS = (("anger", 1), ("happiness", 1), ("neutral", 1), ("neutral", 2))


def encode(shapes: np.ndarray) -> np.ndarray:
    """A plain code for the tests: the landmarks with the frame's centroid removed."""
    shapes = np.asarray(shapes, dtype=float)
    return (shapes - shapes.mean(axis=1, keepdims=True)).reshape(len(shapes), -1)


def _corpus(root, couplings: Couplings) -> dict:
    truths = {}
    for emotion, number in CLIPS:
        plan = plan_clip(TEXT, emotion, number=number, couplings=couplings, **SHORT)
        generate_clip(root, plan, annotate_frames=0)
        truths[plan.clip_id] = dict(np.load(clip_paths(root, plan)["ground_truth"]))
    return truths


@pytest.fixture(scope="module")
def corpora(tmp_path_factory) -> dict:
    return {
        "off": _corpus(tmp_path_factory.mktemp("off"), Couplings.off()),
        "on": _corpus(tmp_path_factory.mktemp("on"), Couplings()),
    }


def _budget(truths: dict):
    clips = list(truths)
    return oracle.oracle_budget(truths, encode, clips, {"all": clips})


def test_voice_adds_nothing_when_every_coupling_is_off(corpora):
    truths = corpora["off"]
    codes = oracle.true_codes(truths, encode)
    predicted = oracle.oracle_codes(truths, encode, codes, list(truths))
    for clip in truths:
        np.testing.assert_array_equal(predicted["voice_all"][clip], predicted["phones_label"][clip])
    _, table = _budget(truths)
    row = table.set_index("oracle")
    for score in ("corr_frame", "corr_time"):
        assert row.loc["voice_all", score] == row.loc["phones_label", score]


def test_voice_adds_to_the_labels_when_coupled(corpora):
    shares, table = _budget(corpora["on"])
    row = table.set_index("oracle")
    assert row.loc["voice_all", "corr_time"] > row.loc["phones_label", "corr_time"]
    share = shares.set_index("driver")["share"]
    assert share["voice_affect"] > 0 and share["head_brow"] > 0
    # with the couplings off the voice-visible affect is gone from the face
    off = _budget(corpora["off"])[0].set_index("driver")["share"]
    assert off["voice_affect"] == 0.0


def test_nothing_switched_off_rebuilds_the_truth(corpora):
    from talkinghead.simulated import rebuild_landmarks

    for truth in corpora["on"].values():
        np.testing.assert_allclose(rebuild_landmarks(truth), truth["landmarks"], atol=1e-3)


def test_shares_and_ceilings_are_in_range(corpora):
    shares, table = _budget(corpora["on"])
    assert list(shares["driver"]) == [*oracle.DRIVERS, "sum"]
    assert ((shares["share"] >= 0) & (shares["share"] < 2)).all()
    assert shares.set_index("driver").loc["phones", "share"] > 0.05
    assert set(table["oracle"]) == set(oracle.ORACLES)
    scores = table[["corr_frame", "corr_time"]].to_numpy()
    assert np.all((scores >= -1) & (scores <= 1))


def test_bad_input_is_named(corpora):
    truth = dict(next(iter(corpora["on"].values())))
    with pytest.raises(InputError, match="driver"):
        oracle.without(truth, "eyebrows")
    del truth["head_label"]
    with pytest.raises(InputError, match="head_label"):
        oracle.without(truth, "label")
    with pytest.raises(InputError, match="no ground truth"):
        oracle.oracle_budget({}, encode, [], {})


def test_budget_clips_and_given_codes_give_the_same_budget(corpora):
    truths = corpora["on"]
    split = {"a1": "train", "h1": "train", "n1": "test", "n2": "val"}
    train, sets = oracle.budget_clips(list(truths), split)
    assert train == ["a1", "h1"] and sets == {"test": ["n1"], "all": list(truths)}
    shares, ceilings = oracle.oracle_budget(truths, encode, train, sets)
    codes = oracle.true_codes(truths, encode)
    again = oracle.oracle_budget(truths, encode, train, sets, codes=codes)
    assert shares.equals(again[0]) and ceilings.equals(again[1])
