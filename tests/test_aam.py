"""The AAM facial codes (paper 3.2) on small generated face sets (takeo warped, 320x256)."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest

from talkinghead import aam
from talkinghead.detection import box_of_shape, box_overlap, detect_face
from talkinghead.errors import InputError
from talkinghead.landmarks import interocular_distance
from talkinghead.simulated.warped_photos import warped_photos

SIZE = (256, 320)


def landmark_error(fitted: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Mean point error / inter-ocular distance, per frame."""
    return np.linalg.norm(fitted - truth, axis=-1).mean(axis=-1) / interocular_distance(truth)


def face_pixels(shape: np.ndarray) -> np.ndarray:
    """Boolean mask of the inside of the face (hull shrunk by 5 %)."""
    return aam.face_hull_mask(shape, SIZE, grow=-0.05)


@pytest.fixture(scope="module")
def data():
    frames, shapes = warped_photos(30, frame_size=SIZE, seed=11)
    held_frames, held_shapes = warped_photos(6, frame_size=SIZE, seed=12)
    return frames, shapes, held_frames, held_shapes


@pytest.fixture(scope="module")
def model(data):
    frames, shapes, _, _ = data
    return aam.build_aam(frames, shapes)


@pytest.fixture(scope="module")
def clip():
    return warped_photos(14, frame_size=SIZE, seed=13, smooth=True)


def test_model_has_eight_plus_eight_components_and_honest_variance(model, data):
    frames, shapes, _, _ = data
    assert (model.n_shape, model.n_appearance, model.n_code) == (8, 8, 16)
    # shape: our own Procrustes alignment onto the model mean, then PCA
    aligned = np.array(
        [
            aam.apply_similarity(
                aam.invert_similarity(aam.similarity_align(model.mean_shape, s)), s
            )
            for s in shapes
        ]
    ).reshape(len(shapes), -1)
    eig = np.linalg.svd(aligned - aligned.mean(axis=0), compute_uv=False) ** 2
    # the unexplained shares agree (they are small here, so compare them, not the kept ones)
    assert 1 - model.variance["shape"] == pytest.approx(1 - eig[:8].sum() / eig.sum(), rel=0.2)
    # appearance: the training faces sampled in the reference frame, then PCA
    texture = np.array(
        [aam.sample_texture(model, f, s).ravel() for f, s in zip(frames, shapes, strict=True)]
    )
    eig = np.linalg.svd(texture - texture.mean(axis=0), compute_uv=False) ** 2
    # menpo samples the faces slightly differently (rescaled images), hence the tolerance
    unexplained = 1 - eig[:8].sum() / eig.sum()
    assert 0.5 * unexplained < 1 - model.variance["appearance"] < 2 * unexplained
    assert 0.5 < model.variance["appearance"] < 1.0 and 0.5 < model.variance["shape"] < 1.0


def test_reconstructs_held_out_frame(model, data):
    _, _, held_frames, held_shapes = data
    codes = aam.codes_from_landmarks(model, held_shapes, held_frames)
    poses = aam.pose_of_landmarks(model, held_shapes)
    decoded = aam.decode(model, codes, placement=poses)
    mean_face = aam.decode(model, np.zeros_like(codes), placement=poses)
    shapes = aam.decode_landmarks(model, codes, placement=poses)
    assert np.median(landmark_error(shapes, held_shapes)) < 0.02
    for i in range(len(codes)):
        inside = face_pixels(held_shapes[i])
        err = np.abs(decoded[i][inside].astype(float) - held_frames[i][inside]).mean()
        err_mean = np.abs(mean_face[i][inside].astype(float) - held_frames[i][inside]).mean()
        assert err < 8.0, f"frame {i}: mean absolute error {err:.1f} grey levels"
        assert err < 0.8 * err_mean


def test_fit_converges_from_perturbed_start(model, data):
    _, _, held_frames, held_shapes = data
    rng = np.random.default_rng(0)
    for frame, truth in zip(held_frames, held_shapes, strict=True):
        iod = float(interocular_distance(truth))
        angle, scale = np.radians(rng.uniform(-2, 2)), rng.uniform(0.97, 1.03)
        centre = truth.mean(axis=0)
        pose = np.array([scale * np.cos(angle), scale * np.sin(angle), 0.0, 0.0])
        pose[2:] = centre - aam.apply_similarity(pose, centre) + rng.normal(0, 0.04 * iod, 2)
        start = aam.apply_similarity(pose, truth) + rng.normal(0, 0.02 * iod, truth.shape)
        fit = aam.fit_frame(model, frame, start)
        before = landmark_error(start, truth)
        after = landmark_error(fit.shape, truth)
        assert after < 0.02 and after < 0.3 * before, (before, after)
        assert fit.error < model.fail_threshold


def test_encode_then_decode_reproduces_the_face(model, clip):
    frames, truth = clip
    encoded = aam.encode_clip(model, frames)
    assert encoded["codes"].shape == (len(frames), 16) and encoded["codes"].dtype == np.float32
    assert encoded["landmarks"].shape == (len(frames), 68, 2)
    assert encoded["status"] == ["ok"] * len(frames)
    assert np.percentile(landmark_error(encoded["landmarks"], truth), 95) < 0.02
    decoded = aam.decode(model, encoded["codes"], placement=encoded["poses"])
    assert decoded.shape == frames.shape and decoded.dtype == np.uint8
    for i in (0, len(frames) // 2, len(frames) - 1):
        inside = face_pixels(truth[i])
        err = np.abs(decoded[i][inside].astype(float) - frames[i][inside]).mean()
        assert err < 8.0, f"frame {i}: {err:.1f} grey levels"
    # default placement: the same face at the training frames' mean pose
    placed = aam.decode(model, encoded["codes"][:2])
    assert placed.shape == (2, *SIZE, 3)
    np.testing.assert_allclose(
        aam.decode_landmarks(model, encoded["codes"][:1])[0].mean(axis=0),
        aam.apply_similarity(model.mean_pose, model.mean_shape).mean(axis=0),
        atol=1e-6,
    )
    # codes fitted from frames come close to the codes of the true landmarks
    ceiling = aam.codes_from_landmarks(model, truth, frames)
    assert np.sqrt(np.mean((encoded["codes"][:, :3] - ceiling[:, :3]) ** 2)) < 0.3


def test_frames_without_a_face_are_flagged_not_dropped(model, clip):
    frames, truth = clip
    frames = frames.copy()
    rng = np.random.default_rng(1)
    frames[4:7] = rng.integers(0, 256, frames[4:7].shape, dtype=np.uint8)
    frames[9] = 90
    encoded = aam.encode_clip(model, frames)
    status = encoded["status"]
    assert len(status) == len(frames) and len(encoded["codes"]) == len(frames)
    for i in (4, 5, 6, 9):
        assert status[i].startswith("failed"), (i, status[i])
        assert encoded["errors"][i] > model.fail_threshold
    good = [i for i in range(len(frames)) if i not in (4, 5, 6, 9)]
    assert all(status[i] in ("ok", "reinitialised") for i in good), status
    assert np.all(np.isfinite(encoded["codes"]))
    assert np.median(landmark_error(encoded["landmarks"][good], truth[good])) < 0.02
    # a strict threshold fails every frame, with the error in the reason
    strict = aam.encode_clip(model, frames[:2], fail_threshold=0.01)
    assert all(s.startswith("failed: fit error") for s in strict["status"]), strict["status"]


def test_save_load_round_trip(model, clip, tmp_path):
    frames, _ = clip
    path = tmp_path / "model.npz"
    aam.save_model(model, path)
    loaded = aam.load_model(path)
    assert loaded.aam is None  # data only: no menpofit object comes back
    codes = aam.encode_clip(model, frames[:3])["codes"]
    np.testing.assert_array_equal(aam.encode_clip(loaded, frames[:3])["codes"], codes)
    np.testing.assert_array_equal(aam.decode(loaded, codes), aam.decode(model, codes))
    assert loaded.variance == model.variance and loaded.info == model.info
    aam.save_model(loaded, tmp_path / "again.npz")  # same bytes on a rewrite
    assert (tmp_path / "again.npz").read_bytes() == path.read_bytes()
    with pytest.raises(InputError, match="menpofit AAM"):
        aam.stock_fitter(loaded)


def _arrays(path) -> tuple[dict, dict]:
    """The arrays of a saved model and its decoded header."""
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    return arrays, json.loads(str(arrays["__header__"]))


def _with_header(path, bad, **change):
    arrays, header = _arrays(path)
    np.savez(bad, **{**arrays, "__header__": json.dumps({**header, **change})})


def _truncated(path, bad):
    bad.write_bytes(path.read_bytes()[:1000])


def _without_background(path, bad):
    arrays, _ = _arrays(path)
    np.savez(bad, **{k: v for k, v in arrays.items() if k != "background"})


def _moved_triangles(path, bad):
    arrays, _ = _arrays(path)
    np.savez(bad, **{**arrays, "triangles": arrays["triangles"] + 100})


BAD_MODEL_FILES = [
    ("missing", lambda path, bad: None, "no such"),
    ("truncated", _truncated, "bad.npz: not a readable"),
    ("another npz", lambda path, bad: np.savez(bad, something=np.ones(3)), "not a readable"),
    (
        "a newer version",
        lambda path, bad: _with_header(path, bad, version=aam.FORMAT_VERSION + 1),
        "aam version 3, this version",
    ),
    (
        "another format",
        lambda path, bad: _with_header(path, bad, format="x"),
        "not a talkinghead-aam",
    ),
    ("no background", _without_background, "lacks background"),
    ("triangles outside the mesh", _moved_triangles, "inconsistent.*triangles"),
]


@pytest.mark.parametrize(
    "make, message", [c[1:] for c in BAD_MODEL_FILES], ids=[c[0] for c in BAD_MODEL_FILES]
)
def test_load_model_names_a_bad_file(model, tmp_path, make, message):
    path, bad = tmp_path / "model.npz", tmp_path / "bad.npz"
    aam.save_model(model, path)
    make(path, bad)
    with pytest.raises(InputError, match=message):
        aam.load_model(bad)


class _Payload:
    def __reduce__(self):
        return (open, (str(_Payload.marker), "w"))


def test_loading_a_crafted_pickle_runs_nothing(tmp_path):
    """A file made to run code when unpickled is refused without running it."""
    _Payload.marker = tmp_path / "ran"
    evil = tmp_path / "model.npz"
    np.savez(evil, __header__=np.array([_Payload()], dtype=object))
    pickled = tmp_path / "model.pkl"
    pickled.write_bytes(pickle.dumps(_Payload()))
    for path in (evil, pickled):
        with pytest.raises(InputError, match="not a readable"):
            aam.load_model(path)
    assert not _Payload.marker.exists()


def test_detector_finds_the_face_and_maps_it_to_a_start(model, data):
    _, _, held_frames, held_shapes = data
    for frame, truth in zip(held_frames[:3], held_shapes[:3], strict=True):
        box = detect_face(frame)
        assert box is not None
        assert box_overlap(box, box_of_shape(truth)) > 0.4
        start = aam.shape_from_box(model, box)
        assert landmark_error(start, truth) < 0.1
    assert detect_face(np.full((*SIZE, 3), 90, np.uint8)) is None
    assert model.info["detector_found"] == model.info["detector_tried"] == 30


def test_mode_figure(model, tmp_path):
    path = tmp_path / "modes.png"
    fig = aam.plot_modes(model, path)
    assert path.stat().st_size > 10_000
    images = [ax.get_images()[0].get_array() for ax in fig.axes if ax.get_images()]
    assert len(images) == 6 * 8
    # a component at -2 sd differs from the mean face, the two signs differ from each other
    minus, mean, plus = (np.asarray(images[k], dtype=float) for k in (0, 8, 16))  # rows
    assert np.abs(minus - mean).mean() > 0.5 and np.abs(minus - plus).mean() > 0.5


BAD_INPUTS = [
    ("frames and shapes differ", lambda m, f, s: aam.build_aam(f[:5], s[:4]), "frames but"),
    ("too few faces", lambda m, f, s: aam.build_aam(f[:5], s[:5]), "need at least"),
    ("codes of the wrong width", lambda m, f, s: aam.decode(m, np.zeros((3, 15))), "codes must be"),
    (
        "a placement per frame missing",
        lambda m, f, s: aam.decode(m, np.zeros((3, 16)), placement=np.zeros((2, 4))),
        "placement",
    ),
]


@pytest.mark.parametrize(
    "call, message", [c[1:] for c in BAD_INPUTS], ids=[c[0] for c in BAD_INPUTS]
)
def test_bad_input_is_refused(model, data, call, message):
    frames, shapes, _, _ = data
    with pytest.raises(InputError, match=message):
        call(model, frames, shapes)


def _same_up_to_sign(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|cosine| of matching rows of two component matrices (1: the same up to sign)."""
    return np.abs(np.sum(a * b, axis=1)) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))


def test_incremental_build_equals_batch_build(data):
    frames, shapes, _, _ = data
    batch = aam.build_aam(frames, shapes, batch_size=None)  # menpofit's batch build
    # streamed from a generator, in batches of 10 faces, every component kept between them
    streamed = aam.build_aam((f for f in frames), shapes, batch_size=10, working_components=None)
    assert streamed.info["n_frames"] == batch.info["n_frames"] == 30
    for j in range(len(batch.aam.scales)):
        for part in ("shape", "appearance"):
            if part == "shape":
                a, b = batch.aam.shape_models[j].model, streamed.aam.shape_models[j].model
            else:
                a, b = batch.aam.appearance_models[j], streamed.aam.appearance_models[j]
            np.testing.assert_allclose(_same_up_to_sign(a.components, b.components), 1, atol=1e-8)
            np.testing.assert_allclose(b.eigenvalues, a.eigenvalues, rtol=1e-8)
            np.testing.assert_allclose(b.mean().as_vector(), a.mean().as_vector(), atol=1e-10)
    assert streamed.variance == pytest.approx(batch.variance, rel=1e-10)
    np.testing.assert_array_equal(streamed.background, batch.background)
    np.testing.assert_allclose(streamed.mean_pose, batch.mean_pose)
    assert streamed.fail_threshold == pytest.approx(batch.fail_threshold)
    # a working rank below the number of frames approximates the leading components; the
    # variance kept is still measured against the total variance of all the faces
    trimmed = aam.build_aam(frames, shapes, batch_size=10, working_components=12)
    a, b = batch.aam.appearance_models[-1], trimmed.aam.appearance_models[-1]
    assert np.all(_same_up_to_sign(a.components[:4], b.components[:4]) > 0.999)
    assert trimmed.variance["appearance"] == pytest.approx(batch.variance["appearance"], abs=1e-3)
    assert trimmed.variance["appearance"] <= batch.variance["appearance"] + 1e-12
    assert type(streamed.aam).__name__ == type(batch.aam).__name__  # menpofit's own class
    with pytest.raises(InputError, match="6 frames but 30 shapes"):
        aam.build_aam((f for f in frames[:6]), shapes)


def test_encoding_from_the_video_equals_encoding_decoded_frames(model, clip, tmp_path):
    from talkinghead.frames import iter_images, pair_clip
    from talkinghead.video import read_video, write_video

    frames, _ = clip
    sr = 16000
    speech = np.zeros(int(len(frames) / 60 * sr), np.float32)
    video = write_video(tmp_path / "clip.avi", frames, 60, audio=(speech, sr))
    path = tmp_path / "clip.npz"
    paired = pair_clip(video)
    paired.save(path)
    decoded, _ = read_video(video)
    decoded = decoded[: paired.n_frames]
    assert len(decoded) >= len(frames) - 1
    from_video = aam.encode_clip(model, iter_images(path))
    from_frames = aam.encode_clip(model, decoded)
    for key in ("codes", "landmarks", "poses", "errors"):
        np.testing.assert_array_equal(from_video[key], from_frames[key])
    assert from_video["status"] == from_frames["status"]
    assert from_video["codes"].shape == (len(decoded), 16)


def test_two_threads_build_the_same_model_as_one(data):
    from threadpoolctl import threadpool_limits

    frames, shapes, _, _ = data
    with threadpool_limits(limits=1, user_api="blas"):  # as threads=2 runs BLAS
        one = aam.build_aam((f for f in frames), shapes, batch_size=10, working_components=12)
    two = aam.build_aam(
        (f for f in frames), shapes, batch_size=10, working_components=12, threads=2
    )
    for name in ("shape_mean", "shape_components", "shape_eigenvalues", "background", "plate"):
        np.testing.assert_array_equal(getattr(two, name), getattr(one, name), err_msg=name)
    for name in ("texture_means", "texture_components", "texture_eigenvalues"):
        for a, b in zip(getattr(one, name), getattr(two, name), strict=True):
            np.testing.assert_array_equal(b, a, err_msg=name)
    assert (two.variance, two.fail_threshold, two.info) == (
        one.variance,
        one.fail_threshold,
        one.info,
    )
    # an error found in the frames' thread is raised in the caller's
    with pytest.raises(InputError, match="6 frames but 30 shapes"):
        aam.build_aam((f for f in frames[:6]), shapes, threads=2)
    with pytest.raises(InputError, match="threads"):
        aam.build_aam(frames, shapes, threads=0)
