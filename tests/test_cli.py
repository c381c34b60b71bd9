"""The ``talkinghead`` command line: any recording in, talking-head video (and tables) out."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
import soundfile as sf

from talkinghead import __version__, aam
from talkinghead.audio import ffmpeg_exe, load_audio, write_wav
from talkinghead.cli import EXIT_BAD_INPUT, EXIT_OK, main
from talkinghead.landmarks import mouth_opening
from talkinghead.video import probe_video, write_video

SR, FPS = 16000, 60.0  # the conftest bundle's (synth_bundle)


@pytest.fixture(scope="module")
def model(synth_bundle):
    return str(synth_bundle["bundle"])


def run(capsys, *argv):
    """Run the command in-process; returns (exit status, stdout, stderr)."""
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def check_video(path, duration_s, fps=FPS, audio_of=None):
    """The video lasts the input's duration to within one frame and carries its sound
    (``audio_of``: the input at 16 kHz, whose loudness envelope the track must follow)."""
    info = probe_video(path)
    assert info["fps"] == pytest.approx(fps, rel=1e-3)
    assert abs(info["n_frames"] - duration_s * fps) <= 1.0
    sound, sr = load_audio(path, sr=SR)
    assert abs(sound.size / sr - duration_s) < 0.05  # AAC adds a few ms of priming
    if audio_of is not None:
        ref = audio_of
        hop = sr // 100
        n = min(ref.size, sound.size) // hop * hop
        env = np.abs(sound[:n]).reshape(-1, hop).mean(axis=1)
        env_ref = np.abs(ref[:n]).reshape(-1, hop).mean(axis=1)
        assert np.corrcoef(env, env_ref)[0, 1] > 0.9
    return info


# ---------------------------------------------------------------------------- usage


def test_help_and_version(capsys):
    assert main(["--version"]) == 0 and __version__ in capsys.readouterr().out
    assert main(["--help"]) == 0
    text = capsys.readouterr().out
    for word in ("synthesize", "stream", "exit status", "TALKINGHEAD_MODEL", "make reproduce"):
        assert word in text
    assert main(["synthesize", "--help"]) == 0
    text = capsys.readouterr().out
    for option in (
        "--model",
        "--fps",
        "--size",
        "--codes",
        "--landmarks",
        "--causal",
        "--no-video",
        "--quiet",
        "MP3",
    ):
        assert option in text
    assert main(["stream", "--help"]) == 0
    assert "--chunk-ms" in capsys.readouterr().out
    assert main([]) == EXIT_BAD_INPUT  # no command: the help, on stderr
    assert main(["synthesize"]) == EXIT_BAD_INPUT
    assert len(capsys.readouterr().err.strip().splitlines()) > 1


def test_console_script_is_installed():
    exe = os.path.join(os.path.dirname(sys.executable), "talkinghead")
    proc = subprocess.run([exe, "--version"], capture_output=True, text=True)
    assert proc.returncode == 0 and __version__ in proc.stdout


# ---------------------------------------------------------------------------- real speech


def test_real_utterance_to_video_codes_and_landmarks(capsys, tmp_path, model, arctic_path):
    signal, sr = load_audio(arctic_path)
    out = tmp_path / "head.mp4"
    code, _, err = run(
        capsys,
        "synthesize",
        arctic_path,
        "-o",
        out,
        "--model",
        model,
        "--codes",
        tmp_path / "codes.csv",
        "--landmarks",
        tmp_path / "lm.npz",
    )
    assert code == EXIT_OK, err
    assert "real time" in err
    info = check_video(out, signal.size / sr, audio_of=signal)
    assert info["size"] == (120, 96)
    table = np.loadtxt(tmp_path / "codes.csv", delimiter=",", skiprows=1)
    assert table.shape == (info["n_frames"], 18)
    np.testing.assert_allclose(table[:, 1], (np.arange(len(table)) + 0.5) / FPS, atol=1e-6)
    with np.load(tmp_path / "lm.npz") as data:
        assert data["landmarks"].shape == (info["n_frames"], 68, 2)
        assert tuple(data["frame_size"]) == (96, 120)


def test_frame_rate_and_size_options(capsys, tmp_path, model, arctic_path):
    signal, sr = load_audio(arctic_path)
    out = tmp_path / "head25.mp4"
    code, _, err = run(
        capsys,
        "synthesize",
        arctic_path,
        "-o",
        out,
        "--model",
        model,
        "--fps",
        25,
        "--size",
        "160x128",
        "--codes",
        tmp_path / "c.npz",
        "-q",
    )
    assert code == EXIT_OK and err == ""
    info = check_video(out, signal.size / sr, fps=25)
    assert info["size"] == (160, 128)
    with np.load(tmp_path / "c.npz") as data:
        assert len(data["codes"]) == info["n_frames"] and float(data["fps"]) == 25


# ---------------------------------------------------------------------------- formats


def _formats(folder, speechlike):
    """The same 1.3 s of speech-like audio as WAV (stereo, 44.1 kHz), FLAC (22.05 kHz),
    MP3 (48 kHz) and the audio track of an MP4 video (8 kHz)."""
    from talkinghead.audio import resample

    base = speechlike(np.random.default_rng(3), 1.3, 44100)
    paths = {}
    stereo = np.stack([base, 0.5 * base], axis=1)
    paths["wav"] = folder / "in.wav"
    sf.write(paths["wav"], stereo, 44100, subtype="PCM_16")
    paths["flac"] = folder / "in.flac"
    sf.write(paths["flac"], resample(base, 44100, 22050), 22050, format="FLAC")
    write_wav(folder / "tmp48.wav", resample(base, 44100, 48000), 48000)
    paths["mp3"] = folder / "in.mp3"
    subprocess.run(
        [
            ffmpeg_exe(),
            "-v",
            "error",
            "-y",
            "-i",
            folder / "tmp48.wav",
            "-codec:a",
            "libmp3lame",
            "-b:a",
            "128k",
            paths["mp3"],
        ],
        check=True,
    )
    paths["video"] = folder / "in_video.mp4"
    frames = np.zeros((39, 32, 32, 3), np.uint8)
    write_video(paths["video"], frames, 30.0, audio=(resample(base, 44100, 8000), 8000))
    return base, paths


def test_every_common_format(capsys, tmp_path, model, speechlike):
    base, paths = _formats(tmp_path, speechlike)
    for kind, path in paths.items():
        out = tmp_path / f"out_{kind}.mp4"
        code, _, err = run(capsys, "synthesize", path, "-o", out, "--model", model, "-q")
        assert code == EXIT_OK, (kind, err)
        sound, sr = load_audio(path)
        check_video(out, sound.size / sr, audio_of=load_audio(path, sr=SR)[0])
        assert abs(sound.size / sr - 1.3) < 0.1, kind


# ---------------------------------------------------------------------------- mouth


def test_mouth_opens_in_speech_and_closes_in_a_long_silence(
    capsys, tmp_path, model, synth_bundle, arctic_path
):
    """With the fixture network trained so that mouth opening follows loudness, the landmarks
    the command writes show the mouth open while the real utterance plays and closed through
    a 3 s pause."""
    signal, sr = load_audio(arctic_path)
    path = tmp_path / "talk_pause_talk.flac"
    sf.write(path, np.concatenate([signal, np.zeros(3 * sr, np.float32), signal]), sr)
    lm = tmp_path / "lm.csv"
    code, _, err = run(
        capsys, "synthesize", path, "--no-video", "--landmarks", lm, "--model", model
    )
    assert code == EXIT_OK, err
    shapes = np.loadtxt(lm, delimiter=",", skiprows=1)[:, 2:].reshape(-1, 68, 2)
    opening = mouth_opening(shapes)
    face = synth_bundle["face"]
    closed = mouth_opening(aam.decode_landmarks(face, synth_bundle["closed"][None]))[0]
    opened = mouth_opening(aam.decode_landmarks(face, synth_bundle["opened"][None]))[0]
    n = int(signal.size / sr * FPS)
    pause = opening[n + 30 : n + int(3 * FPS) - 30]
    assert np.all(pause < closed + 0.15 * (opened - closed))
    for speech in (opening[:n], opening[n + int(3 * FPS) :]):
        assert np.percentile(speech, 75) > closed + 0.4 * (opened - closed)


def test_silence_only_gives_a_closed_mouth(capsys, tmp_path, model, synth_bundle):
    path = tmp_path / "silence.wav"
    write_wav(path, np.zeros(SR), SR)
    out = tmp_path / "silent.mp4"
    code, _, err = run(
        capsys,
        "synthesize",
        path,
        "-o",
        out,
        "--landmarks",
        tmp_path / "lm.npz",
        "--model",
        model,
        "-q",
    )
    assert code == EXIT_OK, err
    check_video(out, 1.0)
    with np.load(tmp_path / "lm.npz") as data:
        opening = mouth_opening(data["landmarks"])
    closed = mouth_opening(
        aam.decode_landmarks(synth_bundle["face"], synth_bundle["closed"][None])
    )[0]
    assert np.allclose(opening[5:-5], closed, atol=0.3)  # (network edge frames aside)


# ---------------------------------------------------------------------------- errors


def test_bad_input_gives_one_line_and_exit_2(
    capsys, tmp_path, model, synth_bundle, monkeypatch, speechlike
):
    good = tmp_path / "ok.wav"
    write_wav(good, speechlike(np.random.default_rng(0), 0.5), SR)
    text = tmp_path / "notes.wav"
    text.write_text("this is not audio\n")
    empty = tmp_path / "empty.wav"
    sf.write(empty, np.zeros(0, np.float32), SR)
    mute_video = tmp_path / "mute.mp4"
    write_video(mute_video, np.zeros((10, 32, 32, 3), np.uint8), 30.0)
    bad_json = tmp_path / "badmodel"
    bad_json.mkdir()
    (bad_json / "model.json").write_text("{")
    old = tmp_path / "oldmodel"
    old.mkdir()
    (old / "model.json").write_text(
        json.dumps({"format": "talkinghead-model-bundle", "version": 0})
    )
    out = tmp_path / "o.mp4"
    cases = {
        "no such file": ["synthesize", tmp_path / "missing.wav", "-o", out, "--model", model],
        "cannot read audio": ["synthesize", text, "-o", out, "--model", model],
        "empty": ["synthesize", empty, "-o", out, "--model", model],
        "no audio track": ["synthesize", mute_video, "-o", out, "--model", model],
        "make reproduce": ["synthesize", good, "-o", out, "--model", tmp_path / "nomodel"],
        "corrupt": ["synthesize", good, "-o", out, "--model", bad_json],
        "version 0": ["synthesize", good, "-o", out, "--model", old],
        "no causal network": [
            "synthesize",
            good,
            "-o",
            out,
            "--causal",
            "--model",
            synth_bundle["no_causal"],
        ],
        "WIDTHxHEIGHT": ["synthesize", good, "-o", out, "--size", "big", "--model", model],
        ".mp4 or .avi": ["synthesize", good, "-o", tmp_path / "o.gif", "--model", model],
        "nothing to write": ["synthesize", good, "--no-video", "--model", model],
        "give -o": ["synthesize", good, "--model", model],
        "frame rate": ["synthesize", good, "-o", out, "--fps", "0", "--model", model],
        "chunk-ms": ["stream", good, "-o", out, "--chunk-ms", "0", "--model", model],
    }
    for expected, argv in cases.items():
        code, stdout, err = run(capsys, *argv)
        assert code == EXIT_BAD_INPUT, (expected, err)
        assert expected in err, (expected, err)
        assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
        assert not out.exists()
    monkeypatch.setenv("TALKINGHEAD_MODEL", str(tmp_path / "envmodel"))
    code, _, err = run(capsys, "synthesize", good, "-o", out)
    assert code == EXIT_BAD_INPUT and "envmodel" in err


def test_internal_errors_are_one_line_exit_1(capsys, tmp_path, model, monkeypatch):
    import talkinghead.synthesize as synth

    def broken(*args, **kwargs):
        raise RuntimeError("boom\nsecond line")

    monkeypatch.setattr(synth, "synthesize", broken)
    good = tmp_path / "ok.wav"
    write_wav(good, np.zeros(SR // 4), SR)
    code, _, err = run(capsys, "synthesize", good, "-o", tmp_path / "o.mp4", "--model", model)
    assert code == 1 and "RuntimeError: boom" in err and len(err.strip().splitlines()) == 1


# ---------------------------------------------------------------------------- streaming


def test_stream_command_matches_the_causal_synthesis(capsys, tmp_path, model, arctic_path):
    signal, sr = load_audio(arctic_path)
    code, _, err = run(
        capsys,
        "synthesize",
        arctic_path,
        "--causal",
        "--no-video",
        "--codes",
        tmp_path / "offline.npz",
        "--model",
        model,
    )
    assert code == EXIT_OK, err
    out = tmp_path / "live.mp4"
    code, stdout, err = run(
        capsys,
        "stream",
        arctic_path,
        "-o",
        out,
        "--codes",
        tmp_path / "live.npz",
        "--landmarks",
        tmp_path / "live_lm.csv",
        "--chunk-ms",
        40,
        "--model",
        model,
        "--latency-json",
        tmp_path / "latency.json",
    )
    assert code == EXIT_OK, err
    assert "algorithmic latency" in stdout and "audio in -> frame out" in stdout
    check_video(out, signal.size / sr, audio_of=signal)
    with np.load(tmp_path / "offline.npz") as a, np.load(tmp_path / "live.npz") as b:
        np.testing.assert_allclose(b["codes"], a["codes"], rtol=0, atol=1e-4)
    record = json.loads((tmp_path / "latency.json").read_text())
    assert record["mode"] == "exact" and record["chunk_ms"] == pytest.approx(40.0)
    assert record["end_to_end_p50_ms"] >= record["algorithmic_ms"] - 1000 / FPS


# ---------------------------------------------------------------------------- memory

_PEAK = """
import resource, sys
from talkinghead.cli import main
code = main(sys.argv[1:])
own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(code, own)
"""


def test_memory_does_not_grow_with_the_length_of_the_input(tmp_path, model, speechlike):
    """Peak RSS for 1 and 4 minutes of speech, in fresh processes. Frames are 320x256 at
    5 fps: had the 1200 frames of the long run been kept, that alone would add 295 MB."""
    rng = np.random.default_rng(7)
    peaks = {}
    for minutes in (1, 4):
        path = tmp_path / f"talk{minutes}.wav"
        write_wav(path, np.concatenate([speechlike(rng, 30.0)] * (2 * minutes)), SR)
        proc = subprocess.run(
            [
                sys.executable,
                "-c",
                _PEAK,
                "synthesize",
                str(path),
                "-o",
                str(tmp_path / f"v{minutes}.mp4"),
                "--model",
                model,
                "--fps",
                "5",
                "--size",
                "320x256",
                "-q",
            ],
            capture_output=True,
            text=True,
            env={**os.environ, "OMP_NUM_THREADS": "1"},
        )
        assert proc.returncode == 0, proc.stderr
        code, kilobytes = proc.stdout.split()
        assert code == "0"
        peaks[minutes] = int(kilobytes) / 1024
        assert probe_video(tmp_path / f"v{minutes}.mp4")["n_frames"] == 300 * minutes
    growth = peaks[4] - peaks[1]
    # 3 more minutes of 16 kHz audio are 11 MB per float32 copy; a few copies are fine
    assert growth < 80, peaks


def test_numba_cache_falls_back_to_a_temporary_folder(monkeypatch):
    """With neither the package folder nor the home cache writable, numba would stop with
    "cannot cache function"; the command line points its cache at the temporary folder."""
    import tempfile

    from talkinghead import numerics

    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.delitem(sys.modules, "numba", raising=False)  # (as before numba is imported)
    monkeypatch.setattr(numerics, "writable_dir", lambda folder: False)
    numerics.numba_cache_fallback()
    assert os.environ["NUMBA_CACHE_DIR"].startswith(tempfile.gettempdir())
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    monkeypatch.setattr(numerics, "writable_dir", lambda folder: True)
    numerics.numba_cache_fallback()
    assert "NUMBA_CACHE_DIR" not in os.environ
