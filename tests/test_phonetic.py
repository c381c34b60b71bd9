"""Phoneme + emotion input (paper 4.1.2): label files, phone set, the 3I+3+J layout."""

import numpy as np
import pytest

from talkinghead import phonetic as P
from talkinghead.errors import InputError
from talkinghead.frames import frame_times

LABELS = [
    (0.0, 0.1, "sil"),
    (0.1, 0.15, "dh"),
    (0.15, 0.2, "ax"),
    (0.2, 0.5, "k"),
    (0.5, 0.6, "sil"),
]
PHONES = ["ax", "dh", "k", "sil"]


def test_lab_round_trip_and_units(tmp_path):
    path = tmp_path / "a01.lab"
    P.write_lab(path, LABELS)
    first = path.read_text().splitlines()[1]
    assert first == "1000000 1500000 dh"  # 100 ns units
    back = P.read_lab(path)
    assert [p for *_, p in back] == [p for *_, p in LABELS]
    np.testing.assert_allclose(
        [t for s, e, _ in back for t in (s, e)], [t for s, e, _ in LABELS for t in (s, e)]
    )


def test_read_lab_seconds_and_extra_columns(tmp_path):
    secs = tmp_path / "s.lab"
    secs.write_text("# comment\n0.0 0.25 sil\n0.25 0.5 aa -12.3 word\n\n///\n0 1 other\n")
    assert P.read_lab(secs) == [(0.0, 0.25, "sil"), (0.25, 0.5, "aa")]


@pytest.mark.parametrize(
    "name, text, message",
    [
        ("bad.lab", "0 100 sil\n100\n", "bad.lab:2"),
        ("back.lab", "0 5000000 sil\n6000000 4000000 aa\n", "back.lab"),
        ("nope.lab", None, "nope.lab"),
    ],
    ids=["a line without its end time", "a segment ending before it starts", "no such file"],
)
def test_read_lab_names_a_bad_file(tmp_path, name, text, message):
    if text is not None:
        (tmp_path / name).write_text(text)
    with pytest.raises(InputError, match=message):
        P.read_lab(tmp_path / name)


LONG_TG = """File type = "ooTextFile"
Object class = "TextGrid"

xmin = 0
xmax = 0.6
tiers? <exists>
size = 2
item []:
    item [1]:
        class = "IntervalTier"
        name = "words"
        xmin = 0
        xmax = 0.6
        intervals: size = 2
        intervals [1]:
            xmin = 0
            xmax = 0.1
            text = ""
        intervals [2]:
            xmin = 0.1
            xmax = 0.6
            text = "the 2nd ""cat"" x"
    item [2]:
        class = "IntervalTier"
        name = "phones"
        xmin = 0
        xmax = 0.6
        intervals: size = 3
        intervals [1]:
            xmin = 0
            xmax = 0.1
            text = ""
        intervals [2]:
            xmin = 0.1
            xmax = 0.35
            text = "k"
        intervals [3]:
            xmin = 0.35
            xmax = 0.6
            text = "ae"
"""

SHORT_TG = """File type = "ooTextFile"
Object class = "TextGrid"

0
0.6
<exists>
2
"TextTier"
"marks"
0
0.6
1
0.3
"peak"
"IntervalTier"
"phones"
0
0.6
2
0
0.25
"k"
0.25
0.6
"ae"
"""


def test_read_textgrid_long_short_and_utf16(tmp_path):
    long = tmp_path / "long.TextGrid"
    long.write_text(LONG_TG)
    assert P.read_textgrid(long) == [(0.0, 0.1, "sil"), (0.1, 0.35, "k"), (0.35, 0.6, "ae")]
    assert P.read_textgrid(long, empty=None) == [(0.1, 0.35, "k"), (0.35, 0.6, "ae")]
    assert P.read_textgrid(long, tier="words")[1][2] == 'the_2nd_"cat"_x'
    short = tmp_path / "short.TextGrid"
    short.write_bytes(SHORT_TG.encode("utf-16"))
    assert P.read_textgrid(short) == [(0.0, 0.25, "k"), (0.25, 0.6, "ae")]
    with pytest.raises(InputError, match="words"):
        P.read_textgrid(short, tier="words")


def test_phone_set_round_trip(tmp_path):
    ps = P.phone_set([LABELS, [(0, 1, "zh"), (1, 2, "aa")]])
    assert ps == sorted(ps) == ["aa", "ax", "dh", "k", "sil", "zh"]
    P.write_phone_set(tmp_path / "phones.txt", ps)
    assert P.read_phone_set(tmp_path / "phones.txt") == ps
    with pytest.raises(InputError):
        P.write_phone_set(tmp_path / "dup.txt", ["a", "a"])


def test_dimensions_and_names():
    assert P.phonetic_dim(46, 7) == 148
    phones = [f"p{i}" for i in range(46)]
    names = P.phonetic_feature_names(phones)
    assert len(names) == 148 and len(set(names)) == 148
    assert names[0] == "prev=p0" and names[46] == "cur=p0" and names[92] == "next=p0"
    assert names[138:141] == ["pos=first", "pos=last", "pos=other"]
    assert names[141:] == [f"emo={e}" for e in ("a", "d", "f", "h", "n", "sa", "su")]
    labels = [(i * 0.1, (i + 1) * 0.1, phones[i]) for i in range(46)]
    feats = P.phonetic_features(labels, frame_times(276, 60), phones, emotion_index=3)
    assert feats.shape == (276, 148) and feats.dtype == np.float32


def test_triphone_position_and_emotion_rows():
    times = frame_times(36, 60)  # 0.6 s
    feats = P.phonetic_features(LABELS, times, PHONES, emotion_index=5)
    n = len(PHONES)
    prev, cur, nxt = feats[:, :n], feats[:, n : 2 * n], feats[:, 2 * n : 3 * n]
    pos, emo = feats[:, 3 * n : 3 * n + 3], feats[:, 3 * n + 3 :]
    cur_name = [PHONES[i] for i in cur.argmax(1)]
    expected = [next(p for s, e, p in LABELS if s <= t < e) for t in times]
    assert cur_name == expected and np.all(cur.sum(1) == 1)
    # frame in "k" (0.2..0.5): prev ax, next sil
    k_rows = np.nonzero([c == "k" for c in cur_name])[0]
    assert len(k_rows) == 18
    assert np.all(prev[k_rows, PHONES.index("ax")] == 1) and np.all(
        nxt[k_rows, PHONES.index("sil")] == 1
    )
    # utterance edges: zero context by default
    assert np.all(prev[:6] == 0) and np.all(nxt[-6:] == 0)
    # position: first / last / other within each run
    assert pos[k_rows[0]].tolist() == [1, 0, 0]
    assert pos[k_rows[-1]].tolist() == [0, 1, 0]
    assert np.all(pos[k_rows[1:-1], 2] == 1)
    assert np.all(pos.sum(1) == 1)
    assert np.all(emo[:, 5] == 1) and np.all(emo.sum(1) == 1)
    with_edge = P.phonetic_features(LABELS, times, PHONES, 5, edge_phone="sil")
    assert np.all(with_edge[:6, PHONES.index("sil")] == 1)


def test_short_segments_frames_outside_and_errors():
    labels = [(0.0, 0.1, "sil"), (0.1, 0.105, "dh"), (0.105, 0.2, "ax"), (0.25, 0.3, "k")]
    times = np.array([0.05, 0.11, 0.15, 0.21, 0.24, 0.35])
    feats = P.phonetic_features(labels, times, PHONES, 0)
    n = len(PHONES)
    cur = [PHONES[i] for i in feats[:, n : 2 * n].argmax(1)]
    assert cur == ["sil", "ax", "ax", "ax", "k", "k"]  # gaps and the end go to the nearest segment
    # "dh" got no frame, but it is still the previous phone of "ax"
    assert feats[1, PHONES.index("dh")] == 1
    single = P.phonetic_features(labels, np.array([0.05]), PHONES, 0)
    assert single[0, 3 * n : 3 * n + 3].tolist() == [1, 0, 0]
    with pytest.raises(InputError, match="zz"):
        P.phonetic_features(labels + [(0.3, 0.4, "zz")], times, PHONES, 0)
    with pytest.raises(InputError, match="emotion"):
        P.phonetic_features(labels, times, PHONES, 7)


def test_read_labels_dispatch_and_excluded_marker(tmp_path):
    lab = tmp_path / "a01.lab"
    P.write_lab(lab, LABELS)
    assert [p for *_, p in P.read_labels(lab)] == [p for *_, p in LABELS]
    marker = tmp_path / "a02.lab"
    marker.write_text("# excluded: alignment failed\n")
    assert P.read_labels(marker) == []
    with pytest.raises(InputError, match="no labels"):
        P.read_lab(marker)
    tg = tmp_path / "a03.TextGrid"
    tg.write_text(LONG_TG)
    assert P.read_labels(tg)[1] == (0.1, 0.35, "k")
    with pytest.raises(InputError, match="a04.lab"):
        P.read_labels(tmp_path / "a04.lab")
