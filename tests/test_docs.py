"""The documents: docs/results.md is current with the reference run, every fenced shell command
of README.md still parses and names things that exist, links resolve, commits are named only
in CHANGELOG.md."""

from __future__ import annotations

import copy
import json
import re
import shlex
import subprocess
import sys
from functools import cache
from pathlib import Path

import pytest
import yaml

from talkinghead import evaluation as ev
from talkinghead import results_page as rp
from talkinghead.errors import InputError
from talkinghead.networks import PAPER_LAYOUTS
from talkinghead.reference import read_reference
from talkinghead.savee import parse_clip_id

from .conftest import REPO, SNAKEMAKE

README = REPO / "README.md"
DOCS = REPO / "docs"
TEMPLATE = DOCS / "results.md.in"
BIN = Path(sys.executable).parent


# --- docs/results.md ----------------------------------------------------------------------


def test_results_page_is_current():
    page = rp.build(REPO / "reference" / "synthetic.json", TEMPLATE)
    assert (DOCS / "results.md").read_text(encoding="utf-8") == page, (
        "docs/results.md is stale: run `make docs`"
    )


@pytest.fixture
def reference() -> dict:
    return read_reference(REPO / "reference" / "synthetic.json")


def _moved(reference: dict, network: str, score: str, by: float) -> dict:
    moved = copy.deepcopy(reference)
    for row in moved["table1"]:
        if row["network"] == network:
            row[score] += by
    return moved


def test_page_numbers_are_read_from_the_reference(reference):
    template = (
        "{{cell:acoustic BBF:corr_time}} / {{diff:acoustic BBF - phonetic BBF:corr_time}}\n{{rows}}"
    )
    before = rp.render(template, reference, written_for=None)
    assert before.startswith(rp.GENERATED + "0.478 ± 0.022 / -0.158\n")
    # one seed 0.3 higher: the mean 0.1 higher, the difference to the phoneme network too
    after = rp.render(
        template, _moved(reference, "acoustic_BBF_s0", "corr_time", 0.3), written_for=None
    )
    assert after.startswith(rp.GENERATED + "0.578 ± 0.195 / -0.058\n")
    assert "| proposed (acoustic) | BBF | 3 | 0.564 ± 0.047 | 0.578 ± 0.195 |" in after


def test_another_reference_is_refused_until_the_text_is_checked(reference):
    moved = _moved(reference, "phonetic_FBF_s1", "rmse", 1e-9)
    assert rp.table1_digest(moved) != rp.WRITTEN_FOR
    with pytest.raises(InputError, match="WRITTEN_FOR"):
        rp.render(TEMPLATE.read_text(encoding="utf-8"), moved)


@pytest.mark.parametrize(
    "placeholder, message",
    [
        ("{{nonsense}}", "unknown placeholder"),
        ("{{cell:acoustic XYZ:corr_time}}", "no Table 1 row"),
        ("{{mean:acoustic BBF:loss}}", "expected ROW:SCORE"),
        ("{{diff:acoustic BBF - phones FBF:corr_time}}", "no difference"),
    ],
)
def test_bad_placeholder_is_named(reference, placeholder, message):
    with pytest.raises(InputError, match=message):
        rp.render(placeholder, reference, written_for=None)


def test_readme_summary_matches_the_reference(reference):
    """The README's short results quote Table 1's ranges (two decimals) as the page has them."""
    table = rp.seed_table1(rp.seed_scores(reference))
    text = " ".join(README.read_text(encoding="utf-8").split())

    def span(values) -> str:
        return f"{min(values):.2f}-{max(values):.2f}"

    for inp in ("acoustic", "phonetic"):
        rows = table[(table["input"] == inp) & table["arch"].isin(PAPER_LAYOUTS)]
        assert span(rows["corr_time"]) in text, f"README: {inp} range {span(rows['corr_time'])}"
        assert span(ev.PAPER_TABLE1[inp].values()) in text


def test_page_says_which_corpus():
    head = (DOCS / "results.md").read_text(encoding="utf-8")[:800]
    assert "simulated speaker (`synthetic`), not SAVEE DC" in head


def test_check_mode_reports_a_stale_page(tmp_path, capsys):
    out = tmp_path / "results.md"
    out.write_text("old\n")
    args = ["--reference", str(REPO / "reference/synthetic.json"), "--template", str(TEMPLATE)]
    assert rp.main([*args, "--output", str(out), "--check"]) == 1
    assert rp.main([*args, "--output", str(out)]) == 0
    assert rp.main([*args, "--output", str(out), "--check"]) == 0
    assert "current" in capsys.readouterr().out


# --- the README and the documents ---------------------------------------------------------


def _documents() -> list[Path]:
    return [README, REPO / "CHANGELOG.md", *sorted(DOCS.glob("*.md")), TEMPLATE]


def test_readme_is_short_and_reads_top_to_bottom():
    text = README.read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 250
    assert not re.search(r"\b(above|below)\b", text), "a reference to another part of the README"


COMMIT = re.compile(r"\b(?=[0-9a-f]*[a-f])(?=[0-9a-f]*[0-9])[0-9a-f]{7,40}\b")


@pytest.mark.parametrize("path", [p for p in _documents() if p.name != "CHANGELOG.md"])
def test_only_the_changelog_names_commits(path):
    found = COMMIT.findall(path.read_text(encoding="utf-8"))
    assert not found, f"{path.name} names commits {found}: move them to CHANGELOG.md"


def _slug(heading: str) -> str:
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


@pytest.mark.parametrize("path", _documents(), ids=lambda p: p.name)
def test_links_resolve(path):
    text = path.read_text(encoding="utf-8")
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"[a-z]+://", target):
            continue
        file, _, anchor = target.partition("#")
        linked = (path.parent / file).resolve() if file else path
        assert linked.exists(), f"{path.name}: link {target!r} to nothing"
        if anchor and linked.suffix == ".md":
            headings = re.findall(r"^#+ (.+)$", linked.read_text(encoding="utf-8"), re.M)
            assert anchor in {_slug(h) for h in headings}, f"{path.name}: no heading #{anchor}"


# --- every fenced shell command of the README ---------------------------------------------


def readme_commands() -> list[list[str]]:
    """Each command of the README's ```sh blocks as words (comments dropped, lines joined)."""
    text = README.read_text(encoding="utf-8")
    out = []
    for block in re.findall(r"^```sh\n(.*?)^```", text, re.M | re.S):
        for line in block.replace("\\\n", " ").splitlines():
            words = shlex.split(line, comments=True)
            if words:
                out.append(words)
    return out


#: snakemake's options the README uses: how many values each takes (-1: any number).
SNAKEMAKE_OPTIONS = {
    "--cores": 1,
    "--configfile": 1,
    "--workflow-profile": 1,
    "--report": 1,
    "-n": 0,
    "--unlock": 0,
    "--forcerun": -1,
    "-R": -1,
}


def parse_snakemake(words: list[str]) -> dict:
    """``{"options": {name: [values]}, "targets": [...]}`` of a README snakemake command."""
    options: dict[str, list[str]] = {}
    targets: list[str] = []
    i = 1
    while i < len(words):
        word = words[i]
        if word.startswith("-"):
            if word not in SNAKEMAKE_OPTIONS:
                raise AssertionError(f"README: snakemake option {word} not known to this test")
            n = SNAKEMAKE_OPTIONS[word]
            values = []
            i += 1
            while i < len(words) and (n < 0 or len(values) < n) and not words[i].startswith("-"):
                values.append(words[i])
                i += 1
            options.setdefault(word, []).extend(values)
        else:
            targets.append(word)
            i += 1
    return {"options": options, "targets": targets}


@cache
def _help(*command: str) -> str:
    proc = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"{' '.join(command)}: {proc.stderr[-2000:]}"
    return proc.stdout


def _plan() -> dict:
    """The README's commands, sorted into the checks below: the snakemake ones grouped by
    (profile, config file), so that one dry run builds each group's DAG once."""
    plan = {"make": [], "talkinghead": [], "snakemake": {}, "other": [], "aliases": {}}
    for words in readme_commands():
        head = words[0]
        if head == "snakemake":
            parsed = parse_snakemake(words)
            opts = parsed["options"]
            key = (opts.get("--workflow-profile", [""])[0], opts.get("--configfile", [""])[0])
            plan["snakemake"].setdefault(key, []).append((words, parsed))
        elif head in ("make", "talkinghead"):
            plan[head].append(words)
        else:
            plan["other"].append(words)
            if head == "cp":
                plan["aliases"][words[2]] = words[1]
    return plan


PLAN = _plan()


def test_the_readme_has_commands():
    assert PLAN["make"] and PLAN["talkinghead"] and len(PLAN["snakemake"]) >= 4


@pytest.mark.parametrize("words", PLAN["make"], ids=" ".join)
def test_make_target_exists(words):
    proc = subprocess.run(["make", "-n", *words[1:]], cwd=REPO, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


@pytest.mark.parametrize("words", PLAN["talkinghead"], ids=" ".join)
def test_talkinghead_command_parses(words):
    sub = [w for w in words[1:2] if not w.startswith("-")]
    text = _help(str(BIN / "talkinghead"), *sub, "--help")
    for flag in [w for w in words[1:] if w.startswith("--")]:
        known = re.search(re.escape(flag) + r"(?![\w-])", text)
        assert known, f"{' '.join(words)}: {flag} is not an option of talkinghead {sub}"


@pytest.mark.parametrize("words", PLAN["other"], ids=" ".join)
def test_other_command(words):
    head = words[0]
    if head == "source":
        assert words[1] == ".venv/bin/activate"
        assert re.search(r"^VENV \?= \.venv$", (REPO / "Makefile").read_text(), re.M)
        assert (BIN / "activate").is_file()  # the set-up's virtual environment has one
    elif head == "cp":
        assert (REPO / words[1]).is_file() and (REPO / words[2]).parent.is_dir()
    else:
        raise AssertionError(f"README command {' '.join(words)!r}: no check in tests/test_docs.py")


def _small_savee_config(tiny_savee: Path, tmp_path: Path) -> Path:
    """config/savee.yaml on the tests' tiny SAVEE tree (16 clips), with an empty annotation
    file per clip (a dry run reads none)."""
    for wav in (tiny_savee / "AudioData" / "DC").glob("*.wav"):
        folder = tiny_savee / "Landmarks" / "DC" / parse_clip_id(wav.name).clip_id
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "00000.pts").write_text("")
    config = yaml.safe_load((REPO / "config" / "savee.yaml").read_text())
    config["corpus"].update(name="dc", root=str(tiny_savee), transcripts="")
    config["split"] = {"seed": 0, "n_val": 2, "n_test": 2}
    config["aam"] = {"n_shape": 1, "n_appearance": 1}
    path = tmp_path / "savee_small.yaml"
    path.write_text(yaml.safe_dump(config))
    return path


@pytest.mark.parametrize("key", list(PLAN["snakemake"]), ids=lambda k: "+".join(k) or "default")
def test_snakemake_commands_dry_run(key, tmp_path, request):
    profile, configfile = key
    commands = PLAN["snakemake"][key]
    known = _help(SNAKEMAKE, "--help")
    targets, forcerun, rerun = [], [], []
    for words, parsed in commands:
        for option in parsed["options"]:
            assert option in known, f"{' '.join(words)}: {option} is not a snakemake option"
        targets += parsed["targets"]
        forcerun += parsed["options"].get("--forcerun", [])
        rerun += parsed["options"].get("-R", [])
    cmd = [SNAKEMAKE, "-n", "--cores", "2", "--snakefile", str(REPO / "Snakefile")]
    cmd += ["--directory", str(tmp_path)]
    if profile:
        assert (REPO / profile / "config.yaml").is_file()
        cmd += ["--workflow-profile", str(REPO / profile)]
    configfile = PLAN["aliases"].get(configfile, configfile)
    if configfile == "config/savee.yaml":
        # the shipped SAVEE config points at a placeholder: use the tests' tiny SAVEE tree
        tiny_savee = request.getfixturevalue("tiny_savee")
        cmd += ["--configfile", str(_small_savee_config(tiny_savee, tmp_path))]
        targets = [t.replace("results/synthetic/", "results/dc/") for t in targets]
    elif configfile:
        cmd += ["--configfile", str(REPO / configfile)]
    cmd += targets
    if forcerun:
        cmd += ["--forcerun", *forcerun]
    if rerun:
        cmd += ["-R", *rerun]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert proc.returncode == 0, json.dumps(cmd) + "\n" + (proc.stdout + proc.stderr)[-3000:]
    assert "This was a dry-run" in proc.stdout
