"""The compiled piecewise-affine warp and the I420 frames the decoder writes for the encoder."""

from __future__ import annotations

import numpy as np
import pytest

from talkinghead import aam
from talkinghead.simulated.warped_photos import warped_photos
from talkinghead.video import probe_video, read_video, rgb_to_yuv420, write_video, yuv420_to_rgb
from talkinghead.warp import plate_face, warp_planes, warp_triangles

# a square split into 4 triangles around its centre, and a grid of points inside it
SQUARE = np.array([[10.0, 10.0], [50.0, 10.0], [50.0, 50.0], [10.0, 50.0], [30.0, 30.0]])
FAN = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])


def _ramp(h: int = 64, w: int = 64) -> np.ndarray:
    """A smooth test image: value = 2 x + 1.5 y (+ 20 per channel), float32 (h, w, 3)."""
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    return np.stack([2 * x + 1.5 * y + 20 * c for c in range(3)], axis=-1)


def test_an_affine_warp_samples_the_mapped_positions():
    """Every triangle maps by the same affine map, so the result is that map's resampling."""
    image = _ramp()
    matrix = np.array([[0.8, 0.1, 3.0], [-0.05, 0.9, 2.0]])  # frame -> source
    dst = SQUARE
    src = dst @ matrix[:, :2].T + matrix[:, 2]
    out = warp_triangles(image, src, dst, FAN, np.zeros((64, 64, 3), np.uint8))
    ys, xs = np.mgrid[10:51, 10:51]
    u = matrix[0, 0] * xs + matrix[0, 1] * ys + matrix[0, 2]
    v = matrix[1, 0] * xs + matrix[1, 1] * ys + matrix[1, 2]
    expected = np.stack([2 * u + 1.5 * v + 20 * c for c in range(3)], axis=-1)
    np.testing.assert_allclose(out[10:51, 10:51], np.round(expected), atol=1.0)
    # outside the mesh the output keeps its values
    assert not out[:9].any() and not out[:, 52:].any()


def test_shared_edges_leave_no_gaps_and_identity_copies():
    rng = np.random.default_rng(0)
    image = rng.integers(0, 256, (64, 64, 3), dtype=np.uint8)
    for _ in range(20):  # random interior point: the four triangles' shared edges move
        points = SQUARE.copy()
        points[4] = rng.uniform(15, 45, 2)
        out = warp_triangles(image, points, points, FAN, np.zeros_like(image))
        np.testing.assert_array_equal(out[10:51, 10:51], image[10:51, 10:51])


def test_planes_and_interleaved_agree_and_bad_shapes_are_refused():
    image = _ramp()
    dst = SQUARE + [2.5, -1.25]
    interleaved = warp_triangles(image, SQUARE, dst, FAN, np.zeros((64, 64, 3), np.uint8))
    planar = np.zeros((3, 64, 64), np.uint8)
    warp_planes(np.moveaxis(image, -1, 0), SQUARE, dst, FAN, planar)
    np.testing.assert_array_equal(np.moveaxis(planar, 0, -1), interleaved)
    grey = warp_triangles(image[..., 0], SQUARE, dst, FAN, np.zeros((64, 64), np.uint8))
    np.testing.assert_array_equal(grey, interleaved[..., 0])
    with pytest.raises(ValueError, match="uint8"):
        warp_triangles(image, SQUARE, dst, FAN, np.zeros((64, 64, 3), np.float32))
    with pytest.raises(ValueError, match="channel"):
        warp_planes(np.moveaxis(image, -1, 0), SQUARE, dst, FAN, np.zeros((2, 64, 64), np.uint8))


def test_source_positions_off_the_image_are_clamped_to_its_border():
    """A map that reaches past the source's edges on some rows (and stays inside on others):
    every pixel is the bilinear sample at its position clamped to the source."""
    image = _ramp(40, 48)
    matrix = np.array([[1.3, 0.2, -20.0], [0.1, 1.1, -14.0]])  # frame -> source
    dst = SQUARE
    src = dst @ matrix[:, :2].T + matrix[:, 2]
    out = warp_triangles(image, src, dst, FAN, np.zeros((64, 64, 3), np.uint8))
    ys, xs = np.mgrid[10:51, 10:51]
    u = np.clip(matrix[0, 0] * xs + matrix[0, 1] * ys + matrix[0, 2], 0, 47)
    v = np.clip(matrix[1, 0] * xs + matrix[1, 1] * ys + matrix[1, 2], 0, 39)
    assert (u == 0).any() and (u == 47).any() and (v == 0).any() and (v == 39).any()
    expected = np.stack([2 * u + 1.5 * v + 20 * c for c in range(3)], axis=-1)  # (linear)
    np.testing.assert_allclose(out[10:51, 10:51], np.round(expected), atol=1.0)


def test_blend_mixes_the_warped_value_in_by_alpha_with_a_fading_offset():
    value = np.full((1, 64, 64), 200.0, np.float32)
    alpha = np.tile(np.linspace(0.0, 1.0, 64, dtype=np.float32), (64, 1))[None]
    out = np.full((1, 64, 64), 40, np.uint8)
    warp_planes(
        np.concatenate([value, alpha]), SQUARE, SQUARE, FAN, out, blend=True, offsets=[-20.0]
    )
    # inside the square: 40 + alpha (200 - 20 (1 - alpha) - 40), once also on the diagonals
    # (spans are half-open: the square's bottom and right edges stay out); outside untouched
    expected = np.round(40 + alpha[0] * (160.0 - 20.0 * (1 - alpha[0])))
    assert np.abs(out[0, 10:50, 10:50].astype(float) - expected[10:50, 10:50]).max() <= 1
    assert np.all(out[0, :10] == 40) and np.all(out[0, :, 50:] == 40) and np.all(out[0, 50] == 40)
    with pytest.raises(ValueError, match="offsets"):
        warp_planes(
            np.concatenate([value, alpha]),
            SQUARE,
            SQUARE,
            FAN,
            out,
            blend=True,
            offsets=[1.0, 2.0],
        )


@pytest.mark.parametrize("n_channels", [1, 2, 3])
def test_plate_face_in_one_call_writes_the_bytes_of_its_steps(n_channels):
    """The decoder's one call per frame and group (plate warp, band offset, paste, blend) gives
    the bytes of the same steps done one warp_planes call at a time, the band's mean taken by
    numpy: random images, meshes moved at random, band sizes up to the decoder's 400 pixels."""
    rng = np.random.default_rng(n_channels)
    grid = np.array([[x, y] for y in (2.0, 21.0, 40.0, 61.0) for x in (2.0, 23.0, 41.0, 61.0)])
    mesh = np.array(
        [[a, a + 1, a + 5] for a in (0, 1, 2, 4, 5, 6, 8, 9, 10)]
        + [[a, a + 5, a + 4] for a in (0, 1, 2, 4, 5, 6, 8, 9, 10)]
    )
    for trial in range(20):
        plate = rng.integers(0, 256, (n_channels, 64, 64), dtype=np.uint8)
        planes = np.concatenate(
            [rng.uniform(0, 255, (n_channels, 64, 64)), rng.uniform(0, 1, (1, 64, 64))]
        ).astype(np.float32)
        planes[-1, 20:44, 20:44] = 1.0  # an opaque inside, as the face's
        dst = grid + np.r_[0.0, 0.0, 0.0, 0.0, rng.uniform(-3, 3, 8), 0.0, 0.0, 0.0, 0.0][:16, None]
        shape = grid + rng.uniform(-2.5, 2.5, grid.shape)
        moving, solid, edge = mesh[::2], mesh[5:9], mesh[np.r_[1:5, 9:18]]
        band = rng.integers(0, 64, (2, int(rng.integers(1, 401)))).astype(np.intp)
        face_mean = rng.uniform(50, 200, n_channels).astype(np.float32)
        start = rng.integers(0, 256, (n_channels, 64, 64), dtype=np.uint8)
        expected = start.copy()
        warp_planes(plate, grid, dst, moving, expected)
        offset = expected[:, band[0], band[1]].mean(axis=1, dtype=np.float32) - face_mean
        warp_planes(planes[:-1], grid, shape, solid, expected)
        warp_planes(planes, grid, shape, edge, expected, blend=True, offsets=offset)
        got = start.copy()
        plate_face(plate, grid, dst, moving, got, planes, grid, shape, solid, edge, band, face_mean)
        np.testing.assert_array_equal(got, expected, err_msg=f"trial {trial}")


def test_yuv420_round_trip_and_conversions():
    rng = np.random.default_rng(1)
    smooth = np.clip(_ramp(32, 48) * 0.9, 0, 255).astype(np.uint8)
    frame = rgb_to_yuv420(smooth)
    assert frame.shape == (48, 48) and frame.dtype == np.uint8
    # grey stays grey: Y = 16 + 219 g / 255, chroma 128
    grey = rgb_to_yuv420(np.full((4, 6, 3), 255, np.uint8))
    assert grey[:4].min() == grey[:4].max() == 235 and set(grey[4:].ravel()) == {128}
    back = yuv420_to_rgb(frame).astype(int)
    assert np.abs(back - smooth).mean() < 1.5  # chroma is shared by 2x2 blocks
    with pytest.raises(Exception, match="even"):
        rgb_to_yuv420(rng.integers(0, 256, (5, 6, 3), dtype=np.uint8))


@pytest.fixture(scope="module")
def face():
    frames, shapes = warped_photos(16, frame_size=(96, 120), seed=3)
    return aam.build_aam(frames, shapes, n_shape=8, n_appearance=8)


def test_yuv_decoding_matches_rgb_decoding(face):
    codes = np.random.default_rng(2).normal(0.0, 0.8, (4, face.n_code))
    rgb = aam.decode(face, codes)
    i420 = list(aam.iter_decode(face, codes, pixel_format="yuv420p"))
    assert i420[0].shape == (144, 120)
    converted = np.stack([yuv420_to_rgb(f) for f in i420]).astype(int)
    err = np.abs(converted - rgb.astype(int))
    assert err.mean() < 2.0 and np.percentile(err, 99) < 16
    with pytest.raises(Exception, match="pixel_format"):
        next(aam.iter_decode(face, codes, pixel_format="bgr"))
    with pytest.raises(Exception, match="even"):
        next(aam.iter_decode(face, codes, frame_size=(95, 120), pixel_format="yuv420p"))


def test_video_from_i420_frames_decodes_to_the_same_picture(face, tmp_path):
    codes = np.random.default_rng(3).normal(0.0, 0.8, (12, face.n_code))
    path = write_video(
        tmp_path / "a.mp4", aam.iter_decode(face, codes, pixel_format="yuv420p"), 30.0
    )
    info = probe_video(path)
    assert info["size"] == (120, 96) and info["n_frames"] == 12
    frames, _ = read_video(path)
    err = np.abs(frames.astype(int) - aam.decode(face, codes).astype(int))
    assert err.mean() < 4.0  # H.264 at constant QP, chroma subsampled
