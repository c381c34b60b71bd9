"""Per-emotion voice profiles (talkinghead.voice_profile) on constructed features."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from talkinghead.errors import InputError
from talkinghead.voice_profile import clip_voice, corpus_profile, voice_profile


def _features(f0_hz: np.ndarray, log_energy: float) -> np.ndarray:
    feats = np.zeros((len(f0_hz), 40))
    feats[:, 12] = log_energy
    feats[:, 39] = f0_hz
    return feats


def test_clip_measures_match_their_definitions():
    f0 = np.r_[np.zeros(5), np.linspace(100, 200, 50), np.zeros(5)]
    labels = [(0.0, 0.1, "pau"), (0.1, 0.3, "b"), (0.3, 0.6, "aa"), (0.6, 1.0, "pau")]
    out = clip_voice(_features(f0, 10.0), labels)
    st = 12 * np.log2(np.linspace(100, 200, 50) / 100)
    assert out["f0_st"] == pytest.approx(np.median(st))
    assert out["f0_range_st"] == pytest.approx(np.percentile(st, 90) - np.percentile(st, 10))
    assert out["loudness_db"] == pytest.approx(10.0 * 10 / np.log(10))
    assert out["rate_phones_s"] == pytest.approx(2 / 0.5)


def test_profile_against_neutral_and_directions():
    per_clip = pd.DataFrame({
        "emotion": ["neutral", "neutral", "anger", "anger", "sadness"],
        "f0_st": [0.0, 2.0, 5.0, 7.0, -1.0],
        "f0_range_st": [3.0, 3.0, 2.0, 2.0, 1.0],
        "loudness_db": [60.0, 60.0, 66.0, 66.0, 55.0],
        "rate_phones_s": [10.0, 12.0, 12.0, 12.0, 12.0],
    })  # fmt: skip
    table = voice_profile(per_clip).set_index("emotion")
    assert list(table.index) == ["neutral", "anger", "sadness"]
    assert table.loc["anger", "f0_st_vs_neutral"] == pytest.approx(5.0)
    assert table.loc["anger", "f0_st_holds"] == "yes"
    assert table.loc["anger", "f0_range_st_holds"] == "no"  # narrower than neutral here
    assert table.loc["sadness", "rate_phones_s_holds"] == "no"  # faster than neutral (11)
    assert table.loc["sadness", "loudness_db_holds"] == "yes"
    assert table.loc["neutral", "f0_st_expected"] == ""
    assert table.loc["anger", "f0_st_sd"] == pytest.approx(np.std([5.0, 7.0], ddof=1))


def test_bad_input_names_the_clip():
    labels = {"a1": [(0.0, 1.0, "aa")]}
    with pytest.raises(InputError, match="a1: .*voiced"):
        corpus_profile({"a1": _features(np.zeros(10), 1.0)}, labels, {"a1": "anger"})
    with pytest.raises(InputError, match="neutral"):
        voice_profile(pd.DataFrame({"emotion": ["anger"], "f0_st": [1.0], "f0_range_st": [1.0],
                                    "loudness_db": [1.0], "rate_phones_s": [1.0]}))  # fmt: skip
