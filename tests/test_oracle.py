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


# ------------------------------------------------------------ the driver-by-driver account


def test_recovered_shares_find_known_gains():
    """A prediction made of known fractions of each driver (plus noise) gets those back,
    however the drivers correlate."""
    rng = np.random.default_rng(0)
    n, d = 3000, 5
    a = rng.standard_normal((n, d))
    b = 0.6 * a + 0.8 * rng.standard_normal((n, d)) * np.arange(1, d + 1)  # correlated with a
    c = rng.standard_normal((n, d)) * 2
    prediction = 0.25 * a + 1.0 * b + 0.0 * c + 0.1 * rng.standard_normal((n, d)) + 3.0
    shares = oracle.recovered_shares(prediction, {"a": a, "b": b, "c": c})
    assert shares["a"] == pytest.approx(0.25, abs=0.02)
    assert shares["b"] == pytest.approx(1.0, abs=0.02)
    assert shares["c"] == pytest.approx(0.0, abs=0.02)
    with pytest.raises(InputError, match="contributions"):
        oracle.recovered_shares(prediction[:10], {"a": a})


def test_switching_drivers_off_composes(corpora):
    """The account's two head drivers together are the budget's head_brow; every driver off
    leaves the face at rest; none off is the truth."""
    truth = next(iter(corpora["on"].values()))
    split = oracle.switched_off(truth, ["voice_head", "head_brow_events"])
    both = oracle.without(truth, "head_brow")
    np.testing.assert_allclose(split.head, both.head, atol=1e-9)
    np.testing.assert_array_equal(split.brow, both.brow)
    rest = oracle.switched_off(truth, oracle.ACCOUNT_DRIVERS)
    assert np.allclose(rest.head, rest.head[0]) and not rest.blink.any()
    np.testing.assert_allclose(rest.affect, 0.0, atol=1e-12)  # (voice + unheard, rounded)
    none = oracle.switched_off(truth, [])
    np.testing.assert_array_equal(none.head, oracle.truth_tracks(truth).head)
    with pytest.raises(InputError, match="driver 'lips'"):
        oracle.switched_off(truth, ["lips"])


def test_the_oracles_recover_what_they_are_given(corpora):
    """phones_label carries the phones and the label and none of the unheard affect or blinks;
    voice_all adds the voice's affect and head motion; the truth itself recovers everything."""
    truths = corpora["on"]
    clips = list(truths)
    codes = oracle.true_codes(truths, encode)
    predicted = oracle.oracle_codes(truths, encode, codes, clips)
    contributions = oracle.driver_contributions(truths, encode)
    rebuilt = {c: encode(oracle.rebuild_landmarks(truths[c])) for c in clips}
    account = oracle.driver_account(
        {
            "truth": rebuilt,
            "phones_label": predicted["phones_label"],
            "voice": predicted["voice_all"],
        },
        contributions,
        codes,
        clips,
    ).set_index(["predictor", "driver"])["recovered"]
    for driver in oracle.ACCOUNT_DRIVERS:  # the parts add up to the codes: all recovered
        assert account["truth", driver] == pytest.approx(1.0, abs=1e-6), driver
    assert account["phones_label", "phones"] > 0.8 and account["phones_label", "label"] > 0.8
    assert abs(account["phones_label", "unheard_affect"]) < 0.2
    assert abs(account["phones_label", "voice_head"]) < 0.2
    assert account["voice", "voice_head"] > 0.8 and account["voice", "voice_affect"] > 0.5
    figure = oracle.plot_account(
        account.rename("recovered").reset_index().assign(variance_share=0.1)
    )
    assert figure.axes
