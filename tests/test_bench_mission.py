"""`ltlswarm bench mission`: the report summary it tabulates, its argument checks, one short run."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ltlswarm.tools.bench import mission
from ltlswarm.tools.cli import main

REPORT = {
    "tasks": {"found": 10, "completed": 9, "failed": 1, "success_rate": 0.9},
    "world": {"tasks_total": 12},
    "subtasks": {"total": 40},
    "ltl": {"violations": 0},
    "operator": {"interactions": 15, "by": {"operator": 12, "default": 3}},
    "events": {"by_kind": {"robot_failure": 1, "new_task_type": 3}},
    "modules": {"subtask_assignment": {"invocations": 33, "mean_s": 0.01}},
}


def test_summary_takes_each_figure_from_the_report() -> None:
    """Every figure of the table comes from the report's own fields."""
    row = mission.summarise(REPORT, 12.34, "/tmp/x")
    assert (row["found"], row["completed"], row["failed"], row["world_tasks"]) == (10, 9, 1, 12)
    assert row["success_rate"] == 0.9 and row["subtasks"] == 40 and row["violations"] == 0
    assert row["operator_interactions"] == 15 and row["operator_by"]["default"] == 3
    assert row["events"] == {"robot_failure": 1, "new_task_type": 3}
    assert row["modules"] == {"subtask_assignment": 33} and row["wall_s"] == 12.3


def test_summary_of_an_empty_report_is_zero_not_an_error() -> None:
    """A report missing sections (a run cut short) gives zeros."""
    row = mission.summarise({}, 1.0)
    assert row["found"] == 0 and row["success_rate"] == 0.0 and row["modules"] == {}


def test_table_shows_ours_beside_the_papers_s4(capsys) -> None:  # type: ignore[no-untyped-def]
    """The printed table has our S4 counts and the paper's, and the baseline ratio."""
    runs = [mission.summarise(REPORT, 10.0), mission.summarise(REPORT, 11.0)]
    base = [mission.summarise({**REPORT, "tasks": {"found": 10, "success_rate": 0.45}}, 9.0)]
    mission._print_difficulty("hard", runs, base)
    text = capsys.readouterr().out
    assert "90.0 ± 0.0 %" in text and "96 ± 0.9 %" in text
    s4 = next(line for line in text.splitlines() if "subtask_scheduling" in line)
    assert s4.split()[-3:] == ["33", "33", "60"]  # ours per run, then the paper's (hard)
    assert "ratio scripted/absent 2.000" in text


@pytest.mark.parametrize("options", [["--difficulty", "extreme"], ["--runs", "0"]])
def test_bad_options_exit_2(options: list[str], capsys) -> None:  # type: ignore[no-untyped-def]
    """An unknown difficulty or no runs is refused before anything runs."""
    assert main(["bench", "mission", *options]) == 2
    assert "bench mission" in capsys.readouterr().err


@pytest.mark.slow
def test_one_short_easy_run_end_to_end(tmp_path: Path) -> None:
    """A 60 s easy mission runs as a subprocess and lands in the JSON with its report dir."""
    out = tmp_path / "bench.json"
    argv = [
        "bench",
        "mission",
        "--difficulty",
        "easy",
        "--runs",
        "1",
        "--baseline",
        "none",
        "--duration",
        "60",
        "--speedup",
        "20",
        "--out",
        str(tmp_path),
        "--json",
        str(out),
    ]
    assert main(argv) == 0
    result = json.loads(out.read_text())["easy"]["runs"][0]
    assert result["exit"] == 0 and result["found"] >= 1 and result["violations"] == 0
    assert Path(result["dir"], "report.json").exists()
