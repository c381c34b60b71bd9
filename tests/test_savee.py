"""SAVEE layout discovery, naming, the manifest and the split."""

from collections import Counter

import numpy as np
import pytest

from talkinghead import savee
from talkinghead.errors import InputError

from .conftest import write_tiny_clip


def test_parse_clip_names():
    assert savee.parse_clip_id("a1.avi").clip_id == "a1"
    assert savee.parse_clip_id("sa15").emotion == "sa"
    assert savee.parse_clip_id("su03.wav").audio_stem == "su03"
    assert savee.parse_clip_id("n30").number == 30
    assert savee.clip_emotion_index("su2") == savee.EMOTION_CODES.index("su")
    for bad in ("x1", "a", "anger1", "a123", "s1"):
        with pytest.raises(InputError, match="not a SAVEE clip name"):
            savee.parse_clip_id(bad)


def paper_clip_ids():
    return [f"{e}{i}" for e, n in savee.CLIPS_PER_EMOTION.items() for i in range(1, n + 1)]


def test_split_is_paper_sized_seeded_and_spans_emotions():
    ids = paper_clip_ids()
    assert len(ids) == 120
    split = savee.split_clips(ids, seed=0, n_val=6, n_test=6)
    assert Counter(split.values()) == {"train": 108, "val": 6, "test": 6}
    assert split == savee.split_clips(list(reversed(ids)), seed=0, n_val=6, n_test=6)
    assert split != savee.split_clips(ids, seed=1, n_val=6, n_test=6)
    test_emotions = {savee.parse_clip_id(c).emotion for c, s in split.items() if s == "test"}
    assert len(test_emotions) == 6  # six test clips of six different emotions
    with pytest.raises(InputError, match="leave no training clip"):
        savee.split_clips(ids[:5], seed=0, n_val=3, n_test=2)


def test_discover_and_manifest(tiny_savee):
    clips = savee.discover_clips(tiny_savee, "DC")
    assert [c.clip_id for c in clips][:3] == ["a1", "a2", "d1"]
    assert all(c.audio is not None and c.audio.name.endswith(".wav") for c in clips)
    with pytest.raises(InputError, match=r"n01.wav: the audio lasts 0.200 s.*2.0 frames apart"):
        savee.build_manifest(tiny_savee, "DC", split_seed=0, n_val=2, n_test=2)
    table = savee.build_manifest(
        tiny_savee, "DC", split_seed=0, n_val=2, n_test=2, tolerance_frames=2
    )
    assert list(table.columns) == savee.MANIFEST_COLUMNS
    assert len(table) == 16 and Counter(table["split"]) == {"train": 12, "val": 2, "test": 2}
    row = table.set_index("clip").loc["n1"]
    assert row.fps == 60 and (row.width, row.height) == (64, 48) and row.sample_rate == 44100
    assert row.n_video_frames == 14 and row.n_audio_frames == 12 and row.n_frames == 12
    assert table.set_index("clip").loc["a2"].n_frames == 14


def test_nested_download_and_video_audio_fallback(tmp_path):
    root = tmp_path / "savee"
    write_tiny_clip(root, "DC", "a1", nested=True, separate_wav=False)
    write_tiny_clip(root, "DC", "h2", nested=True, separate_wav=False)
    clips = savee.discover_clips(root, "DC")
    assert [c.clip_id for c in clips] == ["a1", "h2"]
    assert clips[0].audio is None and "AudioVisualClip/AudioVisualClip/DC" in str(clips[0].video)
    table = savee.build_manifest(root, "DC", split_seed=0, n_val=0, n_test=1)
    assert (table["audio"] == "").all() and (table["n_frames"] == 20).all()


BAD_LAYOUTS = [
    # (what is wrong, files under the root (name: bytes; a name ending in / is a folder),
    #  the root below tmp_path, speaker, message)
    ("no corpus root", {}, "nowhere", "DC", "corpus root not found"),
    ("an empty speaker folder", {"AudioVisualClip/DC/": b""}, "", "DC", "no clips found"),
    ("no folder for the speaker", {"AudioVisualClip/DC/": b""}, "", "JE", "no AudioVisualClip/JE"),
    (
        "a file that is no clip",
        {"AudioVisualClip/DC/notes.txt": b"x"},
        "",
        "DC",
        "unsupported format",
    ),
    (
        "a clip name outside SAVEE's",
        {"AudioVisualClip/DC/x7.avi": b""},
        "",
        "DC",
        "x7.avi: not a SAVEE clip name",
    ),
]


@pytest.mark.parametrize(
    "files, root, speaker, message", [c[1:] for c in BAD_LAYOUTS], ids=[c[0] for c in BAD_LAYOUTS]
)
def test_bad_layouts_are_named(tmp_path, files, root, speaker, message):
    for name, content in files.items():
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if name.endswith("/"):
            path.mkdir(exist_ok=True)
        else:
            path.write_bytes(content)
    with pytest.raises(InputError, match=message):
        savee.discover_clips(tmp_path / root, speaker)


def test_corrupt_clip_is_named(tmp_path):
    root = tmp_path / "savee"
    write_tiny_clip(root, "DC", "a1")
    bad = root / "AudioVisualClip" / "DC" / "a2.avi"
    bad.write_bytes(b"RIFF this is not a video")
    with pytest.raises(InputError, match="a2.avi: cannot read video"):
        savee.build_manifest(root, "DC", split_seed=0, n_val=0, n_test=1)


def _clip(tmp_path, **kw):
    root = tmp_path / "savee"
    write_tiny_clip(root, "DC", "a1", n_frames=24)
    write_tiny_clip(root, "DC", "a2", n_frames=24, **kw)
    return root


def _manifest(root):
    return savee.build_manifest(root, "DC", split_seed=0, n_val=0, n_test=1)


def _half_the_wav(root):
    wav = root / "AudioData" / "DC" / "a02.wav"
    wav.write_bytes(wav.read_bytes()[: wav.stat().st_size // 2])


def _flipped_video_bytes(root):
    avi = root / "AudioVisualClip" / "DC" / "a2.avi"
    data = bytearray(avi.read_bytes())
    rng = np.random.default_rng(0)
    for i in rng.integers(len(data) // 4, 3 * len(data) // 4, 20):
        data[i] ^= 0xFF
    avi.write_bytes(bytes(data))


def _half_the_video(root):
    avi = root / "AudioVisualClip" / "DC" / "a2.avi"
    avi.write_bytes(avi.read_bytes()[: avi.stat().st_size // 2])


DAMAGED_MEDIA = [
    ("truncated wav", _half_the_wav, "a02.wav: truncated"),
    ("damaged video", _flipped_video_bytes, "a2.avi: the video does not decode completely"),
    ("truncated video", _half_the_video, "a2.avi"),
]


@pytest.mark.parametrize(
    "damage, message", [c[1:] for c in DAMAGED_MEDIA], ids=[c[0] for c in DAMAGED_MEDIA]
)
def test_truncated_and_damaged_media_are_named(tmp_path, damage, message):
    root = _clip(tmp_path)
    damage(root)
    with pytest.raises(InputError, match=message):
        _manifest(root)


def test_one_sample_rate_per_corpus(tmp_path):
    root = _clip(tmp_path, sr=16000)
    with pytest.raises(InputError, match=r"mixes sample rates.*a02.wav \(16000 Hz\)"):
        _manifest(root)


def test_missing_wav_falls_back_to_the_clip_audio(tmp_path):
    root = _clip(tmp_path)
    (root / "AudioData" / "DC" / "a02.wav").unlink()
    table = _manifest(root).set_index("clip")
    assert table.loc["a2", "audio"] == "" and table.loc["a2", "n_frames"] == 24
    assert savee.corpus_rates(table) == (44100, 60.0)
