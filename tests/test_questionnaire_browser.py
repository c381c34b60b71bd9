"""The questionnaire page in a real headless Chromium: answer everything, save, check the file."""

from __future__ import annotations

import functools
import http.server
import json
import os
import random
import re
import struct
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from talkinghead import study as st
from talkinghead.errors import InputError
from talkinghead.video import write_video

CHROMIUM = "/usr/bin/chromium"

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        not Path(CHROMIUM).is_file(),
        reason=f"{CHROMIUM} is missing (Debian package 'chromium'): no browser to run the page",
    ),
]

CLIPS = ["sa3", "su12"]
EMOTIONS = {"sa3": "sa", "su12": "su"}


def _tiny_video(path: Path, colour: tuple[int, int, int], voice: bool) -> Path:
    """Six 64x64 frames at 30 fps of one colour with a moving bar; 0.2 s of sine if voiced."""
    frames = []
    for i in range(6):
        f = np.zeros((64, 64, 3), np.uint8)
        f[:] = colour
        f[20 + 4 * i : 26 + 4 * i, 10:54] = 255
        frames.append(f)
    audio = None
    if voice:
        sr = 16000
        t = np.arange(int(0.2 * sr)) / sr
        audio = (0.3 * np.sin(2 * np.pi * 440 * t).astype(np.float32), sr)
    return write_video(path, frames, fps=30, audio=audio)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    root = tmp_path_factory.mktemp("study")
    design, key = st.make_study_design(CLIPS, EMOTIONS, seed=5)
    sources = {}
    for i, spec in enumerate(sorted(st.required_videos(key).values())):
        if spec in sources:
            continue
        colour = (40 * (i % 6), 255 - 20 * i, 90)
        sources[spec] = _tiny_video(root / "src" / f"{i}.mp4", colour, spec[2])
    paths = st.write_study(
        root / "site", design, key, root / "private" / "key.json", sources, title="Test study"
    )
    return {"root": root, "design": design, "key": key, "paths": paths, "sources": sources}


@pytest.fixture(scope="module")
def browser():
    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=st.BROWSER_ARGS)
        yield b
        b.close()


def _radio(name: str, value) -> str:
    return f'input[name="{name}"][value="{value}"]'


def _png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    return struct.unpack(">II", data[16:24])


def test_study_folder_reveals_no_method(study):
    site = study["paths"]["index"].parent
    names = {p.name for p in (site / "videos").iterdir()}
    assert names == set(study["key"]["stimuli"])
    for name, spec in st.required_videos(study["key"]).items():
        copied = (site / "videos" / name).read_bytes()
        assert copied == Path(study["sources"][spec]).read_bytes()
    text = "\n".join(p.read_text() for p in site.iterdir() if p.is_file())
    for word in ["proposed", "phoneme", "original", *CLIPS]:
        assert not re.search(rf"\b{word}\b", text, re.IGNORECASE), word
    assert not (site / "key.json").exists()


def test_answer_all_items_and_save(study, browser, tmp_path):
    design = study["design"]
    items = {it["id"]: it for it in design["items"]}
    page = browser.new_page(accept_downloads=True)
    errors = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.goto(study["paths"]["index"].as_uri())

    page.click("#start-btn")  # no id yet: refused with a message
    assert page.is_visible("#start-error")
    assert page.is_hidden("#item-screen")
    respondent = "resp-7"
    page.fill("#respondent-id", respondent)
    page.select_option("#region", "asia")
    page.click("#start-btn")

    rng = random.Random(11)
    clicked: dict[str, dict] = {}
    shown: list[str] = []
    n_items = len(design["items"])
    for step in range(n_items):
        box = page.locator("#item")
        item_id = box.get_attribute("data-item")
        shown.append(item_id)
        item = items[item_id]
        assert box.get_attribute("data-kind") == item["kind"]
        assert page.is_disabled("#next-btn"), "Next must wait for all answers"
        srcs = page.eval_on_selector_all("#item video", "vs => vs.map(v => v.getAttribute('src'))")
        if item["kind"] == "emotion":
            assert srcs == [f"videos/{item['video']}"]
            code = rng.choice([e["code"] for e in design["emotions"]])
            page.check(_radio("emotion", code))
            clicked[item_id] = {"emotion": code}
        else:
            assert srcs == [f"videos/{item['left']}", f"videos/{item['right']}"]
            ans = {"better": rng.choice("LR")}
            page.check(_radio("better", ans["better"]))
            for question in st.RATING_QUESTIONS:
                for side in "LR":
                    ans[(question, side)] = rng.randint(1, 5)
                    if (question, side) != ("naturalness", "R"):
                        page.check(_radio(f"{question}_{side}", ans[(question, side)]))
                if question == "naturalness":
                    assert page.is_disabled("#next-btn"), "one rating still missing"
                    missing = page.text_content("#missing")
                    assert "naturalness of the right one" in missing
                    page.check(_radio("naturalness_R", ans[("naturalness", "R")]))
            clicked[item_id] = ans
            # The videos of the pair decode in Chromium (H.264 + AAC).
            page.wait_for_function(
                "Array.from(document.querySelectorAll('#item video'))"
                ".every(v => v.readyState >= 1 || v.error)"
            )
            state = page.eval_on_selector_all(
                "#item video", "vs => vs.map(v => [v.error ? v.error.code : 0, v.videoWidth])"
            )
            assert state == [[0, 64], [0, 64]], state
        assert page.is_enabled("#next-btn")
        if step == 1:  # going back keeps the earlier answer
            page.click("#back-btn")
            first = shown[0]
            assert page.get_attribute("#item", "data-item") == first
            assert page.is_checked(_radio("emotion", clicked[first]["emotion"]))
            page.click("#next-btn")
            assert page.get_attribute("#item", "data-item") == item_id
        page.click("#next-btn")

    assert page.is_visible("#done-screen")
    assert shown == st.presentation_order(design, respondent), "JS and Python orders differ"
    with page.expect_download() as info:
        page.click("#save-btn")
    download = info.value
    assert download.suggested_filename == f"answers_{respondent}.json"
    saved = tmp_path / "answers" / download.suggested_filename
    download.save_as(saved)
    assert not errors, errors

    doc = json.loads(saved.read_text())
    assert doc["format"] == st.ANSWERS_FORMAT
    assert doc["design_id"] == design["design_id"]
    assert doc["respondent_id"] == respondent
    assert doc["region"] == "asia"
    assert doc["order"] == shown
    assert doc["timestamp"] >= doc["started"]
    n_expected = sum(1 if it["kind"] == "emotion" else 5 for it in design["items"])
    assert len(doc["answers"]) == n_expected
    for rec in doc["answers"]:
        item = items[rec["item"]]
        assert rec["position"] == shown.index(rec["item"]) + 1
        ans = clicked[rec["item"]]
        if rec["question"] == "emotion":
            assert rec["stimulus"] == item["video"]
            assert rec["choice"] == ans["emotion"]
        elif rec["question"] == "better":
            assert rec["stimuli"] == [item["left"], item["right"]]
            assert rec["choice"] == (item["left"] if ans["better"] == "L" else item["right"])
        else:
            side = "L" if rec["stimulus"] == item["left"] else "R"
            assert rec["stimulus"] == (item["left"], item["right"])["LR".index(side)]
            assert rec["rating"] == ans[(rec["question"], side)]

    # The saved file is accepted by the analysis as one complete respondent.
    table, problems = st.load_answers(saved.parent, design, study["key"])
    assert problems == []
    assert table["respondent_id"].unique().tolist() == [respondent]
    assert len(table) == n_expected
    page.close()


def test_same_id_same_order_other_id_other_order(study, browser):
    page = browser.new_page()
    page.goto(study["paths"]["index"].as_uri())
    orders = {}
    for rid in ["alpha", "  alpha ", "beta", "gamma"]:
        page.reload()
        page.fill("#respondent-id", rid)
        page.click("#start-btn")
        orders[rid] = page.evaluate("window.thQuestionnaire.order()")
        assert orders[rid] == st.presentation_order(study["design"], rid)
    assert orders["alpha"] == orders["  alpha "]
    assert len({tuple(o) for o in orders.values()}) >= 2
    page.close()


def test_page_works_from_a_static_web_server(study, browser):
    site = study["paths"]["index"].parent
    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(site))
    handler.log_message = lambda *args: None
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        page = browser.new_page()
        errors = []
        page.on("pageerror", lambda exc: errors.append(str(exc)))
        page.goto(f"http://127.0.0.1:{server.server_address[1]}/index.html")
        page.fill("#respondent-id", "web-1")
        page.click("#start-btn")
        assert page.evaluate("window.thQuestionnaire.order()") == st.presentation_order(
            study["design"], "web-1"
        )
        page.wait_for_function("document.querySelector('#item video').readyState >= 1")
        assert page.evaluate("document.querySelector('#item video').videoWidth") == 64
        assert not errors, errors
        page.close()
    finally:
        server.shutdown()
        server.server_close()


def test_screenshot_page(study, tmp_path):
    pytest.importorskip("playwright.sync_api")
    index = study["paths"]["index"]
    first_pair = sum(1 for it in study["design"]["items"] if it["kind"] == "emotion")
    jobs = {
        "start": dict(respondent_id=None),
        "silent": dict(settle_ms=0),
        "pair": dict(item_index=first_pair, settle_ms=0),
    }
    # screenshot_page runs its own sync Playwright; the module's browser fixture holds the
    # asyncio loop of this thread, so call it from a worker thread.
    with ThreadPoolExecutor(max_workers=1) as pool:
        shots = {
            name: pool.submit(st.screenshot_page, index, tmp_path / f"{name}.png", **kw).result()
            for name, kw in jobs.items()
        }
        with pytest.raises(InputError, match="no item 99"):
            pool.submit(
                st.screenshot_page, index, tmp_path / "x.png", item_index=99, settle_ms=0
            ).result()
    for path in shots.values():
        width, height = _png_size(path)
        assert width == 1000 and height >= 600
    assert shots["pair"].read_bytes() != shots["silent"].read_bytes()
    keep = os.environ.get("TH_KEEP_SCREENSHOTS")
    if keep:  # for looking at the page by eye
        for name, path in shots.items():
            Path(keep).mkdir(parents=True, exist_ok=True)
            (Path(keep) / f"{name}.png").write_bytes(path.read_bytes())
