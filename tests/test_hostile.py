"""Hostile input, one table per class of defect: (input, expected exit status, a fragment of
the one-line message, no files left). Nothing here may end in a traceback, an "internal
error" or a silent exit 0 on wrong input.

Classes: 1 a wrong or damaged model used silently; 2 a model file that runs code; 3 outputs
(unwritable, half-written, interrupted); 4 input limits (rate, length, truncation, values);
5 SAVEE-layout ingest; 6 config values only a later rule would reject.
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
import shutil
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import soundfile as sf

from talkinghead.audio import write_wav
from talkinghead.cli import EXIT_BAD_INPUT, EXIT_OK, main
from talkinghead.errors import InputError

from .conftest import write_tiny_clip

SR = 16000  # the conftest bundle's (synth_bundle)


@pytest.fixture(scope="module")
def inputs(tmp_path_factory, speechlike):
    """Good and hostile recordings."""
    d = tmp_path_factory.mktemp("inputs")
    rng = np.random.default_rng(0)
    write_wav(d / "good.wav", speechlike(rng, 0.6), SR)
    # a 60 kB WAV whose header claims 1 Hz: 8 hours of audio
    write_wav(d / "onehz.wav", speechlike(rng, 30000 / 8000, 8000), 8000)
    data = bytearray((d / "onehz.wav").read_bytes())
    data[24:32] = struct.pack("<II", 1, 2)  # sample rate, byte rate
    (d / "onehz.wav").write_bytes(bytes(data))
    write_wav(d / "long.wav", np.zeros(3 * SR, np.float32), SR)
    full = (d / "good.wav").read_bytes()
    (d / "truncated.wav").write_bytes(full[: len(full) // 2])
    sf.write(d / "huge.wav", np.full(SR // 2, 1e30, np.float32), SR, subtype="FLOAT")
    nan = speechlike(rng, 0.5)
    nan[100] = np.nan
    sf.write(d / "nan.wav", nan, SR, subtype="FLOAT")
    sf.write(d / "rate.wav", np.zeros(4000, np.float32), 4000)
    return d


def bundle_copy(synth_bundle, dest: Path, **manifest_changes) -> Path:
    shutil.copytree(synth_bundle["bundle"], dest)
    if manifest_changes:
        manifest = json.loads((dest / "model.json").read_text())
        manifest.update(manifest_changes)
        (dest / "model.json").write_text(json.dumps(manifest))
    return dest


def reseal(folder: Path) -> None:
    """Rewrite the manifest's digests to match the files (as a forger would)."""
    manifest = json.loads((folder / "model.json").read_text())
    manifest["sha256"] = {
        name: hashlib.sha256((folder / name).read_bytes()).hexdigest()
        for name in manifest["sha256"]
    }
    (folder / "model.json").write_text(json.dumps(manifest))


class Payload:
    """Pickles into a call that creates the file ``marker`` when unpickled."""

    marker = Path("/nonexistent")

    def __reduce__(self):
        return (open, (str(Payload.marker), "w"))


def files_under(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def run_cli(capsys, argv) -> tuple[int, str]:
    code = main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.err


def assert_clean_error(code, err, expected_code, fragment):
    assert code == expected_code, (code, err)
    assert fragment in err, (fragment, err)
    assert "Traceback" not in err and "internal error" not in err, err
    assert len(err.strip().splitlines()) == 1, err


# ------------------------------------------------------------------ 1, 2: models


def _damaged_weights(synth_bundle, d):
    b = bundle_copy(synth_bundle, d / "m")
    data = bytearray((b / "network.pt").read_bytes())
    data[len(data) // 2] ^= 0x10
    (b / "network.pt").write_bytes(bytes(data))
    return b


def _pickle_aam(synth_bundle, d):
    b = bundle_copy(synth_bundle, d / "m")
    (b / "aam.npz").write_bytes(pickle.dumps(Payload()))
    reseal(b)
    return b


def _pickle_in_npz(synth_bundle, d):
    b = bundle_copy(synth_bundle, d / "m")
    np.savez(b / "aam.npz", __header__=np.array([Payload()], dtype=object))
    reseal(b)
    return b


def _pickle_checkpoint(synth_bundle, d):
    b = bundle_copy(synth_bundle, d / "m")
    import torch

    torch.save({"format": Payload()}, b / "network.pt")
    reseal(b)
    return b


def _edit_checkpoint(synth_bundle, d, name, edit):
    """A bundle whose checkpoint ``name`` was edited by ``edit(payload)`` and resealed."""
    import torch

    b = bundle_copy(synth_bundle, d / "m")
    payload = torch.load(b / name, weights_only=True)
    edit(payload)
    torch.save(payload, b / name)
    reseal(b)
    return b


def _nan_weights(synth_bundle, d):
    def edit(payload):
        first = next(iter(payload["state_dict"]))
        payload["state_dict"][first][0] = float("nan")

    return _edit_checkpoint(synth_bundle, d, "network.pt", edit)


def _swapped_networks(synth_bundle, d):
    b = bundle_copy(synth_bundle, d / "m")
    shutil.copyfile(b / "causal.pt", b / "network.pt")
    reseal(b)
    return b


MODEL_CASES = [
    ("damaged weights", _damaged_weights, "network.pt is damaged"),
    ("a billion Hz", lambda b, d: bundle_copy(b, d / "m", sample_rate=10**9), "'sample_rate'"),
    ("rate as text", lambda b, d: bundle_copy(b, d / "m", sample_rate="16k"), "'sample_rate'"),
    ("fps as text", lambda b, d: bundle_copy(b, d / "m", fps="sixty"), "'fps'"),
    ("no rate", lambda b, d: bundle_copy(b, d / "m", sample_rate=None), "'sample_rate'"),
    ("file outside", lambda b, d: bundle_copy(b, d / "m", aam="/etc/passwd"), "'aam'"),
    ("old bundle", lambda b, d: bundle_copy(b, d / "m", version=1), "bundle version 1"),
    ("pickled AAM", _pickle_aam, "not a readable AAM model file"),
    ("pickle in the npz", _pickle_in_npz, "not a readable AAM model file"),
    ("pickle in a checkpoint", _pickle_checkpoint, "network.pt: unreadable or corrupt"),
    (
        "rate unlike the network's",
        lambda b, d: bundle_copy(b, d / "m", sample_rate=44100),
        "'sample_rate' is 44100 Hz, but network.pt was trained on features at 16000 Hz",
    ),
    (
        "frame rate unlike the network's",
        lambda b, d: bundle_copy(b, d / "m", fps=30),
        "'fps' is 30, but network.pt was trained at 60 frames/s",
    ),
    ("swapped networks", _swapped_networks, "does not match its role"),
    ("NaN weights", _nan_weights, "network.pt: weight"),
    (
        "fps 0 in a checkpoint",
        lambda b, d: _edit_checkpoint(b, d, "causal.pt", lambda p: p["meta"].update(fps=0)),
        "causal.pt: its metadata 'fps' is 0",
    ),
]


@pytest.mark.parametrize("name, make, fragment", MODEL_CASES, ids=[c[0] for c in MODEL_CASES])
def test_models(capsys, tmp_path, synth_bundle, inputs, name, make, fragment):
    Payload.marker = tmp_path / "payload-ran"
    model = make(synth_bundle, tmp_path)
    out = tmp_path / "out"
    code, err = run_cli(
        capsys, ["synthesize", inputs / "good.wav", "-o", out / "h.mp4", "--model", model]
    )
    assert_clean_error(code, err, EXIT_BAD_INPUT, fragment)
    assert not out.exists() and not Payload.marker.exists()


# ------------------------------------------------------------------ 3: outputs


def _parent_is_file(d):
    (d / "afile").write_text("x")
    return ["-o", d / "afile" / "h.mp4"], "is a file, not a folder"


def _output_is_folder(d):
    (d / "h.mp4").mkdir()
    return ["-o", d / "h.mp4"], "is a folder"


def _unwritable(d):
    return ["-o", "/proc/talkinghead-test/h.mp4"], "cannot write in /proc"


def _table_parent_is_file(d):
    (d / "afile").write_text("x")
    return ["-o", d / "h.mp4", "--codes", d / "afile" / "c.csv"], "is a file, not a folder"


def _same_file_twice(d):
    return ["--no-video", "--codes", d / "t.csv", "--landmarks", d / "t.csv"], "both the"


OUTPUT_CASES = [
    ("parent is a file", _parent_is_file),
    ("output is a folder", _output_is_folder),
    ("unwritable folder", _unwritable),
    ("table's parent is a file", _table_parent_is_file),
    ("one file for two tables", _same_file_twice),
]


@pytest.mark.parametrize("name, make", OUTPUT_CASES, ids=[c[0] for c in OUTPUT_CASES])
@pytest.mark.parametrize("command", ["synthesize", "stream"])
def test_outputs(capsys, tmp_path, synth_bundle, inputs, name, make, command, monkeypatch):
    import talkinghead.bundle

    calls = []
    # the commands look load_bundle up in talkinghead.bundle when they run: no work may start
    monkeypatch.setattr(talkinghead.bundle, "load_bundle", lambda *a: calls.append(a))
    before = files_under(tmp_path)
    args, fragment = make(tmp_path)
    before = files_under(tmp_path)
    code, err = run_cli(
        capsys, [command, inputs / "good.wav", *args, "--model", synth_bundle["bundle"]]
    )
    assert_clean_error(code, err, EXIT_BAD_INPUT, fragment)
    assert not calls and files_under(tmp_path) == before


def test_latency_json_into_a_new_folder(capsys, tmp_path, synth_bundle, inputs):
    out = tmp_path / "new" / "deeper"
    code, err = run_cli(
        capsys,
        ["stream", inputs / "good.wav", "--no-video", "--codes", out / "c.csv"]
        + ["--latency-json", out / "lat.json", "--model", synth_bundle["bundle"]],
    )
    assert code == EXIT_OK, err
    assert files_under(out) == {"c.csv", "lat.json"}


def test_a_failure_late_in_the_run_leaves_nothing(
    capsys, tmp_path, synth_bundle, inputs, monkeypatch
):
    import talkinghead.video as video

    def broken(path, frames, *args, **kwargs):
        for _ in frames:
            Path(path).write_bytes(b"half a video")
            raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(video, "write_video", broken)
    out = tmp_path / "out"
    for command in ("synthesize", "stream"):
        code, err = run_cli(
            capsys,
            [command, inputs / "good.wav", "-o", out / "h.mp4", "--codes", out / "c.csv"]
            + ["--landmarks", out / "l.csv", "--model", synth_bundle["bundle"]],
        )
        assert code == EXIT_BAD_INPUT and "Broken pipe" in err, err
        assert not out.exists()


def test_sigterm_mid_run_leaves_nothing(tmp_path, synth_bundle, speechlike):
    """A real process killed with SIGTERM while it writes: exit 143, no file left."""
    wav = tmp_path / "long.wav"
    write_wav(wav, speechlike(np.random.default_rng(3), 40.0), SR)
    out = tmp_path / "out"
    out.mkdir()
    exe = Path(sys.executable).with_name("talkinghead")
    proc = subprocess.Popen(
        [exe, "synthesize", wav, "-o", out / "h.mp4", "--codes", out / "c.csv", "-q"]
        + ["--model", synth_bundle["bundle"]],
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(Path(__file__).parents[1] / "src")},
    )
    deadline = time.time() + 120
    while not any(out.iterdir()) and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)  # the temporary files appear when the writing starts
    assert proc.poll() is None, proc.stderr.read()
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert "terminated" in err and "Traceback" not in err
    assert list(out.iterdir()) == []


# ------------------------------------------------------------------ 4: input limits

INPUT_CASES = [
    ("1 Hz header", "onehz.wav", [], "sample rate 1 Hz outside"),
    ("4 kHz", "rate.wav", [], "sample rate 4000 Hz outside"),
    ("too long", "long.wav", ["--max-duration", "2"], "exceeds the limit of 2 s"),
    ("truncated", "truncated.wav", [], "truncated"),
    ("absurd values", "huge.wav", [], "far outside [-1, 1]"),
    ("NaN", "nan.wav", [], "NaN or infinite"),
    ("bad limit", "good.wav", ["--max-duration", "-1"], "--max-duration -1"),
]


@pytest.mark.parametrize("name, wav, extra, fragment", INPUT_CASES, ids=[c[0] for c in INPUT_CASES])
@pytest.mark.parametrize("command", ["synthesize", "stream"])
def test_input_limits(capsys, tmp_path, synth_bundle, inputs, name, wav, extra, fragment, command):
    out = tmp_path / "out"
    code, err = run_cli(
        capsys,
        [command, inputs / wav, "-o", out / "h.mp4", "--model", synth_bundle["bundle"], *extra],
    )
    assert_clean_error(code, err, EXIT_BAD_INPUT, fragment)
    assert not out.exists()


def test_header_checked_before_decoding(inputs):
    """The 8-hour header fails at once, without decoding (or allocating) the claimed length."""
    import resource

    from talkinghead.synthesize import load_speech

    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    with pytest.raises(InputError, match="1 Hz"):
        load_speech(inputs / "onehz.wav", SR)
    assert time.perf_counter() - t0 < 1.0
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before < 50_000  # kB


def test_truncated_is_a_warning_under_the_flag(capsys, tmp_path, synth_bundle, inputs):
    out = tmp_path / "c.csv"
    code, err = run_cli(
        capsys,
        ["synthesize", inputs / "truncated.wav", "--no-video", "--codes", out]
        + ["--allow-truncated", "--model", synth_bundle["bundle"], "-q"],
    )
    assert code == EXIT_OK and out.is_file() and "truncated" in err


# ------------------------------------------------------------------ 5: SAVEE ingest


def _savee(d, **kw):
    root = d / "savee"
    write_tiny_clip(root, "DC", "a1", n_frames=24)
    write_tiny_clip(root, "DC", "a2", n_frames=24, **kw)
    return root


def _cut(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def _flip(path: Path) -> None:
    data = bytearray(path.read_bytes())
    for i in np.random.default_rng(0).integers(len(data) // 4, 3 * len(data) // 4, 20):
        data[i] ^= 0xFF
    path.write_bytes(bytes(data))


def _pts(d, text: bytes):
    root = d / "Landmarks"
    path = root / "DC" / "a1" / "00001.pts"
    path.parent.mkdir(parents=True)
    path.write_bytes(text)
    return root


def _ingest(root):
    from talkinghead.savee import build_manifest

    build_manifest(root, "DC", split_seed=0, n_val=0, n_test=1)


def _annotations(root):
    from talkinghead.landmarks import ingest_annotations

    ingest_annotations(root, "DC", {"a1": (10, 48, 64)})


SAVEE_CASES = [
    ("truncated wav", lambda d: _cut(_savee(d) / "AudioData/DC/a02.wav"), "a02.wav: truncated"),
    ("truncated avi", lambda d: _cut(_savee(d) / "AudioVisualClip/DC/a2.avi"), "a2.avi"),
    (
        "flipped bytes in avi",
        lambda d: _flip(_savee(d) / "AudioVisualClip/DC/a2.avi"),
        "a2.avi: the video does not decode completely",
    ),
    ("16 kHz among 44.1", lambda d: _savee(d, sr=16000), "a02.wav (16000 Hz)"),
    (
        "audio longer than video",
        lambda d: _savee(d, audio_frames=30),
        "a02.wav: the audio lasts 0.500 s",
    ),
]


@pytest.mark.parametrize("name, damage, fragment", SAVEE_CASES, ids=[c[0] for c in SAVEE_CASES])
def test_savee_ingest(tmp_path, name, damage, fragment):
    damage(tmp_path)
    with pytest.raises(InputError) as err:
        _ingest(tmp_path / "savee")
    message = str(err.value)
    assert fragment in message and len(message.splitlines()) == 1, message


PTS_CASES = [
    ("binary pts", bytes(range(256)) * 8, "00001.pts: not a .pts file (binary"),
    ("text n_points", b"version: 1\nn_points: many\n{\n1 2\n}\n", "00001.pts: n_points 'many'"),
    ("no braces", b"version: 1\nn_points: 1\n1 2\n", "00001.pts: not a .pts file"),
]


@pytest.mark.parametrize("name, text, fragment", PTS_CASES, ids=[c[0] for c in PTS_CASES])
def test_pts_files(tmp_path, name, text, fragment):
    with pytest.raises(InputError) as err:
        _annotations(_pts(tmp_path, text))
    message = str(err.value)
    assert fragment in message and len(message.splitlines()) == 1, message


def test_missing_wav_falls_back_to_the_clip_audio(tmp_path):
    root = _savee(tmp_path)
    (root / "AudioData/DC/a02.wav").unlink()
    _ingest(root)  # no error: a2 takes its audio from a2.avi


# ------------------------------------------------------------------ 6: config

CONFIG_CASES = [
    ({"acoustic": {"f0_min": 300.0, "f0_max": 100.0}}, "acoustic.f0_min"),
    ({"acoustic": {"f0_max": 20000.0}}, "acoustic.f0_max"),
    ({"aam": {"max_iters": [20]}}, "aam.max_iters"),
    ({"synthetic": {"annotated_frames_per_clip": 0}}, "annotated_frames_per_clip"),
    ({"split": {"n_val": 3, "n_test": 5}}, "training needs at least 2"),
]


@pytest.mark.parametrize("changes, fragment", CONFIG_CASES)
def test_config(changes, fragment, tiny_config):
    from talkinghead.configcheck import check_config
    from talkinghead.savee import split_clips

    config = tiny_config
    for section, values in changes.items():
        config[section].update(values)
    clips = ["a1", "d1", "f1", "h1", "sa1", "su1", "n1", "n2", "n3"]
    split = split_clips(clips, 0, config["split"]["n_val"], config["split"]["n_test"])
    with pytest.raises(InputError, match=fragment.replace(".", r"\.")):
        check_config(config, [c for c in clips if split[c] == "train"])


# ------------------------------------------------------------------ issue 28: the last cases


def _mp3(path: Path, signal: np.ndarray, sr: int) -> Path:
    sf.write(path, signal, sr, format="MP3")
    return path


def test_a_cut_mp3_is_decoded_as_far_as_it_goes(capsys, tmp_path, synth_bundle, speechlike):
    """MP3 carries no reliable length: a cut file is read to where it stops, not refused."""
    whole = _mp3(tmp_path / "whole.mp3", speechlike(np.random.default_rng(1), 1.0), SR)
    raw = whole.read_bytes()
    (tmp_path / "cut.mp3").write_bytes(raw[: len(raw) // 2])
    out = tmp_path / "out"
    code, err = run_cli(
        capsys,
        ["synthesize", tmp_path / "cut.mp3", "--no-video", "--codes", out / "c.csv"]
        + ["--model", synth_bundle["bundle"], "-q"],
    )
    assert code == EXIT_OK, err
    rows = (out / "c.csv").read_text().splitlines()[1:]
    assert 0.3 * 60 < len(rows) < 0.7 * 60  # about half of the second, at 60 fps
    code, err = run_cli(
        capsys,
        ["synthesize", whole, "-o", out / "h.mp4", "--model", synth_bundle["bundle"]]
        + ["--max-duration", "0.5"],
    )
    assert_clean_error(code, err, EXIT_BAD_INPUT, "longer than the limit of 0.5 s")


NOBODY = 65534
SETPRIV = shutil.which("setpriv")


def _own_read_only(folder: Path, owner: int) -> None:
    for path in [folder, *folder.rglob("*")]:
        os.chown(path, owner, owner)
        path.chmod(0o555 if path.is_dir() else 0o444)


@pytest.mark.skipif(
    not hasattr(os, "geteuid") or os.geteuid() != 0 or SETPRIV is None,
    reason="needs root and setpriv (util-linux) to drop the permission override",
)
def test_an_unreadable_home_is_not_an_error(tmp_path, synth_bundle, speechlike):
    """HOME in a folder this process cannot enter and a package folder it cannot write (as for
    a user without rights to either): numba's cache goes to the temporary folder, a valid run
    succeeds and a run with an unwritable output names the output. Root without its
    permission override (setpriv) stands in for such a user."""
    shared = tmp_path / "shared"
    shutil.copytree(Path(__file__).parents[1] / "src", shared / "src")
    _own_read_only(shared / "src", NOBODY)
    shutil.copytree(synth_bundle["bundle"], shared / "model")
    write_wav(shared / "in.wav", speechlike(np.random.default_rng(2), 0.5), SR)
    (shared / "out").mkdir()
    (shared / "locked").mkdir()
    _own_read_only(shared / "locked", NOBODY)
    (shared / "home").mkdir(mode=0o700)
    os.chown(shared / "home", NOBODY, NOBODY)
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    env |= {"HOME": str(shared / "home"), "PYTHONPATH": str(shared / "src")}
    drop = [SETPRIV, "--bounding-set", "-dac_override,-dac_read_search"]
    results = {}
    for name in ("out", "locked"):
        results[name] = subprocess.run(
            drop
            + [sys.executable, "-m", "talkinghead.cli", "synthesize", shared / "in.wav"]
            + ["--no-video", "--codes", shared / name / "c.csv", "--model", shared / "model"]
            + ["-q"],
            env=env,
            capture_output=True,
            text=True,
            timeout=300,
        )
    assert results["out"].returncode == EXIT_OK, results["out"].stderr
    assert (shared / "out" / "c.csv").is_file()
    locked = results["locked"]
    assert locked.returncode == EXIT_BAD_INPUT, locked.stderr
    assert "locked" in locked.stderr and ".cache" not in locked.stderr, locked.stderr
