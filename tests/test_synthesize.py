"""The synthesis library: model bundles, blocked features, codes, output tables.

The fixture bundle is small but trained: an AAM built on 24 generated 120x96 faces, and two
tiny acoustic networks (FBF and causal UUF, width 16) trained for a few seconds on generated
speech-like audio whose target codes open the mouth in proportion to the frame's loudness
(conftest's ``speechlike`` and ``synth_bundle``). With it "the mouth opens during speech and
closes in silence" is a property the pipeline has to carry from audio to landmarks, not a tautology.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from talkinghead import aam, acoustic
from talkinghead.errors import InputError
from talkinghead.frames import frame_count, frame_times
from talkinghead.landmarks import mouth_opening

SR = 16000
FPS = 60.0
SETTINGS = {"window_s": 1 / 30}


@pytest.fixture(scope="module")
def arctic(arctic_path):
    """CMU ARCTIC arctic_a0007 (16 kHz, about 4 s): a real recorded utterance, loaded."""
    from talkinghead.audio import load_audio

    return load_audio(arctic_path)


# ---------------------------------------------------------------------------- bundle


def test_load_bundle_reads_everything(bundle, synth_bundle):
    from talkinghead.bundle import load_bundle

    assert bundle.fps == FPS and bundle.sample_rate == SR
    assert bundle.features["window_s"] == pytest.approx(1 / 30)
    assert bundle.network.arch == "FBF" and bundle.causal.arch == "UUF"
    assert bundle.aam.n_code == 16
    model, meta = bundle.network_for(causal=True)
    assert model.causal and "input_stats" in meta
    # the manifest itself may be given
    assert load_bundle(synth_bundle["bundle"] / "model.json").network.arch == "FBF"
    with pytest.raises(InputError, match="no causal network"):
        load_bundle(synth_bundle["no_causal"]).network_for(causal=True)


def test_the_manifest_records_the_acoustic_settings(synth_bundle, tmp_path):
    """model.json carries the networks' AcousticSettings; a bundle without them (written
    before issue 17) still loads, one whose settings differ from the network's is refused."""
    from talkinghead.acoustic_settings import AcousticSettings
    from talkinghead.bundle import load_bundle

    manifest = json.loads((synth_bundle["bundle"] / "model.json").read_text())
    assert AcousticSettings.from_config(manifest["acoustic"]) == AcousticSettings.from_config(
        SETTINGS
    )
    assert load_bundle(synth_bundle["bundle"]).settings == AcousticSettings(window_s=1 / 30)
    old = _copy_bundle(synth_bundle["bundle"], tmp_path / "old")
    (old / "model.json").write_text(
        json.dumps({k: v for k, v in manifest.items() if k != "acoustic"})
    )
    assert load_bundle(old).settings == load_bundle(synth_bundle["bundle"]).settings
    (old / "model.json").write_text(json.dumps({**manifest, "acoustic": {"f0_min": 80.0}}))
    with pytest.raises(InputError, match="'acoustic' settings differ"):
        load_bundle(old)
    (old / "model.json").write_text(json.dumps({**manifest, "acoustic": {"hop": 1}}))
    with pytest.raises(InputError, match="unknown key"):
        load_bundle(old)


def _copy_bundle(src, dst):
    import shutil

    shutil.copytree(src, dst)
    return dst


def _bundle_with(synth_bundle, tmp_path, name: str, content: bytes | None) -> Path:
    """A copy of the test bundle with its file ``name`` replaced by ``content`` (None: gone)."""
    folder = _copy_bundle(synth_bundle["bundle"], tmp_path / "damaged")
    if content is None:
        (folder / name).unlink()
    else:
        (folder / name).write_bytes(content)
    return folder


def _manifest_with(synth_bundle, **changes) -> bytes:
    manifest = json.loads((synth_bundle["bundle"] / "model.json").read_text())
    return json.dumps({**manifest, **changes}).encode()


def _from_env(synth_bundle, tmp_path, monkeypatch):
    monkeypatch.setenv("TALKINGHEAD_MODEL", str(tmp_path / "from_env"))
    return ()  # load_bundle() with no folder reads $TALKINGHEAD_MODEL


def _empty_folder(synth_bundle, tmp_path, monkeypatch):
    (tmp_path / "empty").mkdir()
    return (tmp_path / "empty",)


BAD_BUNDLES = [
    ("no such folder", lambda b, t, m: (t / "nowhere",), r"nowhere.*make reproduce"),
    ("no such folder from the environment", _from_env, "from_env"),
    ("an empty folder", _empty_folder, "no model.json"),
    (
        "a manifest that is no JSON",
        lambda b, t, m: (_bundle_with(b, t, "model.json", b"{not json"),),
        "corrupt",
    ),
    (
        "a newer bundle version",
        lambda b, t, m: (_bundle_with(b, t, "model.json", _manifest_with(b, version=99)),),
        "version 99",
    ),
    (
        "another format",
        lambda b, t, m: (
            _bundle_with(b, t, "model.json", _manifest_with(b, format="something-else")),
        ),
        "not a talkinghead-model-bundle",
    ),
    (
        "a damaged network",
        lambda b, t, m: (_bundle_with(b, t, "network.pt", b"garbage"),),
        "network.pt",
    ),
    (
        "a missing network",
        lambda b, t, m: (_bundle_with(b, t, "network.pt", None),),
        "network.pt: no such file",
    ),
    (
        "a damaged AAM",
        lambda b, t, m: (_bundle_with(b, t, "aam.npz", b"\x80\x04junk"),),
        "aam.npz",
    ),
]


@pytest.mark.parametrize(
    "make, message", [c[1:] for c in BAD_BUNDLES], ids=[c[0] for c in BAD_BUNDLES]
)
def test_load_bundle_errors_name_the_problem(synth_bundle, tmp_path, monkeypatch, make, message):
    from talkinghead.bundle import load_bundle

    args = make(synth_bundle, tmp_path, monkeypatch)
    with pytest.raises(InputError, match=message):
        load_bundle(*args)


def test_phoneme_network_is_refused(synth_bundle, tmp_path):
    from talkinghead.bundle import load_bundle, write_bundle
    from talkinghead.models import build_model
    from talkinghead.training import NormStats

    net = build_model("FBF", 148, 8, 16, seed=0)
    meta = {
        "input_stats": NormStats(np.zeros(148), np.ones(148)),
        "code_stats": NormStats(np.zeros(16), np.ones(16)),
        "fps": FPS,
        "n_shape": 8,
    }
    folder = write_bundle(tmp_path / "phon", (net, meta), synth_bundle["face"])
    with pytest.raises(InputError, match="148 inputs"):
        load_bundle(folder)


# ---------------------------------------------------------------------------- features


@pytest.mark.parametrize("rate", [SR, 44100])
def test_blockwise_features_equal_whole_signal_features(arctic, rate):
    """Blocks cut with the context the rows need reproduce the whole-signal features, F0
    included (SWIPE' windows placed on the same grid)."""
    from talkinghead.audio import resample
    from talkinghead.blockwise import blockwise_features

    signal = resample(arctic[0], arctic[1], rate)
    n = frame_count(signal.size, rate, FPS, rounding="ceil")
    whole = acoustic.acoustic_features(signal, rate, frame_times(n, FPS), **SETTINGS)
    blocks = blockwise_features(signal, rate, n, FPS, SETTINGS, block_frames=37)
    assert blocks.shape == whole.shape == (n, 40)
    assert np.mean(whole[:, -1] > 0) > 0.3  # the utterance is voiced: F0 is really compared
    np.testing.assert_allclose(blocks, whole, rtol=0, atol=1e-4)


def test_f0_context_and_alignment():
    from talkinghead.blockwise import f0_alignment, f0_context_s

    # largest SWIPE' window at 60 Hz: 2048 samples at 16 kHz; plus one 5 ms hop
    assert f0_context_s(SR, SETTINGS) >= 0.128 + 0.005
    assert f0_alignment(SR, SETTINGS) % 1024 == 0 and f0_alignment(SR, SETTINGS) % 80 == 0
    a44 = f0_alignment(44100, SETTINGS)
    assert a44 % 441 == 0 and (a44 * 160 // 441) % 5120 == 0


# ---------------------------------------------------------------------------- codes


def test_resample_codes_interpolates_linearly():
    from talkinghead.frames import frame_times
    from talkinghead.synthesize import resample_codes

    t = frame_times(120, 60.0)
    codes = np.stack([2.0 * t + 1.0, -t], axis=1)
    out = resample_codes(codes, 60.0, 25.0, 50)
    u = frame_times(50, 25.0)
    inside = (u >= t[0]) & (u <= t[-1])
    np.testing.assert_allclose(out[inside, 0], 2.0 * u[inside] + 1.0, atol=1e-5)
    np.testing.assert_allclose(out[inside, 1], -u[inside], atol=1e-5)
    assert np.array_equal(resample_codes(codes, 60.0, 60.0, 120), codes.astype(np.float32))


def test_codes_follow_loudness_and_silence_closes_the_mouth(bundle, synth_bundle, arctic):
    """Speech, 2 s of digital silence, speech: the decoded mouth is open in speech and sits
    at the closed-mouth code throughout the silence, with both networks."""
    from talkinghead.synthesize import speech_codes

    signal, sr = arctic
    test = np.concatenate([signal, np.zeros(2 * sr, np.float32), signal])
    closed = mouth_opening(aam.decode_landmarks(bundle.aam, synth_bundle["closed"][None]))[0]
    opened = mouth_opening(aam.decode_landmarks(bundle.aam, synth_bundle["opened"][None]))[0]
    n_speech = int(signal.size / sr * FPS)
    for causal in (False, True):
        codes = speech_codes(bundle, test, sr, causal=causal)
        assert codes.shape == (frame_count(test.size, sr, FPS, rounding="ceil"), 16)
        opening = mouth_opening(aam.decode_landmarks(bundle.aam, codes))
        silence = opening[n_speech + 30 : n_speech + int(2 * FPS) - 30]
        assert np.all(np.abs(silence - closed) < 0.15 * (opened - closed))
        assert opening[:n_speech].mean() > closed + 0.3 * (opened - closed)


def test_short_and_silent_input(bundle, synth_bundle):
    from talkinghead.synthesize import synthesize

    tiny = synthesize((np.full(160, 0.1, np.float32), SR), bundle)  # 10 ms
    assert tiny.n_frames == 1 and np.all(np.isfinite(tiny.codes))
    quiet = synthesize((np.zeros(SR, np.float32), SR), bundle)
    assert quiet.n_frames == 60
    opening = mouth_opening(aam.decode_landmarks(bundle.aam, quiet.codes))
    closed = mouth_opening(aam.decode_landmarks(bundle.aam, synth_bundle["closed"][None]))[0]
    assert np.allclose(opening[10:-10], closed, atol=0.3)
    with pytest.raises(InputError, match="empty"):
        synthesize((np.zeros(0, np.float32), SR), bundle)


def test_other_rates_and_channels_are_resampled(bundle, arctic):
    """Stereo 44.1 kHz in gives the same codes as the mono 16 kHz original (to resampling
    accuracy)."""
    from talkinghead.audio import resample
    from talkinghead.synthesize import synthesize

    signal, sr = arctic
    ref = synthesize((signal, sr), bundle).codes
    up = resample(signal, sr, 44100)
    stereo = np.stack([up, up], axis=1)
    got = synthesize((stereo, 44100), bundle).codes
    assert got.shape == ref.shape
    assert np.corrcoef(got.ravel(), ref.ravel())[0, 1] > 0.99


# ---------------------------------------------------------------------------- tables


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_code_and_landmark_tables_round_trip(tmp_path, suffix):
    from talkinghead.outputs import read_codes, write_codes, write_landmarks

    codes = np.random.default_rng(0).standard_normal((7, 16)).astype(np.float32)
    path = write_codes(tmp_path / f"c{suffix}", codes, 25.0, 8)
    got, times = read_codes(path)
    np.testing.assert_allclose(got, codes, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(times, (np.arange(7) + 0.5) / 25.0, atol=1e-6)
    shapes = np.random.default_rng(1).uniform(0, 100, (7, 68, 2))
    lm = write_landmarks(tmp_path / f"l{suffix}", shapes, 25.0, (96, 120))
    if suffix == ".npz":
        with np.load(lm) as data:
            np.testing.assert_allclose(data["landmarks"], shapes, atol=1e-3)
            assert tuple(data["frame_size"]) == (96, 120)
    else:
        table = np.loadtxt(lm, delimiter=",", skiprows=1)
        np.testing.assert_allclose(table[:, 2:].reshape(7, 68, 2), shapes, atol=1e-3)
    with pytest.raises(InputError, match=r"\.csv or \.npz"):
        write_codes(tmp_path / "c.txt", codes, 25.0, 8)


def test_parse_size():
    from talkinghead.outputs import parse_size

    assert parse_size("320x256") == (256, 320)
    for bad in ("320", "321x256", "axb", "8x8"):
        with pytest.raises(InputError):
            parse_size(bad)


# ---------------------------------------------------------------------------- export, checks


def test_export_at_16_khz_synthesizes_as_trained(synth_bundle, tmp_path, arctic):
    """The workflow's export (export_bundle + corpus_rates) of networks trained on 16 kHz
    features: the bundle says 16 kHz and synthesis gives the network's codes on 16 kHz
    features (a bundle that claimed 44.1 kHz would resample the input and miss them)."""
    import pandas as pd

    from talkinghead import savee
    from talkinghead.audio import load_audio, write_wav
    from talkinghead.bundle import export_bundle, load_bundle
    from talkinghead.synthesize import synthesize
    from talkinghead.training import load_checkpoint, predict_codes

    source = load_bundle(synth_bundle["bundle"])
    manifest = pd.DataFrame({"sample_rate": [SR] * 3, "fps": [FPS] * 3, "audio": "", "video": ""})
    sample_rate, fps = savee.corpus_rates(manifest)
    assert (sample_rate, fps) == (16000, 60.0)
    export_bundle(
        tmp_path / "model",
        source.path / "network.pt",
        source.path / "aam.npz",
        source.path / "causal.pt",
        sample_rate=sample_rate,
        fps=fps,
        corpus="test",
    )
    bundle = load_bundle(tmp_path / "model")
    assert bundle.sample_rate == 16000 and bundle.fps == 60.0
    signal, sr = arctic
    assert sr == 16000
    wav = tmp_path / "speech.wav"
    write_wav(wav, signal, sr)
    result = synthesize(wav, bundle, progress=False)
    model, meta = load_checkpoint(tmp_path / "model" / "network.pt")
    speech, _ = load_audio(wav)
    n = frame_count(speech.size, SR, FPS, rounding="ceil")
    feats = acoustic.acoustic_features(speech, SR, frame_times(n, FPS), **SETTINGS)
    (offline,) = predict_codes(model, [feats], meta["input_stats"], meta["code_stats"])
    np.testing.assert_allclose(result.codes, offline, atol=1e-4)
    mixed = manifest.assign(sample_rate=[SR, SR, 44100])
    with pytest.raises(InputError, match="mixes sample rates"):
        savee.corpus_rates(mixed)


def test_damaged_files_and_bad_manifest_fields_are_named(synth_bundle, tmp_path):
    from talkinghead.bundle import load_bundle

    folder = _copy_bundle(synth_bundle["bundle"], tmp_path / "b")
    manifest = json.loads((folder / "model.json").read_text())
    for name in ("network.pt", "causal.pt", "aam.npz"):
        good = (folder / name).read_bytes()
        damaged = bytearray(good)
        damaged[len(good) // 2] ^= 0x01  # one flipped bit
        (folder / name).write_bytes(bytes(damaged))
        with pytest.raises(InputError, match=f"{name} is damaged"):
            load_bundle(folder)
        (folder / name).write_bytes(good)
    load_bundle(folder)
    for key, value, message in [
        ("sample_rate", 10**9, "'sample_rate' is 1000000000"),
        ("sample_rate", "44100", "'sample_rate' is '44100'"),
        ("fps", "fast", "'fps' is 'fast'"),
        ("fps", 0, "'fps' is 0"),
        ("corr", 5, "'corr' is 5"),
        ("network", "../network.pt", "'network' is '../network.pt'"),
        ("aam", 7, "'aam' is 7"),
        ("sha256", None, "'sha256' is None"),
        ("sha256", {"network.pt": "00"}, "no valid SHA-256 for network.pt"),
        ("n_shape", 0, "'n_shape' is 0"),
        ("n_appearance", "8", "'n_appearance' is '8'"),
    ]:
        (folder / "model.json").write_text(json.dumps({**manifest, key: value}))
        with pytest.raises(InputError, match=message):
            load_bundle(folder)


def test_bundle_records_the_code_split(synth_bundle, tmp_path):
    """model.json and the checkpoints record the code's split; each must be the AAM's. A
    bundle from before the split was recorded takes its own AAM's; an export from a
    checkpoint that does not record it is refused before any file is copied."""
    import torch

    from talkinghead.bundle import export_bundle, load_bundle

    bundle = load_bundle(synth_bundle["bundle"])
    manifest = bundle.manifest
    assert (manifest["n_shape"], manifest["n_appearance"]) == (8, 8)
    assert (bundle.n_shape, bundle.n_appearance) == (8, 8) == (synth_bundle["face"].n_shape, 8)
    assert bundle.network_meta["n_shape"] == bundle.causal_meta["n_shape"] == 8
    folder = _copy_bundle(synth_bundle["bundle"], tmp_path / "b")
    (folder / "model.json").write_text(json.dumps({**manifest, "n_shape": 6, "n_appearance": 10}))
    with pytest.raises(InputError, match="model.json records codes of 6 shape \\+ 10 appearance"):
        load_bundle(folder)
    old = {k: v for k, v in manifest.items() if k not in ("n_shape", "n_appearance")}
    (folder / "model.json").write_text(json.dumps({**old, "n_shape": 8}))
    with pytest.raises(InputError, match="'n_shape' and 'n_appearance' come together"):
        load_bundle(folder)
    (folder / "model.json").write_text(json.dumps(old))  # written before issue 29
    assert (load_bundle(folder).n_shape, load_bundle(folder).n_appearance) == (8, 8)
    payload = torch.load(folder / "network.pt", weights_only=True)
    del payload["meta"]["n_shape"]
    torch.save(payload, tmp_path / "old.pt")
    with pytest.raises(InputError, match="old.pt: .*shape/appearance split.*train it again"):
        export_bundle(
            tmp_path / "model", tmp_path / "old.pt", folder / "aam.npz", sample_rate=SR, fps=FPS
        )
    assert not (tmp_path / "model").exists()


def test_outputs_all_or_nothing(bundle, tmp_path, monkeypatch, speechlike):
    """A failure while the video is written leaves neither the video nor the tables, nor any
    temporary file; an unwritable output is refused before any work."""
    import talkinghead.video as video
    from talkinghead.synthesize import synthesize

    signal = speechlike(np.random.default_rng(1), 0.5)

    def broken(path, frames, *args, **kwargs):
        next(iter(frames))
        open(path, "wb").write(b"partial")
        raise KeyboardInterrupt

    monkeypatch.setattr(video, "write_video", broken)
    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        synthesize(
            (signal, SR),
            bundle,
            video=out / "head.mp4",
            codes_path=out / "codes.csv",
            landmarks_path=out / "lm.npz",
            progress=False,
        )
    assert not out.exists()  # nor the folder it made
    (tmp_path / "file").write_text("x")
    with pytest.raises(InputError, match="is a file, not a folder"):
        synthesize((signal, SR), bundle, codes_path=tmp_path / "file" / "c.csv")
    with pytest.raises(InputError, match="both the codes and the landmarks"):
        synthesize((signal, SR), bundle, codes_path=out / "x.csv", landmarks_path=out / "x.csv")
