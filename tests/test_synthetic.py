"""The synthetic SAVEE-shaped corpus: plan, speech prosody, face motion, files."""

from __future__ import annotations

import filecmp
from pathlib import Path

import numpy as np
import pytest

from talkinghead.audio import load_audio
from talkinghead.errors import InputError
from talkinghead.landmarks import mouth_opening, read_pts, validate_shape
from talkinghead.simulated import (
    ClipPlan,
    check_tts,
    clip_paths,
    generate_clip,
    measure_f0,
    plan_clip,
    plan_corpus,
    rms_db,
    write_transcripts,
)
from talkinghead.video import probe_video, read_video

TEXT = "Bob paints yellow boats."  # about a second of speech
STRESSED = 2  # "yellow"
SHORT = dict(lead_silence_s=0.15, trail_silence_s=0.15)
FPS, SIZE, SR = 60, (320, 256), 44100


def _read_lab(path: Path) -> list[tuple[int, int, str]]:
    rows = []
    for line in path.read_text().splitlines():
        start, end, phone = line.split()
        rows.append((int(start), int(end), phone))
    return rows


def _word_stats(root: Path, plan: ClipPlan, word: int) -> tuple[float, float, float, float]:
    """(loudness dB, F0 semitones) of ``word`` and of the clip's other words, from the wav."""
    signal, sr = load_audio(clip_paths(root, plan)["audio"])
    gt = np.load(clip_paths(root, plan)["ground_truth"])
    spans = gt["word_times"]
    times = np.arange(0.0, len(signal) / sr, 0.005)
    loud = rms_db(signal, sr, times)
    f0 = measure_f0(signal, sr, times)
    voiced = f0 > 0

    def stats(mask: np.ndarray) -> tuple[float, float]:
        sel = mask & voiced
        return float(np.mean(loud[sel])), float(np.mean(12 * np.log2(f0[sel])))

    in_word = (times >= spans[word, 0]) & (times < spans[word, 1])
    others = np.zeros_like(in_word)
    for k, (a, b) in enumerate(spans):
        if k != word:
            others |= (times >= a) & (times < b)
    return (*stats(in_word), *stats(others))


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> dict:
    """Five tiny clips (about 1.3 s each) generated once for the module."""
    root = tmp_path_factory.mktemp("syn")
    plans = {
        "stressed": plan_clip(TEXT, "happiness", number=1, stressed_words=(STRESSED,), **SHORT),
        "plain": plan_clip(TEXT, "happiness", number=2, stressed_words=(), **SHORT),
        "other_seed": plan_clip(TEXT, "happiness", number=1, seed=7, **SHORT),
        # the categories' typical voices (affect 0: no within-category intensity shift)
        "anger": plan_clip(TEXT, "anger", number=1, stressed_words=(), affect=0.0, **SHORT),
        "sadness": plan_clip(TEXT, "sadness", number=1, stressed_words=(), affect=0.0, **SHORT),
    }
    roots = {"other_seed": root / "seed7"}
    summaries = {}
    for name, plan in plans.items():
        summaries[name] = generate_clip(
            roots.get(name, root),
            plan,
            fps=FPS,
            size=SIZE,
            sr=SR,
            annotate_frames=6,
            annotator_noise_px=1.0,
            is_training=name != "sadness",
        )
    return {"root": root, "roots": roots, "plans": plans, "summaries": summaries}


def _root(tiny: dict, name: str) -> Path:
    return tiny["roots"].get(name, tiny["root"])


# ------------------------------------------------------------------------------ plan


def test_default_plan_is_savee_shaped():
    plan = plan_corpus()
    assert len(plan) == 120
    counts = {}
    for p in plan:
        counts[p.emotion_code] = counts.get(p.emotion_code, 0) + 1
    assert counts == {"a": 15, "d": 15, "f": 15, "h": 15, "n": 30, "sa": 15, "su": 15}
    ids = [p.clip_id for p in plan]
    assert ids[:2] == ["a1", "a2"] and "sa15" in ids and "n30" in ids
    assert {p.audio_stem for p in plan} >= {"a01", "sa15", "n30"}
    by_id = {p.clip_id: p for p in plan}
    # Common sentences are spoken in every emotion; specific ones again in neutral.
    for k in (1, 2, 3):
        assert len({by_id[f"{e}{k}"].text for e in ("a", "d", "f", "h", "n", "sa", "su")}) == 1
    neutral_texts = {by_id[f"n{k}"].text for k in range(1, 31)}
    assert by_id["a4"].text in neutral_texts and by_id["su5"].text in neutral_texts
    texts = [p.text for p in plan]
    assert len(set(texts)) < len(texts)  # shared texts spoken with different emotions
    assert len({(p.text, p.emotion) for p in plan}) == 120  # but never twice the same way
    assert sum(p.split == "train" for p in plan) == 108
    assert sum(p.split == "test" for p in plan) == 6
    # Every clip stresses one or two of its own words.
    assert all(1 <= len(p.stressed_words) <= 2 for p in plan)
    assert all(max(p.stressed_words) < len(p.words) for p in plan)


def test_plan_text_fixed_prosody_seeded():
    a, b, a_again = plan_corpus(seed=0), plan_corpus(seed=1), plan_corpus(seed=0)
    assert [p.text for p in a] == [p.text for p in b]
    assert a == a_again
    assert [p.prosody for p in a] != [p.prosody for p in b]
    assert len({p.seed for p in a}) == 120


def test_emotion_rules_order_pitch_and_rate():
    plan = plan_corpus(seed=3)

    def mean(code: str, attr: str) -> float:
        return float(np.mean([getattr(p.prosody, attr) for p in plan if p.emotion_code == code]))

    assert mean("f", "f0_mean_hz") > mean("n", "f0_mean_hz") > mean("d", "f0_mean_hz")
    assert mean("a", "gain_db") > mean("n", "gain_db") > mean("sa", "gain_db")
    assert (
        mean("d", "duration_stretch")
        > mean("n", "duration_stretch")
        > mean("f", "duration_stretch")
    )
    assert mean("su", "terminal_st") > 0 > mean("d", "terminal_st")


def test_short_sentences_for_tiny_corpora():
    plan = plan_corpus(n_per_emotion=2, n_neutral=3, n_val=1, n_test=1, sentences="short")
    assert len(plan) == 15
    assert all(len(p.words) <= 4 for p in plan)
    assert len({p.text for p in plan if p.number == 1}) == 1  # shared by all emotions


def test_write_transcripts_needs_no_audio(tmp_path):
    plan = plan_corpus(n_per_emotion=2, n_neutral=3, n_val=1, n_test=1)
    path = write_transcripts(tmp_path / "corpus", plan)
    lines = path.read_text().splitlines()
    assert lines[0] == "clip\ttext"
    assert len(lines) == 1 + len(plan)
    assert lines[1] == f"a1\t{plan[0].text}"
    assert not (tmp_path / "corpus" / "AudioData").exists()


@pytest.mark.parametrize(
    "call",
    [
        lambda: plan_corpus(n_per_emotion=0, n_neutral=0),
        lambda: plan_corpus(n_per_emotion=-1),
        lambda: plan_corpus(speaker="a/b"),
        lambda: plan_corpus(lead_silence_s=0.0),
        lambda: plan_corpus(n_per_emotion=1, n_neutral=1, n_val=4, n_test=4),
        lambda: plan_corpus(sentences="long"),
        lambda: plan_clip(TEXT, "joy"),
        lambda: plan_clip("...", "anger"),
        lambda: plan_clip(TEXT, "anger", stressed_words=(9,)),
        lambda: plan_clip(TEXT, split="holdout"),
        lambda: write_transcripts("/tmp/unused-root", []),
    ],
)
def test_bad_plan_values_raise(call):
    with pytest.raises(InputError):
        call()


@pytest.mark.parametrize(
    "options",
    [
        {"size": (32, 32)},
        {"size": (100, 256)},
        {"size": (321, 256)},
        {"fps": 0},
        {"sr": 100},
        {"annotate_frames": -1},
        {"annotator_noise_px": -0.5},
        {"face_height": 0.95},
    ],
)
def test_bad_generate_values_raise(tmp_path, options):
    with pytest.raises(InputError):
        generate_clip(tmp_path, plan_clip(TEXT, **SHORT), **options)
    assert not any(tmp_path.iterdir())


def test_missing_festival_is_a_clear_input_error(monkeypatch):
    from talkinghead.simulated import speech

    monkeypatch.setattr(speech, "_festival_exe", lambda: None)
    with pytest.raises(InputError, match="Festival not found: install festival festvox-kallpc16k"):
        check_tts()


# ------------------------------------------------------------------------------ clips


def test_files_in_savee_layout(tiny):
    root, plan = tiny["root"], tiny["plans"]["stressed"]
    assert (root / "AudioVisualClip" / "SYN" / "h1.avi").is_file()
    assert (root / "AudioData" / "SYN" / "h01.wav").is_file()
    assert (root / "PhoneLabels" / "SYN" / "h01.lab").is_file()
    assert (root / "GroundTruth" / "SYN" / "h1.npz").is_file()
    pts = sorted((root / "Landmarks" / "SYN" / "h1").glob("*.pts"))
    assert len(pts) == 6 and all(len(p.stem) == 5 for p in pts)
    # Non-training clips carry no annotations.
    assert not clip_paths(root, tiny["plans"]["sadness"])["landmarks"].exists()
    gt = np.load(clip_paths(root, plan)["ground_truth"])
    n = tiny["summaries"]["stressed"]["n_frames"]
    assert gt["landmarks"].shape == (n, 68, 2) and gt["landmarks"].dtype == np.float32
    assert gt["loudness_db"].shape == gt["f0_hz"].shape == (n,)
    assert list(gt["stressed_word_index"]) == [STRESSED]
    assert str(gt["stressed_words"][0]) == "yellow"
    # Annotations are the true landmarks of those frames plus small noise.
    frames = [int(p.stem) for p in pts]
    noise = np.array([read_pts(p) for p in pts]) - gt["landmarks"][frames]
    assert 0.5 < noise.std() < 1.5


def test_labels_cover_the_audio(tiny):
    for name, plan in tiny["plans"].items():
        paths = clip_paths(_root(tiny, name), plan)
        signal, sr = load_audio(paths["audio"])
        rows = _read_lab(paths["labels"])
        assert rows[0][0] == 0
        assert all(a[1] == b[0] for a, b in zip(rows, rows[1:], strict=False))
        assert all(end > start for start, end, _ in rows)
        assert abs(rows[-1][1] - len(signal) / sr * 1e7) <= 1
        assert rows[0][2] == rows[-1][2] == "pau"
        assert len({p for _, _, p in rows}) > 5


def test_video_reads_back_and_matches_audio(tiny):
    paths = clip_paths(tiny["root"], tiny["plans"]["stressed"])
    frames, fps = read_video(paths["video"])
    assert fps == pytest.approx(60.0)
    assert frames.shape[1:] == (256, 320, 3)
    signal, sr = load_audio(paths["audio"])
    assert sr == 44100
    assert abs(len(frames) / fps - len(signal) / sr) <= 1 / fps
    assert probe_video(paths["video"])["size"] == (320, 256)
    # The rendered mouth opens: inside the inner lips of the widest-open frame the
    # picture is much darker than the same place in the first (closed) frame.
    import cv2

    gt = np.load(paths["ground_truth"])
    opening = mouth_opening(gt["landmarks"])
    widest = int(np.argmax(opening))
    assert opening[widest] > opening[0] + 5
    mask = np.zeros(frames.shape[1:3], np.uint8)
    inner = np.round(gt["landmarks"][widest, 60:68]).astype(np.int32)
    cv2.fillPoly(mask, [inner], 1)
    mask = cv2.erode(mask, np.ones((3, 3), np.uint8)).astype(bool)
    assert mask.sum() > 20
    grey = frames.mean(axis=3)  # (the upper teeth show too: compare the darker part)
    assert np.percentile(grey[widest][mask], 30) < np.percentile(grey[0][mask], 30) - 20


def test_landmarks_stay_inside_the_frame(tiny):
    for name, plan in tiny["plans"].items():
        gt = np.load(clip_paths(_root(tiny, name), plan)["ground_truth"])
        for i, shape in enumerate(gt["landmarks"]):
            validate_shape(shape, (SIZE[1], SIZE[0]), where=f"{name} frame {i}")


def test_warp_never_folds_over(tiny):
    from talkinghead.simulated.face import anchor_depths, project_head, takeo
    from talkinghead.simulated.render import FaceRenderer, build_canvas, face_layout

    photo, points = takeo()
    canvas, neutral = build_canvas(photo, points, face_layout(points, SIZE))
    renderer = FaceRenderer(canvas, neutral)
    reference = np.sign(renderer.signed_areas(renderer.source))
    for name, plan in tiny["plans"].items():
        gt = np.load(clip_paths(_root(tiny, name), plan)["ground_truth"])
        depth = anchor_depths(gt["neutral_shape"], renderer.anchors, gt["point_depth"])
        anchors = project_head(renderer.anchors, depth, gt["head_pose"], gt["head_pivot"])
        for shape, moved in zip(gt["landmarks"], anchors, strict=True):
            areas = renderer.signed_areas(renderer.points(shape.astype(float), moved))
            assert np.all(np.sign(areas) == reference), name


def test_mouth_opening_follows_loudness(tiny):
    for name in ("stressed", "anger", "sadness"):
        paths = clip_paths(tiny["root"], tiny["plans"][name])
        signal, sr = load_audio(paths["audio"])
        gt = np.load(paths["ground_truth"])
        times = (np.arange(len(gt["landmarks"])) + 0.5) / FPS
        loudness = rms_db(signal, sr, times)
        envelope = np.maximum(loudness, loudness.max() - 40)  # ignore the noise floor
        r = np.corrcoef(mouth_opening(gt["landmarks"]), envelope)[0, 1]
        assert r > 0.3, (name, r)


def test_stressed_word_is_louder_and_higher(tiny):
    root = tiny["root"]
    loud_s, st_s, loud_o, st_o = _word_stats(root, tiny["plans"]["stressed"], STRESSED)
    loud_p, st_p, loud_po, st_po = _word_stats(root, tiny["plans"]["plain"], STRESSED)
    # Relative to the other words of the same clip, the stressed word gains loudness and
    # pitch compared with the same word unstressed in the same text and emotion.
    assert (loud_s - loud_o) - (loud_p - loud_po) > 2.0
    assert (st_s - st_o) - (st_p - st_po) > 1.5
    gt = np.load(clip_paths(root, tiny["plans"]["stressed"])["ground_truth"])
    start, end = gt["stressed_word_times"][0]
    assert gt["word_times"][STRESSED].tolist() == pytest.approx([start, end])


def test_same_text_and_emotion_differ(tiny):
    a = clip_paths(tiny["root"], tiny["plans"]["stressed"])
    b = clip_paths(_root(tiny, "other_seed"), tiny["plans"]["other_seed"])
    assert tiny["plans"]["stressed"].text == tiny["plans"]["other_seed"].text
    sig_a, sr = load_audio(a["audio"])
    sig_b, _ = load_audio(b["audio"])
    # Compare F0 contours on a common normalised time axis.
    grid = np.linspace(0.1, 0.9, 200)
    f0_a = measure_f0(sig_a, sr, grid * len(sig_a) / sr)
    f0_b = measure_f0(sig_b, sr, grid * len(sig_b) / sr)
    both = (f0_a > 0) & (f0_b > 0)
    assert both.sum() > 20
    assert np.mean(np.abs(12 * np.log2(f0_a[both] / f0_b[both]))) > 0.5
    lm_a = np.load(a["ground_truth"])["landmarks"]
    lm_b = np.load(b["ground_truth"])["landmarks"]
    n = min(len(lm_a), len(lm_b))
    assert np.abs(lm_a[:n] - lm_b[:n]).mean() > 0.3


def test_emotions_differ_in_pitch_loudness_and_rate(tiny):
    def measures(name: str) -> tuple[float, float, float]:
        paths = clip_paths(tiny["root"], tiny["plans"][name])
        signal, sr = load_audio(paths["audio"])
        times = np.arange(0.0, len(signal) / sr, 0.005)
        f0 = measure_f0(signal, sr, times)
        loud = rms_db(signal, sr, times)
        rows = _read_lab(paths["labels"])
        speech = sum(e - s for s, e, p in rows if p != "pau") / 1e7
        return float(np.median(f0[f0 > 0])), float(np.mean(loud[f0 > 0])), speech

    f0_a, loud_a, dur_a = measures("anger")
    f0_s, loud_s, dur_s = measures("sadness")
    assert 12 * np.log2(f0_a / f0_s) > 2.0
    assert loud_a - loud_s > 6.0
    assert dur_s > 1.1 * dur_a


def test_rerun_gives_identical_files(tiny, tmp_path):
    plan = tiny["plans"]["stressed"]
    generate_clip(
        tmp_path, plan, fps=FPS, size=SIZE, sr=SR, annotate_frames=6, annotator_noise_px=1.0,
        is_training=True,
    )  # fmt: skip
    first, second = clip_paths(tiny["root"], plan), clip_paths(tmp_path, plan)
    for key in ("video", "audio", "labels", "ground_truth"):
        assert filecmp.cmp(first[key], second[key], shallow=False), key
    names = sorted(p.name for p in first["landmarks"].iterdir())
    assert names == sorted(p.name for p in second["landmarks"].iterdir())
    for name in names:
        assert filecmp.cmp(first["landmarks"] / name, second["landmarks"] / name, shallow=False)
    assert not [p for p in tmp_path.rglob("*") if ".tmp" in p.name or ".part" in p.name]


def test_default_clip_is_savee_sized(tmp_path):
    plan = [p for p in plan_corpus() if p.clip_id == "n1"][0]
    summary = generate_clip(tmp_path, plan)
    assert 2.5 < summary["duration_s"] < 5.5
    assert summary["n_annotated"] == 50
    info = probe_video(clip_paths(tmp_path, plan)["video"])
    assert info["n_frames"] == summary["n_frames"] and info["size"] == (320, 256)
    assert len(list(clip_paths(tmp_path, plan)["landmarks"].glob("*.pts"))) == 50


def test_audio_covers_every_frame_at_a_fractional_rate(tmp_path):
    """At 16 kHz a 60 fps frame is 266.7 samples: the audio must still cover the last frame
    whole (else the paired frames lose one against the ground truth). Clips are generated
    until one has a frame count whose samples rounded to nearest would fall short."""
    import soundfile as sf

    from talkinghead.frames import frame_count

    for number in range(1, 9):
        plan = plan_clip(TEXT, "anger", number=number, stressed_words=(), **SHORT)
        summary = generate_clip(tmp_path, plan, fps=FPS, size=SIZE, sr=16000, annotate_frames=0)
        n = summary["n_frames"]
        frames = sf.info(str(clip_paths(tmp_path, plan)["audio"])).frames
        assert frame_count(frames, 16000, FPS, rounding="floor") == n
        if round(n * 16000 / FPS) < n * 16000 / FPS:  # the case that fell short
            return
    pytest.fail("no clip with a frame count that rounds down")


# ------------------------------------------------------------------------------ affect, head


def _fake_voice(n: int = 150, fps: float = FPS) -> dict:
    """What a face hears from a voice, made up (no synthesis): pauses at both ends, a
    voiced middle with an F0 contour that rises three times, loudness following it."""
    times = (np.arange(n) + 0.5) / fps
    span = (0.3, times[-1] - 0.3)
    speech = (times >= span[0]) & (times <= span[1])
    f0 = np.where(speech, 120 * 2 ** (2 * np.sin(2 * np.pi * 1.2 * times) / 12), 0.0)
    loud = np.where(speech, -30 + 3 * np.sin(2 * np.pi * 1.7 * times), -66.0)
    edges = np.linspace(span[0], span[1], 7)
    names = ("pau", "b", "aa", "t", "iy", "s", "ow", "pau")
    starts = np.concatenate([[0.0], edges])
    ends = np.concatenate([edges, [n / fps]])
    return {
        "loudness_db": loud.astype(np.float32),
        "loudness_lead_db": loud.astype(np.float32),
        "f0_hz": f0.astype(np.float32),
        "affect_shared": np.zeros(n, np.float32),
        "phone_names": np.array(names),
        "phone_starts": starts,
        "phone_ends": ends,
        "speech_span": np.array(span),
        "stressed_vowel_times": np.array([0.5 * (edges[1] + edges[2])]),
        "fps": np.array(fps),
    }


def _faces(rho: float, n_clips: int = 150) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(voice affect, face affect, head pose) of ``n_clips`` planned clips over fake voices."""
    from talkinghead.simulated import Couplings, clip_face
    from talkinghead.simulated.affect import affect_track, draw_drift
    from talkinghead.simulated.face import face_basis, takeo
    from talkinghead.simulated.render import build_canvas, face_layout

    photo, points = takeo()
    basis = face_basis(build_canvas(photo, points, face_layout(points, SIZE))[1])
    plans = plan_corpus(n_per_emotion=20, n_neutral=30, sentences="short", n_val=1, n_test=1)
    voices, faces, heads = [], [], []
    for plan in plans[:n_clips]:
        voice = _fake_voice()
        times = (np.arange(voice["f0_hz"].size) + 0.5) / FPS
        drift = draw_drift(np.random.default_rng([plan.seed, 4]), float(times[-1]))
        shared = affect_track(times, plan.affect, drift, voice["stressed_vowel_times"])
        voice["affect_shared"] = shared.astype(np.float32)
        motion = clip_face(plan, basis, voice, Couplings(coupling=rho))
        voices.append(voice["affect_shared"].astype(float))
        faces.append(motion.tracks.affect)
        heads.append(motion.head)
    return np.array(voices), np.array(faces), np.array(heads)


def test_face_affect_follows_the_coupling():
    voice0, face0, _ = _faces(0.0)
    voice1, face1, _ = _faces(1.0)
    # rho = 1: the face's affect is the voice's, frame for frame
    np.testing.assert_array_equal(face1, voice1)
    # rho = 0: independent over many clips (the utterance means and every frame pooled)
    assert abs(np.corrcoef(voice0.mean(axis=1), face0.mean(axis=1))[0, 1]) < 0.2
    assert abs(np.corrcoef(voice0.ravel(), face0.ravel())[0, 1]) < 0.2
    # and the independent part has the shared one's spread
    assert 0.7 < face0.mean(axis=1).std() / voice0.mean(axis=1).std() < 1.4
    voice7, face7, _ = _faces(0.7)
    assert 0.5 < np.corrcoef(voice7.mean(axis=1), face7.mean(axis=1))[0, 1] < 0.85


def test_head_projection_is_in_plane_without_pitch_and_yaw():
    from talkinghead.simulated.face import POINT_DEPTH, project_head, takeo

    _, points = takeo()
    rng = np.random.default_rng(0)
    pivot = np.array([150.0, 230.0, -40.0])
    head = np.stack([rng.normal(0, 0.05, 20), 1 + rng.normal(0, 0.01, 20),
                     rng.normal(0, 3, 20), rng.normal(0, 3, 20), np.zeros(20), np.zeros(20)],
                    axis=1)  # fmt: skip
    moved = project_head(points, POINT_DEPTH * 50, head, pivot)
    for frame, (roll, scale, tx, ty, _, _) in zip(moved, head, strict=True):
        c, s = np.cos(roll) * scale, np.sin(roll) * scale
        rel = points - pivot[:2]
        in_plane = np.stack([c * rel[:, 0] - s * rel[:, 1], s * rel[:, 0] + c * rel[:, 1]], 1)
        np.testing.assert_array_equal(frame, in_plane + pivot[:2] + np.array([tx, ty]))
    # A nod changes the shape in a way no similarity transform removes.
    from talkinghead.aam import apply_similarity, similarity_align

    nod = project_head(points, POINT_DEPTH * 50, np.array([[0, 1, 0, 0, 0.1, 0.0]]), pivot)[0]
    back = apply_similarity(similarity_align(nod, points), nod)
    assert np.abs(back - points).max() > 1.0


def test_head_pitch_follows_f0():
    _, _, heads = _faces(0.7, n_clips=60)
    voice = _fake_voice()
    from talkinghead.simulated.motion import f0_excursion_st

    times = (np.arange(voice["f0_hz"].size) + 0.5) / FPS
    speech = (times >= voice["speech_span"][0]) & (times <= voice["speech_span"][1])
    exc = f0_excursion_st(voice["f0_hz"].astype(float), speech, 1 / FPS)
    r = [np.corrcoef(h[:, 4], exc)[0, 1] for h in heads]
    assert 0.4 < np.median(r) < 0.9


def test_brow_raises_fall_on_f0_rises_at_the_literature_rates():
    from talkinghead.simulated.motion import brow_events

    rng = np.random.default_rng(0)
    times = np.arange(600) / FPS
    rises = np.arange(40, 560, 50)  # 11 rises, 0.83 s apart
    on = off = 0
    for _ in range(300):
        brow, _ = brow_events(times, rises, (0.3, 9.7), np.zeros(600), np.zeros(600), rng, True)
        starts = np.flatnonzero(np.diff((brow > 1e-6).astype(int)) == 1) + 1
        near = np.abs(starts[:, None] - (rises[None, :] - 0.06 * FPS)).min(axis=1) <= 1
        on, off = on + near.sum(), off + (~near).sum()
    assert on / (300 * rises.size) == pytest.approx(0.38, abs=0.05)
    assert on / (on + off) == pytest.approx(0.71, abs=0.06)


def test_blinks_prefer_pauses():
    from talkinghead.simulated.face import blink_closure

    rng = np.random.default_rng(1)
    times = np.arange(1200) / FPS  # 20 s, pauses 0-2 s, 9-11 s, 18-20 s
    pauses = np.array([[0, 2], [9, 11], [18, 20]], float)
    in_pause = np.zeros(times.size, bool)
    for a, b in pauses:
        in_pause |= (times >= a) & (times < b)
    closure = np.mean([blink_closure(times, rng, 0.3, pauses) for _ in range(100)], axis=0)
    assert closure[in_pause].mean() > 2 * closure[~in_pause].mean()
    plain = np.mean([blink_closure(times, rng, 0.3) for _ in range(100)], axis=0)
    assert closure.mean() == pytest.approx(plain.mean(), rel=0.25)


def test_affect_moves_the_voice_in_the_category_direction():
    plans = plan_corpus(n_per_emotion=40, n_neutral=40, n_val=1, n_test=1, sentences="short")
    for code, sign in (("a", 1), ("h", 1), ("sa", -1)):
        sel = [p for p in plans if p.emotion_code == code]
        affect = np.array([p.affect for p in sel])
        f0 = np.array([np.log(p.prosody.f0_mean_hz) for p in sel])
        gain = np.array([p.prosody.gain_db for p in sel])
        assert sign * np.corrcoef(affect, f0)[0, 1] > 0.5, code
        assert sign * np.corrcoef(affect, gain)[0, 1] > 0.5, code


def test_stored_drivers_rebuild_the_landmarks(tiny):
    from talkinghead.simulated import face_at_couplings, rebuild_landmarks

    for name, plan in tiny["plans"].items():
        gt = np.load(clip_paths(_root(tiny, name), plan)["ground_truth"])
        np.testing.assert_allclose(rebuild_landmarks(gt), gt["landmarks"], atol=1e-3)
        again = face_at_couplings(gt, plan, plan.couplings).landmarks
        np.testing.assert_allclose(again, gt["landmarks"], atol=1e-3)


def test_couplings_from_config_take_the_defaults_and_name_an_unknown_key():
    from talkinghead.simulated import Couplings

    assert Couplings.from_config(None) == Couplings() == Couplings.from_config({})
    given = {"coupling": 0.25, "prosodic_events": False}
    couplings = Couplings.from_config(given)
    assert couplings.coupling == 0.25 and not couplings.prosodic_events
    assert couplings.head_prosody == Couplings().head_prosody
    assert Couplings.from_config(couplings.as_config()) == couplings
    assert list(couplings.as_config()) == [
        "coupling", "head_prosody", "prosodic_events", "loudness_jaw", "blinks_in_pauses",
    ]  # fmt: skip
    with pytest.raises(InputError, match="synthetic.affect: unknown key.s. affect"):
        Couplings.from_config({"affect": 0.5})
    with pytest.raises(InputError, match="couplings.coupling=1.5"):
        Couplings.from_config({"coupling": 1.5})


def test_truth_at_the_own_couplings_is_the_stored_truth(tiny):
    from talkinghead.simulated import Couplings, truth_at_couplings

    plan = tiny["plans"]["stressed"]
    gt = dict(np.load(clip_paths(tiny["root"], plan)["ground_truth"]))
    same = truth_at_couplings(gt, plan, plan.couplings)
    np.testing.assert_allclose(same["landmarks"], gt["landmarks"], atol=1e-3)
    np.testing.assert_array_equal(same["phone_visemes"], gt["phone_visemes"])
    other = truth_at_couplings(gt, plan, Couplings(coupling=0.0))
    np.testing.assert_array_equal(other["affect_voice"], 0.0)
    np.testing.assert_array_equal(other["f0_hz"], gt["f0_hz"])  # the voice is untouched
    assert float(other["coupling"]) == 0.0


def test_renderer_warp_is_the_canvas_at_the_neutral_points_and_follows_a_shift():
    """The corpus renderer draws with talkinghead.warp: at its own source points it returns the
    canvas unchanged; moved by a whole-pixel shift, the face moves with it."""
    from talkinghead.aam import face_hull_mask
    from talkinghead.simulated.face import takeo
    from talkinghead.simulated.render import FaceRenderer, build_canvas, face_layout

    photo, points = takeo()
    canvas, neutral = build_canvas(photo, points, face_layout(points, SIZE))
    renderer = FaceRenderer(canvas, neutral)
    np.testing.assert_array_equal(renderer.warp(renderer.source), canvas)
    n_moving = len(renderer.source) - len(renderer.border)
    target = renderer.source.copy()
    target[:n_moving] += [3.0, 2.0]
    moved = renderer.warp(target)
    face = face_hull_mask(neutral + [3.0, 2.0], (SIZE[1], SIZE[0]), grow=0.0)
    shifted = np.roll(canvas, (2, 3), axis=(0, 1))
    np.testing.assert_array_equal(moved[face], shifted[face])
    assert np.abs(moved[face].astype(int) - canvas[face]).mean() > 1.0


def test_warped_photos_are_reproducible_with_their_landmarks_in_the_frame():
    from talkinghead.simulated.warped_photos import warped_photos

    frames, shapes = warped_photos(3, frame_size=(96, 120), seed=5)
    again, _ = warped_photos(3, frame_size=(96, 120), seed=5)
    assert frames.shape == (3, 96, 120, 3) and frames.dtype == np.uint8
    assert shapes.shape == (3, 68, 2)
    np.testing.assert_array_equal(frames, again)
    for shape in shapes:
        validate_shape(shape, (96, 120))
    assert np.abs(frames[0].astype(int) - frames[1]).mean() > 1.0  # independent frames differ
