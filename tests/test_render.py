"""The plate renderer (talkinghead.plate and the decoder's default) and the render measures."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from talkinghead import aam, plate
from talkinghead import render_quality as rq
from talkinghead.aam import decoding
from talkinghead.errors import InputError
from talkinghead.simulated.warped_photos import warped_photos
from talkinghead.warp import warp_planes

SIZE = (96, 120)


@pytest.fixture(scope="module")
def data():
    return warped_photos(16, frame_size=SIZE, seed=3)


@pytest.fixture(scope="module")
def model(data):
    frames, shapes = data
    return aam.build_aam(frames, shapes, n_shape=8, n_appearance=8)


def _similarity(angle_deg: float, scale: float, tx: float, ty: float) -> np.ndarray:
    angle = np.radians(angle_deg)
    return np.array([scale * np.cos(angle), scale * np.sin(angle), tx, ty])


def test_plate_is_one_training_frame_nearest_the_mean(model, data):
    frames, shapes = data
    index = plate.plate_index(shapes, aam.apply_similarity(model.mean_pose, model.mean_shape))
    # one real frame (sharp), not an average, with its own landmarks
    np.testing.assert_array_equal(model.plate, frames[index])
    np.testing.assert_array_equal(model.plate_shape, shapes[index])
    assert model.plate.dtype == np.uint8 and model.plate.shape == (*SIZE, 3)
    target = shapes[5] + 0.01
    assert plate.plate_index(shapes, target) == 5
    with pytest.raises(InputError, match="shapes"):
        plate.plate_index(shapes[:, :10], target)


def test_anchors_follow_a_similarity_of_the_face_exactly(model, data):
    _, shapes = data
    offsets = plate.anchor_offsets(model.mean_shape)
    assert offsets.shape == (10 + plate.RING_POINTS, 2)
    moved = _similarity(17.0, 1.3, -12.5, 7.25)
    for shape in shapes[:4]:
        anchors = plate.anchor_points(shape, model.mean_shape, offsets)
        after = plate.anchor_points(aam.apply_similarity(moved, shape), model.mean_shape, offsets)
        np.testing.assert_allclose(after, aam.apply_similarity(moved, anchors), atol=1e-9)
        inner = plate.band_points(aam.apply_similarity(moved, shape))
        np.testing.assert_allclose(
            inner, aam.apply_similarity(moved, plate.band_points(shape)), atol=1e-9
        )
    # batched as one by one, and outside the face: the forehead line above the brows
    batch = plate.anchor_points(shapes[:3], model.mean_shape, offsets)
    one = plate.anchor_points(shapes[1], model.mean_shape, offsets)
    np.testing.assert_allclose(batch[1], one, atol=1e-12)
    forehead = plate.anchor_points(model.mean_shape, model.mean_shape, offsets)[:10]
    assert np.all(forehead[:, 1] < model.mean_shape[17:27, 1])
    assert np.all(plate.hull_depth(forehead, model.mean_shape) < 0)


def test_blend_weights_rise_smoothly_from_0_to_1_across_the_band():
    width = 6.0
    distance = np.linspace(-3.0, 9.0, 1201)
    alpha = plate.feather(distance, width)
    assert alpha[distance <= 0].max() == 0.0 and alpha[distance >= width].min() == 1.0
    steps = np.diff(alpha)
    assert np.all(steps >= 0)  # monotonic
    band = (distance > 0) & (distance < width)
    assert np.all((alpha[band] > 0) & (alpha[band] < 1))
    # smooth: no jump anywhere, slope at most 1.5 / width (the smoothstep's), zero at both ends
    assert steps.max() <= 1.5 / width * (distance[1] - distance[0]) + 1e-7
    assert steps[np.argmin(np.abs(distance - 0.005))] < 1e-4
    with pytest.raises(InputError, match="width"):
        plate.feather(distance, 0.0)


def test_feathered_edge_in_a_decoded_frame_is_monotonic(model):
    """Over a dark and a light grey plate, the frames differ by 128 x the plate's weight,
    1 - alpha (1 - beta): it falls from 1 outside the face to 0 inside, smoothly."""
    codes = np.zeros((1, model.n_code))
    frames = [
        aam.decode(dataclasses.replace(model, plate=np.full_like(model.plate, g)), codes)
        for g in (64, 192)
    ]
    weight = (frames[1][0].astype(float) - frames[0][0]).mean(axis=-1) / 128.0
    shape = aam.decode_landmarks(model, codes)[0]
    centre, chin = shape[:68].mean(axis=0), shape[8]
    t = np.linspace(0.0, 1.25, 300)  # from the face's centre out through the chin
    x, y = (centre + t[:, None] * (chin - centre)).T
    # bilinear samples of the weight image along the line
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = x - x0, y - y0
    w = (
        weight[y0, x0] * (1 - fx) * (1 - fy)
        + weight[y0, x0 + 1] * fx * (1 - fy)
        + weight[y0 + 1, x0] * (1 - fx) * fy
        + weight[y0 + 1, x0 + 1] * fx * fy
    )
    assert w[t < 0.3].max() < 0.02 and w[t > 1.1].min() > 0.98
    assert np.all(np.diff(w) > -0.03)  # monotonic up to rounding
    step_px = np.hypot(*(chin - centre)) * (t[1] - t[0])
    assert np.abs(np.diff(w)).max() / step_px < 0.8  # no step: it rises over pixels


def test_frame_border_never_moves(model):
    codes = np.random.default_rng(4).normal(0.0, 1.5, (3, model.n_code))
    poses = np.tile(model.mean_pose, (3, 1))
    poses[1, 2:] += [6.0, -4.0]
    poses[2, :2] *= 1.08
    scene = decoding.plate_scene(model, SIZE, False)
    shapes = aam.decode_landmarks(model, codes, placement=poses)
    points = decoding.extended_points(model, scene, shapes)
    border = plate.border_points(SIZE)
    np.testing.assert_array_equal(
        points[:, -len(border) :], np.broadcast_to(border, (3, *border.shape))
    )
    frames = aam.decode(model, codes, placement=poses).astype(int)
    edge = np.zeros(SIZE, bool)
    edge[0], edge[-1], edge[:, 0], edge[:, -1] = True, True, True, True
    for frame in frames[1:]:
        assert np.abs(frame[edge] - frames[0][edge]).max() <= 1  # the edge stays put
        assert np.abs(frame[~edge] - frames[0][~edge]).mean() > 3  # while the head moves


def test_no_fold_overs_at_three_standard_deviations(model):
    """The triangles outside the face (with an anchor or border point) keep their orientation
    for every shape component at -3 and +3 standard deviations. (Inside the face the AAM's own
    shape decides: a brow can cross an eye at 3 sd of this small model.)"""
    scene = decoding.plate_scene(model, SIZE, False)
    triangles = np.concatenate([scene["static"], scene["moving"]])
    triangles = triangles[np.any(triangles >= scene["n_follow"], axis=1)]
    before = np.sign(plate.signed_areas(scene["points"], triangles))
    codes = np.zeros((2 * model.n_shape, model.n_code))
    for k in range(model.n_shape):
        codes[2 * k, k], codes[2 * k + 1, k] = 3.0, -3.0
    shapes = aam.decode_landmarks(model, codes)
    for points in decoding.extended_points(model, scene, shapes):
        np.testing.assert_array_equal(np.sign(plate.signed_areas(points, triangles)), before)


def test_outside_the_face_is_the_plate_when_the_shape_is_the_plates(model):
    codes = np.random.default_rng(5).normal(0.0, 1.0, (1, model.n_code))
    pose = model.mean_pose + [0.02, 0.01, 2.0, -1.5]
    shape = aam.decode_landmarks(model, codes, placement=pose)[0]
    own = dataclasses.replace(model, plate_shape=shape)
    for fmt in ("rgb24", "yuv420p"):
        frame = next(aam.iter_decode(own, codes, placement=pose, pixel_format=fmt))
        if fmt == "yuv420p":
            from talkinghead.video import rgb_to_yuv420, yuv420_to_rgb

            expected = yuv420_to_rgb(rgb_to_yuv420(own.plate)).astype(int)
            frame = yuv420_to_rgb(frame)
        else:
            expected = own.plate.astype(int)
        outside = ~rq.hull_mask(shape, SIZE) & ~rq.boundary_band(shape, SIZE, 4.0)
        diff = np.abs(frame.astype(int) - expected)[outside]
        assert diff.max() == 0 if fmt == "rgb24" else diff.max() <= 1
        deep = aam.face_hull_mask(shape, SIZE, grow=-0.2)
        assert np.abs(frame.astype(int) - expected)[deep].mean() > 0.5  # the AAM's face


def _full_frame_render(model, codes, poses, yuv: bool) -> list[np.ndarray]:
    """The plate renderer done plainly, as the reference for its fast path: every frame the
    whole plate warped over all its triangles, then the whole face blended over it."""
    scene = decoding.plate_scene(model, SIZE, yuv)
    shapes = aam.decode_landmarks(model, codes, placement=poses)
    points = decoding.extended_points(model, scene, shapes)
    triangles = plate.extended_triangles(scene["points"])
    _, _, mean, modes = decoding.decoder_arrays(model, "yuv" if yuv else "rgb")
    frames = []
    for i, code in enumerate(codes):
        texture = mean + code[model.n_shape :].astype(np.float32) @ modes
        height, width = SIZE
        frame = np.zeros((height * 3 // 2, width) if yuv else (height, width, 3), np.uint8)
        start = 0
        for group in scene["groups"]:
            out = decoding.group_view(frame, group, SIZE)
            grid = group.feather.shape[1:]
            stop = start + group.n_planes * grid[0] * grid[1]
            face = texture[start:stop].reshape(group.n_planes, -1)
            start = stop
            src, dst = (decoding.group_points(group, p) for p in (scene["points"], points[i]))
            warp_planes(group.plate, src, dst, triangles, out)
            shape = decoding.group_points(group, shapes[i])
            offset = plate.band_mean(out, group.band_map @ shape) - face[:, group.band].mean(1)
            planes = np.concatenate([face.reshape(group.n_planes, *grid), group.feather])
            warp_planes(
                planes, group.ref_points, shape, model.triangles, out, blend=True, offsets=offset
            )
        frames.append(frame)
    return frames


@pytest.mark.parametrize("pixel_format", ["rgb24", "yuv420p"])
def test_fast_plate_renderer_draws_the_full_frame_render(model, pixel_format):
    """The renderer draws per frame only what moves (the cached base, the plain paste deep in
    the face, the band pixels placed per chunk): the same frames as the plain full-frame
    render, up to 1 grey level of rounding, at the mean pose and with the pose moving."""
    codes = np.random.default_rng(7).normal(0.0, 1.0, (6, model.n_code))
    poses = np.tile(model.mean_pose, (6, 1))
    poses[3, 2:] += [3.0, -2.0]  # the pose moves (the cached base is redrawn), then comes back
    poses[4, :2] *= 1.05
    fast = list(aam.iter_decode(model, codes, placement=poses, pixel_format=pixel_format))
    plain = _full_frame_render(model, codes, poses, pixel_format == "yuv420p")
    for got, expected in zip(fast, plain, strict=True):
        diff = np.abs(got.astype(int) - expected)
        assert diff.max() <= 1 and np.mean(diff > 0) < 0.01


def test_frames_one_call_each_equal_frames_in_one_call(model):
    """What is placed once per call or per chunk of 256 frames (the band pixels, the texture
    models) gives the same frames as decoding one frame a call, as the streaming mode does."""
    codes = np.random.default_rng(8).normal(0.0, 1.0, (260, model.n_code))
    together = list(aam.iter_decode(model, codes, pixel_format="yuv420p"))
    for i in (0, 1, 255, 256, 259):
        alone = next(aam.iter_decode(model, codes[i : i + 1], pixel_format="yuv420p"))
        np.testing.assert_array_equal(alone, together[i])
    assert np.abs(together[256].astype(int) - together[255]).max() > 10  # (frames differ)


def test_renderers_and_bad_arguments(model):
    codes = np.zeros((2, model.n_code))
    plate_frames = aam.decode(model, codes)
    mask_frames = aam.decode(model, codes, renderer="mask")
    assert plate_frames.shape == mask_frames.shape == (2, *SIZE, 3)
    assert np.abs(plate_frames.astype(int) - mask_frames).mean() > 1
    with pytest.raises(InputError, match="renderer"):
        aam.decode(model, codes, renderer="paste")
    with pytest.raises(InputError, match="mask"):
        aam.decode(model, codes, background=(0, 0, 0))
    bare = dataclasses.replace(model, plate=None)
    with pytest.raises(InputError, match="plate"):
        aam.decode(bare, codes)
    bigger = aam.decode(model, codes[:1], frame_size=(192, 160))
    assert bigger.shape == (1, 192, 160, 3)


def test_save_load_keeps_the_plate(model, tmp_path):
    aam.save_model(model, tmp_path / "m.pkl")
    back = aam.load_model(tmp_path / "m.pkl")
    np.testing.assert_array_equal(back.plate, model.plate)
    np.testing.assert_array_equal(back.plate_shape, model.plate_shape)
    codes = np.random.default_rng(6).normal(0.0, 1.0, (2, model.n_code))
    np.testing.assert_array_equal(aam.decode(back, codes), aam.decode(model, codes))


def test_psnr_ssim_and_seam_measures():
    rng = np.random.default_rng(0)
    y, x = np.mgrid[0:64, 0:80].astype(float)
    smooth = np.stack([x * 2 + y, x + 40, y * 2 + 30], axis=-1).clip(0, 255).astype(np.uint8)
    assert rq.psnr(smooth, smooth) == float("inf")
    noisy = np.clip(smooth + rng.normal(0, 5, smooth.shape), 0, 255).astype(np.uint8)
    assert 32 < rq.psnr(smooth, noisy) < 36  # sigma 5: 34.2 dB
    assert rq.ssim(smooth, smooth) == pytest.approx(1.0)
    assert rq.ssim(smooth, noisy) < 0.99
    square = np.array([[20.0, 15.0], [60.0, 15.0], [60.0, 50.0], [20.0, 50.0]])
    shape = np.concatenate([square, np.tile(square.mean(axis=0), (64, 1))])
    band = rq.boundary_band(shape, (64, 80), 4.0)
    assert band[15, 40] and band[13, 40] and not band[30, 40] and not band[5, 40]
    pasted = smooth.copy()
    pasted[16:50, 21:60] = 200  # a patch with a hard edge
    assert rq.seam_gradient(pasted, shape) > 3 * rq.seam_gradient(smooth, shape)
    scores = rq.clip_scores(smooth[None], pasted[None], shape[None])
    assert scores["seam"][0] > scores["seam_real"][0]
    assert scores["psnr_outside"][0] > scores["psnr"][0]
    with pytest.raises(InputError, match="frames"):
        rq.psnr(smooth, smooth[:10])


def test_importing_the_package_does_not_load_numba():
    """The drawing kernel's numba (about half a second) is imported where frames are drawn, not
    by importing the synthesis or the command line (codes-only runs, ``--help``)."""
    import subprocess
    import sys

    code = "import sys, talkinghead.cli, talkinghead.synthesize; print('numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_renderer_comparison_scores_every_frame_of_each_renderer(model, data):
    frames, _ = data
    fit = aam.encode_clip(model, frames[:3])
    second = aam.encode_clip(model, frames[3:5])
    clips = [
        ("x", frames[:3], fit["codes"], fit["poses"]),
        ("y", frames[3:5], second["codes"], second["poses"]),
    ]
    summary, shown, titles = rq.compare_renderers(model, iter(clips), n_shown=2)
    assert list(summary["renderer"]) == list(rq.RENDERERS) and set(summary["frames"]) == {5}
    # each mean is the mean of the per-frame scores over both clips; the ratio is the seams'
    plate_frames = [aam.decode(model, c, placement=p, renderer="plate") for _, _, c, p in clips]
    shapes = [aam.decode_landmarks(model, c, placement=p) for _, _, c, p in clips]
    pairs = zip(clips, plate_frames, shapes, strict=True)
    per_frame = [rq.clip_scores(r, d, s) for (_, r, _, _), d, s in pairs]
    ssim = np.concatenate([s["ssim"] for s in per_frame]).mean()
    row = summary.set_index("renderer").loc["plate"]
    assert row["ssim"] == pytest.approx(round(ssim, 4), abs=1e-4)
    assert row["seam_ratio"] == pytest.approx(row["seam"] / row["seam_real"], rel=1e-2)
    # the figure's frames come from the first clip only: its first and last frame
    assert titles == ["clip x, frame 0", "clip x, frame 2"]
    assert {len(v) for v in shown.values()} == {2} and list(shown)[0] == "real frame"
    with pytest.raises(InputError, match="no clip"):
        rq.compare_renderers(model, iter([]))
