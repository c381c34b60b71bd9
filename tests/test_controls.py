"""The user controls (talkinghead.controls): neutral is the network's output byte for byte,
each control moves what it names, blinks land in pauses, ranges are checked."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from talkinghead.errors import InputError

SR, FPS = 16000, 60.0  # the conftest bundle's


@pytest.fixture(scope="module")
def speech(speechlike):
    """Speech-like bursts with pauses, 4 s at 16 kHz."""
    return speechlike(np.random.default_rng(11), 4.0)


@pytest.fixture(scope="module")
def data(bundle):
    from talkinghead.controls import bundle_control_data

    return bundle_control_data(bundle)


def _landmarks(bundle, codes):
    from talkinghead import aam

    return aam.decode_landmarks(bundle.aam, codes)


def _eye_opening(points):
    upper, lower = points[..., [37, 38, 43, 44], 1], points[..., [41, 40, 47, 46], 1]
    return np.mean(lower - upper, axis=-1)


def test_neutral_controls_give_todays_bytes(bundle, synth_bundle, speech, tmp_path):
    """Codes, both tables and the MP4: byte for byte the same with neutral controls given
    (library and command line) as without any."""
    from talkinghead.cli import main
    from talkinghead.controls import Controls
    from talkinghead.synthesize import synthesize

    wav = tmp_path / "speech.wav"
    import soundfile

    soundfile.write(wav, speech, SR, subtype="FLOAT")
    runs = {}
    for name, controls in (("none", None), ("neutral", Controls())):
        out = tmp_path / name
        out.mkdir()
        result = synthesize(
            wav,
            bundle,
            video=out / "v.mp4",
            codes_path=out / "c.csv",
            landmarks_path=out / "l.csv",
            controls=controls,
            progress=False,
        )
        runs[name] = result.codes
    out = tmp_path / "cli"
    out.mkdir()
    argv = ["synthesize", str(wav), "-o", str(out / "v.mp4"), "--codes", str(out / "c.csv")]
    argv += ["--landmarks", str(out / "l.csv"), "--model", str(synth_bundle["bundle"]), "-q"]
    argv += ["--expression", "1", "--mouth-open", "0", "--blinks", "off", "--head-motion", "1"]
    assert main(argv) == 0
    np.testing.assert_array_equal(runs["none"], runs["neutral"])
    for file in ("v.mp4", "c.csv", "l.csv"):
        ref = (tmp_path / "none" / file).read_bytes()
        assert (tmp_path / "neutral" / file).read_bytes() == ref, file
        assert (out / file).read_bytes() == ref, file
    # and a control that is not neutral does change them
    moved = synthesize(wav, bundle, controls=Controls(mouth_open=0.1), progress=False)
    assert not np.array_equal(moved.codes, runs["none"])


def test_expression_and_head_motion_zero_give_the_neutral_code(bundle, data, speech):
    from talkinghead.controls import Controls, apply_controls
    from talkinghead.synthesize import speech_codes

    codes = speech_codes(bundle, speech, SR)
    flat = apply_controls(codes, data, Controls(expression=0.0, head_motion=0.0), FPS)
    np.testing.assert_allclose(flat, np.tile(data.neutral, (len(codes), 1)), atol=1e-5)
    # expression 2: the deviation of the non-rigid shape and of the appearance doubles
    double = apply_controls(codes, data, Controls(expression=2.0), FPS)
    s = data.n_shape
    np.testing.assert_allclose(
        double[:, s:] - data.neutral[s:], 2 * (codes[:, s:] - data.neutral[s:]), atol=1e-4
    )
    assert np.std(double[:, :s]) > 1.5 * np.std(codes[:, :s])


def test_upper_and_lower_face_act_on_their_own_points(bundle, data, speech):
    from talkinghead.controls import UPPER_FACE, Controls, apply_controls
    from talkinghead.synthesize import speech_codes

    codes = speech_codes(bundle, speech, SR)
    neutral = _landmarks(bundle, data.neutral[None])[0]
    upper = np.zeros(68, bool)
    upper[list(UPPER_FACE)] = True

    def motion(c):
        pts = _landmarks(bundle, c) - neutral
        return np.abs(pts[:, upper]).mean(), np.abs(pts[:, ~upper]).mean()

    base_up, base_low = motion(apply_controls(codes, data, Controls(head_motion=0), FPS))
    no_lower = motion(apply_controls(codes, data, Controls(lower_face=0.0, head_motion=0), FPS))
    no_upper = motion(apply_controls(codes, data, Controls(upper_face=0.0, head_motion=0), FPS))
    # (the least-squares projection through the AAM's 8 shape components: on the test AAM
    # these couple the brows with the mouth, so each region moves its own points most)
    assert no_lower[1] < 0.5 * base_low  # the mouth and jaw all but stop
    assert no_lower[1] / base_low < no_lower[0] / base_up
    assert no_upper[0] / base_up < no_upper[1] / base_low < 1.0
    assert no_upper[0] < 0.9 * base_up


def test_mouth_open_offset_opens_the_lips(bundle, data, speech):
    from talkinghead.controls import Controls, apply_controls
    from talkinghead.landmarks import interocular_distance, mouth_opening
    from talkinghead.synthesize import speech_codes

    codes = speech_codes(bundle, speech, SR)
    base = mouth_opening(_landmarks(bundle, codes))
    iod = interocular_distance(_landmarks(bundle, data.neutral[None])[0])
    for offset in (-0.05, 0.05, 0.1):
        moved = apply_controls(codes, data, Controls(mouth_open=offset), FPS)
        gain = mouth_opening(_landmarks(bundle, moved)) - base
        room = base / iod > 0.06  # (closing stops where the lips meet)
        np.testing.assert_allclose(gain[room] / iod, offset, rtol=0.05)  # (IOD in pixels)
    shut = apply_controls(codes, data, Controls(mouth_open=-0.1), FPS)
    assert mouth_opening(_landmarks(bundle, shut)).min() > -1e-3 * iod  # the lips never cross


def test_head_motion_scales_the_affine_part(bundle, data, speech):
    from talkinghead.controls import Controls, _affine_fields, apply_controls
    from talkinghead.synthesize import speech_codes

    codes = speech_codes(bundle, speech, SR)
    affine = _affine_fields(data.mean_shape)
    proj = affine @ np.linalg.pinv(affine)

    def rigid(c):
        disp = ((c[:, : data.n_shape] - data.neutral[: data.n_shape]) @ data.basis.T).T
        return np.linalg.norm(proj @ disp)

    base = rigid(codes)
    assert base > 0
    assert rigid(apply_controls(codes, data, Controls(head_motion=0.0), FPS)) < 0.5 * base
    assert rigid(apply_controls(codes, data, Controls(head_motion=2.0), FPS)) > 1.5 * base


def test_natural_blinks_close_the_eyes_in_pauses(bundle, data, speechlike):
    from talkinghead.controls import (
        PAUSE_DBFS,
        Controller,
        Controls,
        frame_levels_db,
    )
    from talkinghead.synthesize import speech_codes

    signal = speechlike(np.random.default_rng(3), 30.0)
    codes = speech_codes(bundle, signal, SR)
    levels = frame_levels_db(signal, SR, len(codes), FPS)
    controller = Controller(data, Controls(blinks="natural", blink_rate=20.0), FPS)
    blinked = controller.process(codes, levels, lookahead=True)
    starts = controller.planner.starts
    assert 7 <= len(starts) <= 13, starts  # 20 a minute over 30 s
    eyes_before = _eye_opening(_landmarks(bundle, codes))
    eyes_after = _eye_opening(_landmarks(bundle, blinked))
    closing = eyes_before - eyes_after
    in_blink = np.zeros(len(codes), bool)
    for s in starts:
        in_blink[s : s + len(controller.planner.envelope)] = True
    assert closing[~in_blink].max() < 1e-3  # the eyes move only in blinks
    for s in starts:  # each blink closes the eyes fully, without the lids crossing
        window = slice(s, s + len(controller.planner.envelope))
        assert eyes_after[window].min() < 0.02 * eyes_before[window].mean()
        assert eyes_after[window].min() > -1e-3 * eyes_before[window].mean()
    pause = levels < PAUSE_DBFS
    closure = controller.closed_mouth(codes) & ~pause
    for s in starts:  # in a pause, or at least never on a closed-mouth consonant
        assert not closure[s : s + len(controller.planner.envelope)].any()
    assert np.mean([pause[s] for s in starts]) >= 0.8
    # seeded: the same blinks again
    again = Controller(data, Controls(blinks="natural"), FPS).process(codes, levels, True)
    np.testing.assert_array_equal(again, blinked)


def test_streamed_controls_equal_offline(bundle, data, speech):
    """The streamer applies the same controls as offline to the causal network's codes."""
    from talkinghead.controls import Controls, apply_controls, frame_levels_db
    from talkinghead.streaming import Streamer, stream_signal
    from talkinghead.synthesize import speech_codes

    raw = speech_codes(bundle, speech, SR, causal=True)
    controls = Controls(expression=1.5, lower_face=0.7, mouth_open=0.05, head_motion=0.5)
    frames = list(stream_signal(Streamer(bundle, controls=controls), speech, SR // 100))
    streamed = np.stack([f.code for f in frames])
    np.testing.assert_allclose(streamed, apply_controls(raw, data, controls, FPS), atol=2e-4)
    # blinks: the streamer's levels equal the offline ones, so the blinks start alike
    blinks = Controls(blinks="natural", blink_rate=40)
    frames = list(stream_signal(Streamer(bundle, controls=blinks), speech, SR // 100))
    levels = frame_levels_db(speech, SR, len(raw), FPS)
    from talkinghead.controls import Controller

    offline = Controller(data, blinks, FPS)
    expected = offline.process(raw, levels)  # (no look-ahead, as streaming)
    np.testing.assert_allclose(np.stack([f.code for f in frames]), expected, atol=2e-4)
    assert offline.planner.starts


def test_emotion_override_needs_the_bundle_data(bundle, synth_bundle, tmp_path, speech):
    from talkinghead.bundle import load_bundle, write_bundle
    from talkinghead.controls import (
        Controls,
        bundle_control_data,
        check_controls,
        control_data_from_codes,
    )
    from talkinghead.synthesize import speech_codes, synthesize

    with pytest.raises(InputError, match="no per-emotion codes"):
        check_controls(bundle, Controls(emotion="happy"))
    codes = speech_codes(bundle, speech, SR)
    rng = np.random.default_rng(0)
    clips = [codes + rng.normal(0, 0.1, codes.shape) for _ in range(3)]
    clips[1] += 1.0
    extra = control_data_from_codes(clips, ["neutral", "happy", "sad"])
    net, meta = bundle.network, bundle.network_meta
    folder = write_bundle(
        tmp_path / "with_controls",
        (net, meta),
        bundle.aam,
        (bundle.causal, bundle.causal_meta),
        controls=extra,
        sample_rate=SR,
    )
    rich = load_bundle(folder)
    assert rich.controls["emotions"] == ["happy", "neutral", "sad"]
    data = bundle_control_data(rich)
    np.testing.assert_allclose(data.neutral, clips[0].mean(axis=0))
    plain = synthesize((speech, SR), rich, progress=False)
    happy = synthesize((speech, SR), rich, controls=Controls(emotion="happy", emotion_strength=0.5))
    shift = 0.5 * (data.emotions["happy"] - data.neutral)
    np.testing.assert_allclose(
        happy.codes - plain.codes, np.tile(shift, (len(plain.codes), 1)), atol=1e-4
    )
    with pytest.raises(InputError, match="expected one of happy, neutral, sad"):
        check_controls(rich, Controls(emotion="angry"))
    # a damaged controls.npz is named; an old bundle (no "controls" key) still loads
    (folder / "controls.npz").write_bytes(b"not npz")
    with pytest.raises(InputError, match="controls.npz"):
        load_bundle(folder)
    assert load_bundle(synth_bundle["bundle"]).controls is None


@pytest.mark.parametrize(
    "flag, value, expected",
    [
        ("--expression", "4", "--expression 4: expected a number in [0, 3]"),
        ("--mouth-open", "-1", "--mouth-open -1: expected a number in [-0.1, 0.3]"),
        ("--blink-rate", "0", "--blink-rate 0: expected a number in [1, 60]"),
        ("--blink-strength", "nan", "--blink-strength nan: expected a number in [0, 1]"),
        ("--head-motion", "-0.5", "--head-motion -0.5: expected a number in [0, 3]"),
    ],
)
def test_out_of_range_flags_get_one_line(synth_bundle, tmp_path, capsys, flag, value, expected):
    from talkinghead.cli import EXIT_BAD_INPUT, main

    wav = tmp_path / "x.wav"
    wav.write_bytes(b"")
    for command in ("synthesize", "stream"):
        argv = [command, str(wav), "-o", str(tmp_path / "o.mp4"), flag, value]
        assert main(argv + ["--model", str(synth_bundle["bundle"])]) == EXIT_BAD_INPUT
        err = capsys.readouterr().err.strip().splitlines()
        assert err == [f"talkinghead: error: {expected}"]
    assert not (tmp_path / "o.mp4").exists()


def test_stream_command_applies_the_controls(bundle, data, synth_bundle, speech, tmp_path):
    """`stream --mouth-open`: the codes table is the network's plus the mouth code."""
    import soundfile

    from talkinghead.cli import main
    from talkinghead.outputs import read_codes

    wav = tmp_path / "speech.wav"
    soundfile.write(wav, speech, SR, subtype="FLOAT")
    tables = {}
    for name, extra in (("plain", []), ("open", ["--mouth-open", "0.1"])):
        out = tmp_path / f"{name}.npz"
        argv = ["stream", str(wav), "--no-video", "--codes", str(out), "-q"]
        assert main([*argv, "--model", str(synth_bundle["bundle"]), *extra]) == 0
        tables[name] = read_codes(out)[0]
    # neutral flags given: the same bytes as none (codes table and video)
    files = {}
    for name, extra in (("none", []), ("neutral", ["--expression", "1", "--blinks", "off"])):
        out = tmp_path / name
        argv = ["stream", str(wav), "-o", str(out) + ".mp4", "--codes", str(out) + ".csv", "-q"]
        assert main([*argv, "--model", str(synth_bundle["bundle"]), *extra]) == 0
        files[name] = [Path(str(out) + s).read_bytes() for s in (".mp4", ".csv")]
    assert files["none"] == files["neutral"]
    shift = tables["open"] - tables["plain"]
    expected = np.concatenate([0.1 * data.mouth_code, np.zeros(len(data.neutral) - data.n_shape)])
    np.testing.assert_allclose(shift, np.tile(expected, (len(shift), 1)), atol=1e-4)


def test_corpus_control_data_from_the_training_clips(tmp_path):
    from talkinghead.controls import corpus_control_data, load_control_data, save_control_data

    rng = np.random.default_rng(0)
    paths, split, means = [], {}, {}
    for clip, offset, part in (
        ("n1", 0.0, "train"),
        ("n2", 0.2, "train"),
        ("h1", 1.0, "train"),
        ("h2", 9.0, "test"),
        ("sa1", -1.0, "train"),
    ):
        codes = offset + rng.normal(0, 0.01, (30, 16))
        np.savez(tmp_path / f"{clip}.npz", codes=codes)
        paths.append(tmp_path / f"{clip}.npz")
        split[clip] = part
        means[clip] = codes.mean(axis=0)
    data = corpus_control_data(paths, split)
    assert list(data["emotions"]) == ["happiness", "neutral", "sadness"]
    np.testing.assert_allclose(data["neutral"], (means["n1"] + means["n2"]) / 2)
    np.testing.assert_allclose(data["emotion_codes"][0], means["h1"])  # (h2 is a test clip)
    back = load_control_data(save_control_data(tmp_path / "controls.npz", data), 16)
    assert back["emotions"] == ["happiness", "neutral", "sadness"]
    # clips without emotion labels: the neutral code is the mean of all, no emotions
    np.savez(tmp_path / "clip_a.npz", codes=np.ones((5, 16)))
    bare = corpus_control_data([tmp_path / "clip_a.npz"], {"clip_a": "train"})
    assert len(bare["emotions"]) == 0 and bare["emotion_codes"].shape == (0, 16)
    np.testing.assert_allclose(bare["neutral"], 1.0)
    assert load_control_data(save_control_data(tmp_path / "c2.npz", bare), 16)["emotions"] == []
