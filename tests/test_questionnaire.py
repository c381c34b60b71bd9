"""Study design, page text, answer files and the analysis of the user study (paper 4.4).

The answers here are simulated by the tests with seeded RNGs; they exist only to
check the computations and never reach the report.
"""

from __future__ import annotations

import json
import re
from datetime import UTC, datetime, timedelta

import numpy as np
import pytest
from scipy import stats

from talkinghead import study as st
from talkinghead.errors import InputError
from talkinghead.savee import EMOTION_CODES

CLIPS = ["a4", "d7", "h3", "sa9", "su12"]
EMOTIONS = {c: re.match(r"[a-z]+", c).group() for c in CLIPS}
PROPOSED, COMPARATIVE, CONTROL = "proposed", "phoneme", "original"


@pytest.fixture(scope="module")
def study():
    return st.make_study_design(CLIPS, EMOTIONS, seed=2)


# --------------------------------------------------------------------------- design


def test_design_covers_every_clip_and_method_once(study):
    design, key = study
    silent = [it for it in design["items"] if it["kind"] == "emotion"]
    pairs = [it for it in design["items"] if it["kind"] == "pair"]
    seen = sorted(
        (key["items"][it["id"]]["clip"], key["items"][it["id"]]["method"]) for it in silent
    )
    assert seen == sorted((c, m) for c in CLIPS for m in (CONTROL, PROPOSED, COMPARATIVE))
    assert sorted(key["items"][it["id"]]["clip"] for it in pairs) == sorted(CLIPS)
    for it in pairs:
        k = key["items"][it["id"]]
        assert {k["L"], k["R"]} == {PROPOSED, COMPARATIVE}
        assert key["stimuli"][it["left"]]["method"] == k["L"]
        assert key["stimuli"][it["right"]]["method"] == k["R"]
        assert key["stimuli"][it["left"]]["voice"] and key["stimuli"][it["right"]]["voice"]
    for it in silent:
        s = key["stimuli"][it["video"]]
        assert not s["voice"] and s["emotion"] == EMOTIONS[s["clip"]]
    st.check_design(design, key)


def test_design_is_blind(study):
    design, _ = study
    text = json.dumps(design)
    for word in [PROPOSED, COMPARATIVE, CONTROL, *CLIPS]:
        assert not re.search(rf"\b{word}\b", text), word
    page = st.render_questionnaire(design)
    for word in [PROPOSED, COMPARATIVE, CONTROL, *CLIPS]:
        assert not re.search(rf"\b{word}\b", page, re.IGNORECASE), word


def test_design_is_seeded_and_sides_are_randomised():
    a = st.make_study_design(CLIPS, EMOTIONS, seed=2)
    assert st.make_study_design(CLIPS, EMOTIONS, seed=2) == a
    b = st.make_study_design(CLIPS, EMOTIONS, seed=3)
    assert b[0]["design_id"] != a[0]["design_id"]
    assert b[1]["stimuli"] != a[1]["stimuli"]
    # Same size, other clips: the same neutral names, yet another design_id.
    other = ["n1", "n2", "n3", "n4", "n5"]
    c = st.make_study_design(other, dict.fromkeys(other, "n"), seed=2)
    assert c[0]["items"] == a[0]["items"] and c[0]["design_id"] != a[0]["design_id"]
    many = [f"n{i}" for i in range(1, 31)]
    _, key = st.make_study_design(many, dict.fromkeys(many, "n"), seed=0)
    lefts = [k["L"] for i, k in key["items"].items() if i.startswith("P")]
    assert 5 < lefts.count(PROPOSED) < 25
    order = [key["items"][f"E{i:02d}"]["clip"] for i in range(1, 91)]
    assert order != sorted(order, key=many.index), "silent stimuli numbered in clip order"


def test_design_without_control():
    design, key = st.make_study_design(CLIPS, EMOTIONS, seed=1, control=None)
    methods = {s["method"] for s in key["stimuli"].values()}
    assert methods == {PROPOSED, COMPARATIVE}
    assert sum(it["kind"] == "emotion" for it in design["items"]) == 2 * len(CLIPS)


@pytest.mark.parametrize(
    "clips, emotions, kwargs, message",
    [
        ([], {}, {}, "no test clips"),
        (["a1", "a1"], {"a1": "a"}, {}, "twice: a1"),
        (["a1"], {}, {}, "no emotion given for clip 'a1'"),
        (["a1"], {"a1": "x"}, {}, "emotion 'x'"),
        (["a1"], {"a1": "a"}, {"methods": ("p", "p")}, "two different methods"),
        (["a1"], {"a1": "a"}, {"control": PROPOSED}, "also a compared method"),
    ],
)
def test_design_rejects_bad_input(clips, emotions, kwargs, message):
    with pytest.raises(InputError, match=re.escape(message)):
        st.make_study_design(clips, emotions, seed=0, **kwargs)


def _edited_video(design, key):
    edited = json.loads(json.dumps(design))
    edited["items"][0]["video"] = "stim_99.mp4"
    return edited, key


def _swapped_sides(design, key):
    swapped = json.loads(json.dumps(key))
    swapped["items"]["P01"]["L"], swapped["items"]["P01"]["R"] = (
        swapped["items"]["P01"]["R"],
        swapped["items"]["P01"]["L"],
    )
    return design, swapped


EDITS = [
    ("a video renamed in the design", _edited_video, "does not match the design and key"),
    ("the key's sides swapped", _swapped_sides, "does not match the design and key"),
    ("another design's key", lambda d, k: (d, dict(k, design_id="0" * 16)), "key is for design"),
]


@pytest.mark.parametrize("edit, message", [c[1:] for c in EDITS], ids=[c[0] for c in EDITS])
def test_edited_design_is_detected(study, edit, message):
    design, key = study
    with pytest.raises(InputError, match=message):
        st.check_design(*edit(design, key))


def test_presentation_order(study):
    design, _ = study
    n_silent = sum(it["kind"] == "emotion" for it in design["items"])
    ids = [it["id"] for it in design["items"]]
    orders = {rid: st.presentation_order(design, rid) for rid in ["r1", " r1 ", "r2", "r3", "r4"]}
    for order in orders.values():
        assert sorted(order) == sorted(ids)
        assert all(i.startswith("E") for i in order[:n_silent])
        assert all(i.startswith("P") for i in order[n_silent:])
    assert orders["r1"] == orders[" r1 "]
    assert len({tuple(o) for o in orders.values()}) == 4
    # Every silent item is not always first: the order really varies.
    firsts = {st.presentation_order(design, f"x{i}")[0] for i in range(60)}
    assert len(firsts) > 5


def test_design_and_key_are_versioned_files(study):
    design, key = study
    assert (design["format"], design["version"]) == (st.DESIGN_FORMAT, st.DESIGN_VERSION)
    assert (key["format"], key["version"]) == (st.KEY_FORMAT, st.KEY_VERSION)


UNVERSIONED = [
    (
        "another format",
        lambda d, k: (dict(d, format="something-else"),),
        "not a talkinghead-study-design file",
    ),
    (
        "another design version",
        lambda d, k: (dict(d, version=2),),
        "talkinghead-study-design version 2",
    ),
    (
        "a key without its version",
        lambda d, k: (d, {name: v for name, v in k.items() if name != "version"}),
        "key: talkinghead-study-key version None",
    ),
]


@pytest.mark.parametrize(
    "change, message", [c[1:] for c in UNVERSIONED], ids=[c[0] for c in UNVERSIONED]
)
def test_a_file_of_another_format_or_version_is_refused(study, change, message):
    design, key = study
    with pytest.raises(InputError, match=message):
        st.check_design(*change(design, key))


def test_study_modules_import_one_way():
    """design <- page; design <- answers <- statistics <- figures: no module imports a later one."""
    import ast
    import importlib

    allowed = {
        "design": set(),
        "page": {"design"},
        "answers": {"design"},
        "statistics": {"design", "answers"},
        "figures": {"design", "answers", "statistics"},
    }
    prefix = "talkinghead.study."
    for name in allowed:
        module = importlib.import_module(prefix + name)
        tree = ast.parse(open(module.__file__, encoding="utf-8").read())
        imported = [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
        used = {m.removeprefix(prefix) for m in imported if m.startswith(prefix)}
        assert used <= allowed[name], (name, used)


# --------------------------------------------------------------------------- page and study folder


def test_render_embeds_design_and_paper_questions(study):
    design, _ = study
    page = st.render_questionnaire(design, title="Study <1> & co")
    assert "<title>Study &lt;1&gt; &amp; co</title>" in page
    m = re.search(r'<script type="application/json" id="th-design">(.*?)</script>', page, re.S)
    assert m and "<" not in m.group(1)
    assert json.loads(m.group(1)) == design
    for text in [
        "Watch a TH without voice (i.e. video only), then answer which emotion does the TH express",
        "Watch two THs with voice, then answer which TH is more correctly reproducing the vocal "
        "expression",
        "the degree of compatibility between video and voice",
        "the naturalness",
    ]:
        assert text in m.group(1)
    assert "{{" not in page


def test_write_study_checks_paths(study, tmp_path):
    design, key = study
    videos = {}
    for spec in set(st.required_videos(key).values()):
        path = tmp_path / "src" / f"{spec[0]}_{spec[1]}_{int(spec[2])}.mp4"
        path.parent.mkdir(exist_ok=True)
        path.write_bytes(repr(spec).encode())
        videos[spec] = path
    with pytest.raises(InputError, match="must not lie inside the study folder"):
        st.write_study(tmp_path / "site", design, key, tmp_path / "site" / "key.json", videos)
    incomplete = dict(videos)
    del incomplete[("h3", PROPOSED, True)]
    with pytest.raises(InputError, match="h3/proposed/voice"):
        st.write_study(tmp_path / "site", design, key, tmp_path / "key.json", incomplete)
    gone = dict(videos)
    gone[("h3", PROPOSED, True)] = tmp_path / "nope.mp4"
    with pytest.raises(InputError, match="nope.mp4: video file not found"):
        st.write_study(tmp_path / "site", design, key, tmp_path / "key.json", gone)
    stale = tmp_path / "site" / "videos" / "stim_99.mp4"
    stale.parent.mkdir(parents=True, exist_ok=True)
    stale.write_bytes(b"old study")
    by_name = dict(videos)
    first = sorted(key["stimuli"])[0]
    by_name[first] = tmp_path / "special.mp4"
    by_name[first].write_bytes(b"given by name")
    paths = st.write_study(tmp_path / "site", design, key, tmp_path / "key.json", by_name)
    assert not stale.exists()
    assert (paths["videos"] / first).read_bytes() == b"given by name"
    del by_name[first]
    paths = st.write_study(tmp_path / "site", design, key, tmp_path / "key.json", by_name)
    assert json.loads(paths["key"].read_text()) == key
    assert json.loads(paths["design"].read_text()) == design
    for name, spec in st.required_videos(key).items():
        assert (paths["videos"] / name).read_bytes() == repr(spec).encode()


# --------------------------------------------------------------------------- simulated answers


T0 = datetime(2024, 5, 1, 10, 0, tzinfo=UTC)
ACCURACY = {CONTROL: 0.7, PROPOSED: 0.5, COMPARATIVE: 0.3}
P_PREFER = 0.77


def _simulate(design, key, rid: str, rng: np.random.Generator, n: int) -> tuple[dict, list]:
    """One respondent's answer document (page format) and the truth in method terms."""
    order = st.presentation_order(design, rid)
    items = {it["id"]: it for it in design["items"]}
    records, truth = [], []
    for pos, item_id in enumerate(order, start=1):
        it = items[item_id]
        k = key["items"][item_id]
        if it["kind"] == "emotion":
            true = k["emotion"]
            if rng.random() < ACCURACY[k["method"]]:
                choice = true
            else:
                choice = EMOTION_CODES[rng.integers(len(EMOTION_CODES))]
            records.append(
                {"item": item_id, "position": pos, "question": "emotion",
                 "stimulus": it["video"], "choice": choice}
            )  # fmt: skip
            truth.append(("emotion", k["method"], true, choice))
            continue
        side_of = {k["L"]: it["left"], k["R"]: it["right"]}
        winner = PROPOSED if rng.random() < P_PREFER else COMPARATIVE
        records.append(
            {"item": item_id, "position": pos, "question": "better",
             "stimuli": [it["left"], it["right"]], "choice": side_of[winner]}
        )  # fmt: skip
        truth.append(("better", winner))
        for question in st.RATING_QUESTIONS:
            for method, low in ((PROPOSED, 2), (COMPARATIVE, 1)):
                rating = int(rng.integers(low, 6))
                records.append(
                    {"item": item_id, "position": pos, "question": question,
                     "stimulus": side_of[method], "rating": rating}
                )  # fmt: skip
                truth.append((question, method, item_id, rating))
    start = T0 + timedelta(minutes=n)
    doc = {
        "format": "talkinghead-study-answers",
        "version": 1,
        "design_id": design["design_id"],
        "respondent_id": rid,
        "region": "asia" if n % 3 else "europe_north_america",
        "started": start.isoformat().replace("+00:00", "Z"),
        "timestamp": (start + timedelta(minutes=9)).isoformat(timespec="milliseconds"),
        "order": order,
        "answers": records,
    }
    return doc, truth


@pytest.fixture(scope="module")
def simulated(study, tmp_path_factory):
    """62 valid respondents plus a set of bad files, as the page would save them."""
    design, key = study
    folder = tmp_path_factory.mktemp("answers")
    rng = np.random.default_rng(20240501)
    truths = {}
    for n in range(62):
        rid = f"R{n:02d}"
        doc, truth = _simulate(design, key, rid, rng, n)
        truths[rid] = truth
        (folder / f"answers_{rid}.json").write_text(json.dumps(doc, indent=1))
    bad = {}
    (folder / "broken.json").write_text('{"format": "talkinghead-study-answers", ')
    bad["broken.json"] = "not valid JSON"
    doc, _ = _simulate(design, key, "X1", rng, 70)
    (folder / "other.json").write_text(json.dumps(dict(doc, design_id="f" * 16)))
    bad["other.json"] = "wrong questionnaire"
    short = dict(doc, answers=doc["answers"][:-1])
    (folder / "short.json").write_text(json.dumps(short))
    bad["short.json"] = "incomplete: 1 of"
    nulled = json.loads(json.dumps(doc))
    nulled["answers"][0]["choice"] = None
    (folder / "unanswered.json").write_text(json.dumps(nulled))
    bad["unanswered.json"] = "incomplete: 1 of"
    wild = json.loads(json.dumps(doc))
    next(r for r in wild["answers"] if "rating" in r)["rating"] = 7
    (folder / "wild.json").write_text(json.dumps(wild))
    bad["wild.json"] = "malformed: item"
    twice = json.loads(json.dumps(doc))
    twice["answers"].append(twice["answers"][0])
    (folder / "twice.json").write_text(json.dumps(twice))
    bad["twice.json"] = "answered twice"
    # R05 answers again later (other answers): the later file is left out.
    again, _ = _simulate(design, key, "r05 ", rng, 100)
    (folder / "again_r05.json").write_text(json.dumps(again))
    bad["again_r05.json"] = "respondent id 'r05' already answered in answers_R05.json"
    (folder / "zz_copy.json").write_bytes((folder / "answers_R10.json").read_bytes())
    bad["zz_copy.json"] = "identical to answers_R10.json"
    (folder / "notes.txt").write_text("respondent R03 asked about the sound")
    bad["notes.txt"] = "not a .json"
    return folder, truths, bad


def test_load_answers_rejects_bad_files_by_name(study, simulated):
    design, key = study
    folder, truths, bad = simulated
    table, problems = st.load_answers(folder, design, key)
    assert [name for name, _ in problems] == sorted(bad)
    for name, reason in problems:
        assert bad[name] in reason, (name, reason)
    assert sorted(table["respondent_id"].unique()) == sorted(truths)
    n_records = sum(1 if it["kind"] == "emotion" else 5 for it in design["items"])
    assert len(table) == 62 * n_records
    assert table.groupby("respondent_id").size().eq(n_records).all()
    assert set(table["file"]) == {f"answers_{r}.json" for r in truths}
    assert table.attrs["status"] == f"62 respondents ({len(bad)} files left out)"
    # Annotations come from the key.
    row = table[(table["question"] == "emotion")].iloc[0]
    assert key["stimuli"][row["stimulus"]]["method"] == row["method"]
    assert row["part"] == "i"


def test_answer_file_of_another_version_is_left_out(study, tmp_path):
    design, key = study
    doc, _ = _simulate(design, key, "v2", np.random.default_rng(3), 0)
    (tmp_path / "v2.json").write_text(json.dumps(dict(doc, version=2)))
    (tmp_path / "v1.json").write_text(json.dumps(doc | {"respondent_id": "v1"}))
    table, problems = st.load_answers(tmp_path, design, key)
    assert set(table["respondent_id"]) == {"v1"}
    assert problems == [
        (
            "v2.json",
            "malformed: talkinghead-study-answers version 2, this version of talkinghead reads "
            "version 1",
        )
    ]


def test_earlier_duplicate_wins(study, tmp_path):
    design, key = study
    rng = np.random.default_rng(0)
    late, _ = _simulate(design, key, "same", rng, 50)
    early, _ = _simulate(design, key, "SAME", rng, 1)
    (tmp_path / "a_late.json").write_text(json.dumps(late))
    (tmp_path / "b_early.json").write_text(json.dumps(early))
    table, problems = st.load_answers(tmp_path, design, key)
    assert set(table["file"]) == {"b_early.json"}
    assert [p[0] for p in problems] == ["a_late.json"]


def test_no_answers_yet(study, tmp_path):
    design, key = study
    for folder in (tmp_path, tmp_path / "missing"):
        table, problems = st.load_answers(folder, design, key)
        assert table.empty and problems == []
        assert table.attrs["status"] == "no answers yet"
        assert list(table.columns) == st.ANSWER_COLUMNS
    results = st.analyse(table, key)
    assert results["status"] == "no answers yet"
    assert results["n_respondents"] == 0
    assert results["emotion"] is None and results["preference"] is None
    for plot, name in [(st.plot_fig6, "f6"), (st.plot_fig7, "f7"), (st.plot_fig8, "f8")]:
        path = plot(results, tmp_path / f"{name}.png")
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_analysis_numbers(study, simulated, tmp_path):
    design, key = study
    folder, truths, _ = simulated
    table, _ = st.load_answers(folder, design, key)
    res = st.analyse(table, key)
    assert res["n_respondents"] == 62
    assert json.loads(json.dumps(res)) == res  # JSON-able

    # Item (i): confusion counts and accuracy per method.
    idx = {c: i for i, c in enumerate(EMOTION_CODES)}
    emo = res["emotion"]
    assert emo["methods"] == [CONTROL, PROPOSED, COMPARATIVE]
    for method in emo["methods"]:
        cm = np.zeros((7, 7), int)
        for truth in truths.values():
            for t in truth:
                if t[0] == "emotion" and t[1] == method:
                    cm[idx[t[2]], idx[t[3]]] += 1
        assert emo["confusion"][method] == cm.tolist()
        assert emo["n"][method] == 62 * len(CLIPS)
        assert emo["accuracy"][method] == pytest.approx(np.trace(cm) / cm.sum())
        ref = stats.binomtest(int(np.trace(cm)), int(cm.sum()), 1 / 7, alternative="greater")
        assert emo["binomial_vs_chance"][method]["p_value"] == pytest.approx(ref.pvalue)
    assert emo["accuracy"][CONTROL] > emo["accuracy"][PROPOSED] > emo["accuracy"][COMPARATIVE]

    # Item (ii): majority per respondent, exact binomial test, Clopper-Pearson interval.
    wins = losses = 0
    k_all = n_all = 0
    for truth in truths.values():
        picks = [t[1] for t in truth if t[0] == "better"]
        k = picks.count(PROPOSED)
        wins += 2 * k > len(picks)
        losses += 2 * k < len(picks)
        k_all += k
        n_all += len(picks)
    pref = res["preference"]["per_respondent"]
    assert (pref["k"], pref["n"], pref["ties"]) == (wins, wins + losses, 62 - wins - losses)
    assert pref["share"] == pytest.approx(wins / (wins + losses))
    assert pref["p_value"] == pytest.approx(stats.binomtest(wins, wins + losses).pvalue)
    n = wins + losses
    assert pref["ci_low"] == pytest.approx(stats.beta.ppf(0.025, wins, n - wins + 1))
    assert pref["ci_high"] == pytest.approx(stats.beta.ppf(0.975, wins + 1, n - wins))
    per_j = res["preference"]["per_judgement"]
    assert (per_j["k"], per_j["n"]) == (k_all, n_all)
    assert per_j["share"] == pytest.approx(k_all / n_all)
    assert 0.65 < per_j["share"] < 0.9  # the simulated rate 0.77

    # Items (iii), (iv): rating counts, means and the paired Wilcoxon test.
    for question in st.RATING_QUESTIONS:
        sec = res[question]
        ratings = {PROPOSED: [], COMPARATIVE: []}
        means = {PROPOSED: [], COMPARATIVE: []}
        for rid in sorted(truths):
            per = {PROPOSED: [], COMPARATIVE: []}
            for t in truths[rid]:
                if t[0] == question:
                    per[t[1]].append(t[3])
            for m in per:
                ratings[m] += per[m]
                means[m].append(np.mean(per[m]))
        for m in ratings:
            counts = [ratings[m].count(v) for v in range(1, 6)]
            assert sec["counts"][m] == counts
            assert sec["proportions"][m] == pytest.approx(np.array(counts) / len(ratings[m]))
            assert sec["mean"][m] == pytest.approx(np.mean(ratings[m]))
        assert sec["counts"][PROPOSED][0] == 0  # simulated proposed ratings start at 2
        ref = stats.wilcoxon(means[PROPOSED], means[COMPARATIVE])
        assert sec["paired_test"]["p_value"] == pytest.approx(ref.pvalue)
        assert sec["paired_test"]["statistic"] == pytest.approx(ref.statistic)
        assert sec["paired_test"]["n"] == 62
        assert sec["paired_test"]["p_value"] < 0.01

    for plot, name in [(st.plot_fig6, "f6"), (st.plot_fig7, "f7"), (st.plot_fig8, "f8")]:
        path = plot(res, tmp_path / f"{name}.png", labels={PROPOSED: "Proposed"})
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert path.stat().st_size > 10_000


def test_preference_ties_and_one_pair(tmp_path):
    clips = ["a1", "h2"]
    design, key = st.make_study_design(clips, {"a1": "a", "h2": "h"}, seed=4)
    rng = np.random.default_rng(1)
    for n, rid in enumerate(["t1", "t2", "t3"]):
        doc, _ = _simulate(design, key, rid, rng, n)
        for rec in doc["answers"]:
            if rec["question"] == "better":
                k = key["items"][rec["item"]]
                want = {"t1": PROPOSED, "t2": COMPARATIVE}.get(rid)
                if want is None:  # t3: one each -> a tie
                    want = PROPOSED if rec["item"] == "P01" else COMPARATIVE
                rec["choice"] = rec["stimuli"][0] if k["L"] == want else rec["stimuli"][1]
        (tmp_path / f"{rid}.json").write_text(json.dumps(doc))
    table, problems = st.load_answers(tmp_path, design, key)
    assert problems == []
    pref = st.analyse(table, key)["preference"]
    assert (pref["per_respondent"]["k"], pref["per_respondent"]["n"]) == (1, 2)
    assert pref["per_respondent"]["ties"] == 1
    assert pref["per_judgement"] == {"k": 3, "n": 6, "share": 0.5}
