"""`ltlswarm assign`: JSON and table output, exit codes, bad input named."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ltlswarm.planners.assignment.checker import check
from ltlswarm.tools.cli import main

from helpers.assign_helpers import instance, robot, subtask

EXAMPLE = Path(__file__).resolve().parents[2] / "configs" / "assignment" / "example_3x5.json"


def test_json_output_is_a_checked_result(capsys: pytest.CaptureFixture[str]) -> None:
    """--json prints the result object (plus the checker's verdict) and exits 0."""
    assert main(["assign", str(EXAMPLE), "--json", "--seconds", "10"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["check"] == []
    assert check(json.loads(EXAMPLE.read_text()), payload) == []
    assert {u["subtask"] for u in payload["unassigned"]} == {"fly_over"}


def test_table_output_and_milp(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """The table names status, schedule and reasons; --solver milp works too."""
    path = tmp_path / "tiny.json"
    path.write_text(json.dumps(instance([robot("a", ["x"])], [subtask("s", "x", 2.0),
                                                              subtask("t", "fly")])))
    assert main(["assign", str(path)]) == 0
    out = capsys.readouterr().out
    assert "status optimal (proven), makespan 2.0 s" in out
    assert "t: needs 1 robot(s) with skill 'fly'" in out and "check: valid" in out
    assert main(["assign", str(path), "--solver", "milp", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["makespan"] == 2.0


def test_bad_input_exits_2_with_the_reason(capsys: pytest.CaptureFixture[str],
                                           tmp_path: Path) -> None:
    """Missing file, non-JSON and invalid instances exit 2 with a message on stderr."""
    assert main(["assign", str(tmp_path / "missing.json")]) == 2
    assert "cannot read" in capsys.readouterr().err
    (tmp_path / "bad.json").write_text("{nope")
    assert main(["assign", str(tmp_path / "bad.json")]) == 2
    assert "is not JSON" in capsys.readouterr().err
    (tmp_path / "worse.json").write_text(json.dumps({"robots": [], "subtasks": [{"id": 1}]}))
    assert main(["assign", str(tmp_path / "worse.json")]) == 2
    assert "subtasks[0].id" in capsys.readouterr().err


def test_nothing_dispatchable_exits_1(tmp_path: Path) -> None:
    """An instance where nothing can be dispatched exits 1."""
    path = tmp_path / "hopeless.json"
    path.write_text(json.dumps(instance([robot("a", ["x"])], [subtask("s", "y")])))
    assert main(["assign", str(path), "--json"]) == 1


@pytest.mark.parametrize(("option", "value"), [("--seconds", "-1"), ("--seconds", "nan"),
                                               ("--workers", "-2")])
def test_bad_numeric_options_exit_2(capsys: pytest.CaptureFixture[str], option: str,
                                    value: str) -> None:
    """A negative or NaN time bound, or negative workers, exits 2 naming the option."""
    assert main(["assign", str(EXAMPLE), option, value]) == 2
    captured = capsys.readouterr()
    assert option in captured.err and value in captured.err and captured.out == ""
