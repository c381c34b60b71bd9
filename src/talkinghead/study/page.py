"""The questionnaire page respondents open, the study folder they get, and a screenshot of it.

:func:`render_questionnaire` makes the self-contained page (HTML with the CSS, the JavaScript
of ``study/assets/`` and the design inlined); :func:`write_study` writes the study
folder respondents receive (``index.html``, ``design.json``, ``videos/``) and the key *outside*
it; :func:`screenshot_page` saves a PNG of the page in headless Chromium.

Respondents open ``index.html`` (from disk or any static web server), enter the respondent id
they were given, answer, and save a JSON answer file (:mod:`talkinghead.study.answers`).
"""

from __future__ import annotations

import html
import json
import os
import re
import shutil
from collections.abc import Mapping
from importlib import resources
from pathlib import Path

from talkinghead.errors import InputError
from talkinghead.io import atomic_output, write_text_atomic
from talkinghead.study.design import check_design, required_videos

# Chromium's command line for the screenshot (and the browser tests): headless, offline.
BROWSER_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def _asset(name: str) -> str:
    return resources.files("talkinghead.study").joinpath("assets", name).read_text("utf-8")


def render_questionnaire(design: Mapping, title: str = "Talking-head questionnaire") -> str:
    """The self-contained questionnaire page (HTML text) for ``design``.

    CSS, JavaScript and the design are inlined; videos are referenced relative to
    the page as ``<video_dir>/<stimulus name>``. No method or clip name appears.
    """
    check_design(design)
    design_json = json.dumps(design, ensure_ascii=True, sort_keys=True)
    # Keep the JSON inert inside <script>: no "</script>" or "<!--" can close it.
    design_json = design_json.replace("<", "\\u003c").replace(">", "\\u003e")
    page = _asset("page.html")
    parts = {
        "STYLE": _asset("style.css"),
        "SCRIPT": _asset("questionnaire.js"),
        "DESIGN_JSON": design_json,
        "TITLE": html.escape(title),
    }
    # One pass, so that nothing inserted is itself searched for markers.
    return re.sub(r"\{\{(STYLE|SCRIPT|DESIGN_JSON|TITLE)\}\}", lambda m: parts[m[1]], page)


def _video_sources(
    key: Mapping, video_files: Mapping[tuple[str, str, bool] | str, str | os.PathLike]
) -> dict[str, Path]:
    """Stimulus name -> the existing MP4 file given for it; InputError naming what is missing."""
    needed = required_videos(key)
    sources: dict[str, Path] = {}
    missing = []
    for name, spec in sorted(needed.items()):
        src = video_files.get(name, video_files.get(spec))
        if src is None:
            missing.append(spec)
        else:
            sources[name] = Path(src)
    if missing:
        shown = ", ".join(f"{c}/{m}/{'voice' if v else 'silent'}" for c, m, v in missing[:5])
        raise InputError(f"write_study: no video given for {len(missing)} stimuli ({shown})")
    for name, src in sources.items():
        if not src.is_file():
            clip, method, _ = needed[name]
            raise InputError(f"{src}: video file not found (for {clip}/{method})")
    return sources


def write_study(
    out_dir: str | os.PathLike,
    design: Mapping,
    key: Mapping,
    key_path: str | os.PathLike,
    video_files: Mapping[tuple[str, str, bool] | str, str | os.PathLike],
    title: str = "Talking-head questionnaire",
) -> dict[str, Path]:
    """Write the study folder and the key; return their paths.

    ``out_dir`` gets ``index.html``, ``design.json`` and ``videos/<stimulus name>``
    (copies; other files in ``videos/`` are removed, so the folder holds exactly
    this study). ``key_path`` gets the key and must lie outside ``out_dir`` (the
    folder is what respondents receive). ``video_files`` maps ``(clip, method,
    voice)`` -- ``voice=False``: the silent rendering -- or a stimulus name to an
    MP4 file; see :func:`~talkinghead.study.design.required_videos`.
    """
    check_design(design, key)
    out_dir = Path(out_dir)
    key_path = Path(key_path)
    if key_path.resolve().is_relative_to(out_dir.resolve()):
        raise InputError(
            f"{key_path}: the key must not lie inside the study folder {out_dir} "
            "(respondents would see which method is which)"
        )
    sources = _video_sources(key, video_files)
    video_dir = out_dir / design["video_dir"]
    video_dir.mkdir(parents=True, exist_ok=True)
    for old in video_dir.iterdir():
        if old.name not in sources and old.is_file():
            old.unlink()
    for name, src in sources.items():
        with atomic_output(video_dir / name) as tmp:
            shutil.copyfile(src, tmp)
    index = out_dir / "index.html"
    write_text_atomic(index, render_questionnaire(design, title=title))
    design_path = out_dir / "design.json"
    write_text_atomic(design_path, json.dumps(design, indent=1, sort_keys=True) + "\n")
    write_text_atomic(key_path, json.dumps(key, indent=1, sort_keys=True) + "\n")
    return {"index": index, "design": design_path, "key": key_path, "videos": video_dir}


def screenshot_page(
    html_path: str | os.PathLike,
    png_path: str | os.PathLike,
    respondent_id: str | None = "screenshot",
    item_index: int = 0,
    width: int = 1000,
    height: int = 900,
    chromium: str = "/usr/bin/chromium",
    settle_ms: int = 2500,
) -> Path:
    """Save a PNG of the questionnaire page in headless Chromium (needs ``playwright``).

    With ``respondent_id`` the page is started and shows the respondent's item
    ``item_index`` (0-based in their order; answers are left empty); with ``None``
    the start screen is shown.
    """
    try:
        from playwright.sync_api import sync_playwright
    except ImportError as exc:
        raise InputError("screenshot_page: the playwright package is not installed") from exc
    html_path = Path(html_path).resolve()
    if not html_path.is_file():
        raise InputError(f"{html_path}: questionnaire page not found")
    if not Path(chromium).is_file():
        raise InputError(f"{chromium}: chromium not found (apt-get install chromium)")
    png_path = Path(png_path)
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=chromium, args=BROWSER_ARGS)
        try:
            page = browser.new_page(viewport={"width": width, "height": height})
            page.goto(html_path.as_uri())
            if respondent_id is not None:
                page.fill("#respondent-id", respondent_id)
                page.click("#start-btn")
                if item_index and not page.evaluate(f"window.thQuestionnaire.goto({item_index})"):
                    raise InputError(f"screenshot_page: no item {item_index} in the questionnaire")
                # Wait until every video can play through (its first frame shows); a
                # broken video is shown as it is. Chromium's controls keep a loading
                # spinner for about two seconds more: ``settle_ms`` waits that out.
                page.wait_for_function(
                    "Array.from(document.querySelectorAll('video'))"
                    ".every(v => v.readyState >= 4 || v.error)",
                    timeout=15_000,
                )
                page.wait_for_timeout(settle_ms)
            with atomic_output(png_path) as tmp:
                page.screenshot(path=str(tmp), full_page=True)
        finally:
            browser.close()
    return png_path
