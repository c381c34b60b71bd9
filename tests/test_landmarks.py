"""Landmark ingest: .pts round trip and validation of every way a file can be wrong."""

import numpy as np
import pytest

from talkinghead import landmarks as lm
from talkinghead.errors import InputError


def face(offset=0.0):
    rng = np.random.default_rng(0)
    return rng.uniform(20, 40, size=(68, 2)) + offset


def test_pts_round_trip_is_one_based_on_disk(tmp_path):
    pts = face()
    path = tmp_path / "a.pts"
    lm.write_pts(path, pts)
    body = path.read_text().splitlines()
    assert body[:3] == ["version: 1", "n_points: 68", "{"]
    assert float(body[3].split()[0]) == pytest.approx(pts[0, 0] + 1, abs=1e-3)
    np.testing.assert_allclose(lm.read_pts(path), pts, atol=1e-3)


def test_pts_matches_menpo_importer(tmp_path):
    import menpo.io as mio

    pts = face()
    path = tmp_path / "b.pts"
    lm.write_pts(path, pts)
    menpo_points = mio.import_landmark_file(path)["PTS"].points  # (y, x), 0-based
    np.testing.assert_allclose(menpo_points[:, ::-1], pts, atol=1e-3)


def make_tree(tmp_path, files):
    for (clip, frame), pts in files.items():
        lm.write_pts(lm.annotation_path(tmp_path / "Landmarks", "DC", clip, frame), pts)
    return tmp_path / "Landmarks"


def test_ingest_reads_and_validates(tmp_path):
    folder = make_tree(tmp_path, {("a1", 3): face(), ("a1", 0): face(1), ("n2", 5): face(2)})
    keys, shapes = lm.ingest_annotations(folder, "DC", {"a1": (10, 60, 80), "n2": (6, 60, 80)})
    assert keys == [("a1", 0), ("a1", 3), ("n2", 5)]
    assert shapes.shape == (3, 68, 2)
    np.testing.assert_allclose(shapes[2], face(2), atol=1e-3)


@pytest.mark.parametrize(
    "pts, clips, message",
    [
        (face()[:60], {"a1": (10, 60, 80)}, "expected 68 points, got 60"),
        (np.where(np.arange(68)[:, None] == 7, np.nan, face()), {"a1": (10, 60, 80)}, "NaN"),
        (face(50), {"a1": (10, 60, 80)}, "outside the 80x60 frame"),
        (face(), {"h1": (10, 60, 80)}, "unknown clip 'a1'"),
        (face(), {"a1": (3, 60, 80)}, "frame 3 does not exist"),
    ],
)
def test_ingest_rejects_bad_files_by_name(tmp_path, pts, clips, message):
    folder = make_tree(tmp_path, {("a1", 3): pts})
    with pytest.raises(InputError, match=message) as err:
        lm.ingest_annotations(folder, "DC", clips)
    assert "00003.pts" in str(err.value)


@pytest.mark.parametrize(
    "content, message",
    [
        (b"version: 1\nn_points: 68\n{\n1 2\nthree 4\n}\n", "00000.pts: not a .pts file"),
        (bytes(range(256)) * 4, r"00000.pts: not a .pts file \(binary"),
        (
            b"version: 1\nn_points: sixty-eight\n{\n1 2\n}\n",
            "00000.pts: n_points 'sixty-eight' is not a whole",
        ),
    ],
    ids=["a word for a coordinate", "binary", "a word for the point count"],
)
def test_corrupt_pts_file(tmp_path, content, message):
    path = tmp_path / "Landmarks" / "DC" / "a1" / "00000.pts"
    path.parent.mkdir(parents=True)
    path.write_bytes(content)
    with pytest.raises(InputError, match=message):
        lm.ingest_annotations(tmp_path / "Landmarks", "DC", {"a1": (5, 60, 80)})


def test_selection_is_seeded_and_distinct():
    clips = {"a1": 100, "b2": 50}
    chosen = lm.select_frames_to_annotate(clips, 40, seed=3)
    assert len(set(chosen)) == 40 and chosen == lm.select_frames_to_annotate(clips, 40, seed=3)
    assert all(0 <= f < clips[c] for c, f in chosen)
    with pytest.raises(InputError, match="cannot choose 200"):
        lm.select_frames_to_annotate(clips, 200, seed=0)


def test_mouth_opening_and_interocular():
    pts = face()
    pts[36], pts[45] = (10, 20), (40, 20)
    assert lm.interocular_distance(pts) == pytest.approx(30)
    pts[[61, 62, 63], 1] = 50
    pts[[67, 66, 65], 1] = 56
    assert lm.mouth_opening(pts) == pytest.approx(6)


def test_annotation_summary_counts_frames_and_clips_per_split():
    keys = [("a1", 0), ("a1", 5), ("n2", 1), ("d3", 2)]
    summary = lm.annotation_summary(keys, {"a1": "train", "n2": "train", "d3": "test"})
    rows = {r.split: (r.annotated_frames, r.annotated_clips) for r in summary.itertuples()}
    assert rows == {"train": (3, 2), "test": (1, 1)}


def test_annotation_accuracy_in_percent_of_the_true_interocular_distance():
    rng = np.random.default_rng(0)
    truth = {"a1": rng.uniform(50, 150, (10, 68, 2)), "b2": rng.uniform(50, 150, (4, 68, 2))}
    clips, frames = np.array(["a1", "a1", "b2"]), np.array([3, 7, 0])
    true = np.stack([truth[c][f] for c, f in zip(clips, frames, strict=True)])
    iod = lm.interocular_distance(true)
    shapes = true.copy()
    shapes[:, 60:68, 0] += 0.05 * iod[:, None]  # inner lips off by 5 % of the IOD, the rest exact
    table = lm.annotation_accuracy(clips, frames, shapes, truth).set_index("region")
    assert table.loc["inner_lips", "median_pct_iod"] == pytest.approx(5.0)
    assert table.loc["inner_lips", "p95_pct_iod"] == pytest.approx(5.0)
    assert table.loc["eyes", "median_pct_iod"] == 0.0
    assert table.loc["overall", "p95_pct_iod"] == pytest.approx(5.0)  # 8 of 68 points are off
    assert (table["frames"] == 3).all()
    with pytest.raises(InputError, match="no true landmarks.*c3"):
        lm.annotation_accuracy(np.array(["c3"]), np.array([0]), shapes[:1], truth)
