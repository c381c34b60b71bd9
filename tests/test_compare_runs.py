"""tools/compare_runs.py: two results folders side by side, one markdown table."""

import importlib.util
import subprocess
import sys

import pytest

from .conftest import REPO

TOOL = REPO / "tools" / "compare_runs.py"
_spec = importlib.util.spec_from_file_location("compare_runs", TOOL)
compare_runs = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(compare_runs)

TABLE1_HEADER = "input,arch,method,parameters,lookahead_ms,corr_frame,corr_time,rmse,n_seeds\n"


def fake_run(root, shape, appearance, codes_corr, median, rows):
    """A results folder holding the three files the tool reads, as the workflow writes them."""
    (root / "aam").mkdir(parents=True)
    (root / "evaluate").mkdir()
    (root / "aam" / "variance.tsv").write_text(
        "part\tcomponents\tvariance_kept\tpaper\n"
        f"shape\t8\t{shape}\t0.98\nappearance\t8\t{appearance}\t0.799\n"
    )
    (root / "aam" / "accuracy.tsv").write_text(
        "metric\tvalue\nframes encoded\t100.0\nframes failed\t2.0\n"
        f"landmark error median (fraction of inter-ocular distance)\t{median}\n"
        "landmark error p95 (fraction of inter-ocular distance)\t0.01\n"
        f"correlation over time, fitted vs true-landmark codes (mean)\t{codes_corr}\n"
    )
    lines = [f"{i},{a},{m},10,,{cf},{ct},0.5,3\n" for i, a, m, cf, ct in rows]
    (root / "evaluate" / "table1.csv").write_text(TABLE1_HEADER + "".join(lines))
    return root


@pytest.fixture
def two_runs(tmp_path):
    a = fake_run(
        tmp_path / "manual",
        0.75,
        0.46,
        0.88,
        0.003,
        [
            ("acoustic", "BBF", "proposed (acoustic)", 0.56, 0.48),
            ("ceiling", "AAM fit", "ceiling (AAM fit vs true-landmark codes)", 0.87, 0.88),
        ],
    )
    b = fake_run(
        tmp_path / "auto",
        0.70,
        0.50,
        0.80,
        0.025,
        [
            ("acoustic", "BBF", "proposed (acoustic)", 0.50, 0.40),
            ("phones", "BBF", "phones only (no emotion label)", 0.39, 0.51),
            ("ceiling", "AAM fit", "ceiling (AAM fit vs true-landmark codes)", 0.80, 0.79),
        ],
    )
    return a, b


def test_table_gives_each_figure_of_both_runs_and_the_difference(two_runs):
    a, b = two_runs
    run = subprocess.run(
        [sys.executable, str(TOOL), str(a), str(b), "--labels", "manual", "automatic"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    assert lines[0] == "| figure | manual | automatic | automatic - manual |"
    assert lines[1] == "|---|---|---|---|"
    rows = {line.split(" | ")[0][2:]: line.split(" | ")[1:] for line in lines[2:]}
    assert rows["variance kept, shape (8 components)"] == ["0.750", "0.700", "-0.050 |"]
    assert rows["variance kept, appearance (8 components)"] == ["0.460", "0.500", "+0.040 |"]
    assert rows["fitted vs true-landmark codes, corr_time"] == ["0.880", "0.800", "-0.080 |"]
    assert rows["fitted landmarks vs truth, median (% IOD)"] == ["0.300", "2.500", "+2.200 |"]
    assert rows["frames the fitter lost"] == ["2.000", "2.000", "+0.000 |"]
    assert rows["Table 1: proposed (acoustic), BBF, corr_time"] == ["0.480", "0.400", "-0.080 |"]
    assert rows["Table 1: proposed (acoustic), BBF, corr_frame"] == ["0.560", "0.500", "-0.060 |"]
    ceiling = "Table 1: ceiling (AAM fit vs true-landmark codes), AAM fit, corr_time"
    assert rows[ceiling] == ["0.880", "0.790", "-0.090 |"]
    # a row only one run has: a dash for the other run and for the difference
    assert rows["Table 1: phones only (no emotion label), BBF, corr_time"] == ["-", "0.510", "- |"]
    # every line a table row; A's rows first, B's extra rows after
    assert all(line.startswith("| ") and line.endswith(" |") for line in lines[2:])
    names = list(rows)
    assert names.index(ceiling) < names.index(
        "Table 1: phones only (no emotion label), BBF, corr_time"
    )


def test_a_missing_file_or_bad_number_is_one_line(two_runs, tmp_path):
    a, b = two_runs
    (b / "evaluate" / "table1.csv").unlink()
    run = subprocess.run(
        [sys.executable, str(TOOL), str(a), str(b)], capture_output=True, text=True, timeout=60
    )
    assert run.returncode == 2 and run.stdout == ""
    assert run.stderr.strip().splitlines() == [
        f"compare_runs: error: {b / 'evaluate' / 'table1.csv'}: not found "
        "(is this a finished run's results folder?)"
    ]
    with pytest.raises(compare_runs.RunError, match="no such results folder"):
        compare_runs.read_run(tmp_path / "nowhere")
    (a / "aam" / "variance.tsv").write_text("part\tcomponents\tvariance_kept\nshape\t8\tlots\n")
    with pytest.raises(compare_runs.RunError, match="'lots' is not a number"):
        compare_runs.read_run(a)
