"""Paired audio and image frames (paper 2.1)."""

import numpy as np
import pytest

from talkinghead import frames
from talkinghead.errors import InputError
from talkinghead.video import iter_frames

from .conftest import write_tiny_clip


def test_frame_times_are_frame_centres():
    t = frames.frame_times(3, 60)
    np.testing.assert_allclose(t, [0.5 / 60, 1.5 / 60, 2.5 / 60])
    np.testing.assert_allclose(frames.frame_times(2, 60, start=3), [3.5 / 60, 4.5 / 60])
    assert frames.frame_times(0, 60).shape == (0,)


@pytest.mark.parametrize("n_frames, fps", [(-1, 60), (3, 0), (3, -60.0), (3, float("nan"))])
def test_frame_times_refuses_a_bad_clock(n_frames, fps):
    with pytest.raises(InputError, match="frame_times: need n_frames >= 0 and fps > 0"):
        frames.frame_times(n_frames, fps)


@pytest.mark.parametrize(
    "n_samples, rounding, expected",
    [
        (44100, "floor", 60),  # exactly one second: both roundings agree
        (44100, "ceil", 60),
        (44101, "floor", 60),  # one sample into frame 60: not a whole interval ...
        (44101, "ceil", 61),  # ... but frame 60 starts inside the audio
        (44099, "floor", 59),
        (44099, "ceil", 60),
        (0, "floor", 0),
        (0, "ceil", 0),
    ],
)
def test_frame_count_rounding(n_samples, rounding, expected):
    assert frames.frame_count(n_samples, 44100, 60, rounding=rounding) == expected


def test_frame_count_exact_multiples_survive_float_error():
    # 16 kHz at 60 fps: 266.67 samples a frame, 3 frames in 800 samples exactly
    for n in range(1, 400):
        samples = n * 800
        assert frames.frame_count(samples, 16000, 60.0, rounding="floor") == 3 * n
        assert frames.frame_count(samples, 16000, 60.0, rounding="ceil") == 3 * n


def test_frame_count_names_its_rounding():
    with pytest.raises(ValueError, match="rounding must be one of"):
        frames.frame_count(100, 16000, 60.0, rounding="nearest")


def test_audio_frames_are_centred_windows():
    sr = 1000
    signal = np.arange(100, dtype=np.float32)
    out = frames.audio_frames(signal, sr, np.array([0.05, 0.0]), window_s=0.010)
    assert out.shape == (2, 10)
    np.testing.assert_array_equal(out[0], np.arange(45, 55))
    np.testing.assert_array_equal(out[1], np.r_[np.zeros(5), np.arange(5)])  # zero-padded edge


def test_paper_window_and_stride_at_60fps():
    sr = 44100
    t = frames.frame_times(4, 60)
    w = frames.audio_frames(np.zeros(sr, np.float32), sr, t)
    assert w.shape[1] == 1470  # 33.3 ms at 44.1 kHz
    assert np.allclose(np.diff(t), 1 / 60)  # 16.7 ms stride


def test_pair_clip_trims_to_shorter_and_round_trips(tmp_path):
    root = tmp_path / "savee"
    write_tiny_clip(root, "DC", "n1", n_frames=14, audio_frames=12)
    video = root / "AudioVisualClip" / "DC" / "n1.avi"
    wav = root / "AudioData" / "DC" / "n01.wav"
    clip = frames.pair_clip(video, wav)
    assert (clip.n_video, clip.n_audio, clip.n_frames) == (14, 12, 12)
    assert clip.audio_frames.shape == (12, 1470) and clip.fps == 60 and clip.sr == 44100
    assert len(clip.audio) == round(12 / 60 * 44100) and clip.frame_size == (48, 64)
    # frames stay in order: the test clip's red channel ramps by 8 per frame
    assert clip.images.shape == (12, 48, 64, 3)
    red = clip.images[:, 30, 40, 0].astype(int)
    assert np.all(np.diff(red) > 4)
    # the audio frame of video frame i is the audio around t_i
    i = 5
    start = round(clip.frame_times[i] * clip.sr) - 735
    assert clip.window_starts[i] == start
    np.testing.assert_allclose(clip.audio_frames[i], clip.audio[start : start + 1470])
    path = tmp_path / "frames" / "n1.npz"
    clip.save(path)
    # the stored clip holds no frames and no audio, only where to find them
    with np.load(path) as data:
        assert "images" not in data and "audio" not in data
    assert path.stat().st_size < 5000
    back = frames.load_paired(path)
    np.testing.assert_array_equal(back.images, clip.images)
    np.testing.assert_array_equal(back.audio_frames, clip.audio_frames)
    np.testing.assert_array_equal(back.frame_times, clip.frame_times)
    np.testing.assert_array_equal(frames.load_frame(path, 3), clip.images[3])
    with pytest.raises(InputError, match="out of range"):
        frames.load_frame(path, 12)  # the video's 13th frame has no audio: not paired
    assert not list((tmp_path / "frames").glob("*.part*"))


def _ffmpeg_decode(video, out_dir):
    """Every frame of ``video`` decoded by the ffmpeg executable itself to PNG files."""
    import subprocess

    from PIL import Image

    from talkinghead.audio import ffmpeg_exe

    out_dir.mkdir()
    subprocess.run(
        [
            ffmpeg_exe(),
            "-v",
            "error",
            "-i",
            str(video),
            "-pix_fmt",
            "rgb24",
            str(out_dir / "%04d.png"),
        ],
        check=True,
    )
    return np.stack([np.asarray(Image.open(p)) for p in sorted(out_dir.glob("*.png"))])


def test_frame_reader_returns_the_frames_of_the_video(tmp_path):
    root = tmp_path / "savee"
    write_tiny_clip(root, "DC", "n1", n_frames=14, audio_frames=12)
    video = root / "AudioVisualClip" / "DC" / "n1.avi"
    truth = _ffmpeg_decode(video, tmp_path / "png")
    assert truth.shape == (14, 48, 64, 3)
    np.testing.assert_array_equal(np.stack(list(iter_frames(video))), truth)
    np.testing.assert_array_equal(np.stack(list(iter_frames(video, [0, 5, 13]))), truth[[0, 5, 13]])
    path = tmp_path / "n1.npz"
    frames.pair_clip(video, root / "AudioData" / "DC" / "n01.wav").save(path)
    np.testing.assert_array_equal(frames.load_images(path), truth[:12])  # the paired frames
    np.testing.assert_array_equal(frames.load_images(path, [2, 3, 11]), truth[[2, 3, 11]])
    assert frames.load_images(path, []).shape == (0, 48, 64, 3)
    with pytest.raises(InputError, match="ascending"):
        list(iter_frames(video, [3, 2]))
    with pytest.raises(InputError, match="frame 20 asked for, but the video has 14"):
        list(iter_frames(video, [1, 20]))
    with pytest.raises(InputError, match="frame -1 out of range"):
        list(frames.iter_images(path, [-1, 2]))


def test_pair_clip_uses_video_audio_without_wav(tmp_path):
    root = tmp_path / "savee"
    write_tiny_clip(root, "DC", "a1", n_frames=10, separate_wav=False)
    clip = frames.pair_clip(root / "AudioVisualClip" / "DC" / "a1.avi")
    assert clip.n_frames == 10 and clip.sr == 44100


def test_bad_inputs(tmp_path):
    with pytest.raises(InputError, match="video file not found"):
        frames.pair_clip(tmp_path / "missing.avi")
    bad = tmp_path / "bad.avi"
    bad.write_bytes(b"not a video at all")
    with pytest.raises(InputError, match="bad.avi: cannot read video"):
        frames.pair_clip(bad)
    with pytest.raises(InputError, match="frames file not found"):
        frames.load_paired(tmp_path / "none.npz")
