"""`ltlswarm allocate` and `ltlswarm bench allocate` end to end (in process)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ltlswarm.tools.cli import main

INSTANCE = {
    "missions": [{"id": "order", "formula": "!b U a"}, {"id": "all", "formula": "F a & F b"}],
    "tasks": [
        {"id": "a1", "proposition": "a", "site": [10, 0], "duration": 5, "skills": ["x"]},
        {"id": "b1", "type": "b", "site": [0, 10], "duration": 3},
    ],
    "groups": [
        {"id": "g1", "skills": ["x"], "position": [0, 0], "speed": 1},
        {"id": "g2", "skills": [], "position": [0, 0], "speed": 2},
    ],
}


def _write(tmp_path: Path, data: object) -> str:
    path = tmp_path / "instance.json"
    path.write_text(json.dumps(data))
    return str(path)


def test_allocate_json_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--json prints the documented result document with an optimal plan."""
    code = main(["allocate", _write(tmp_path, INSTANCE), "--budget", "2", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["status"] == "optimal"
    assert out["trace"] == ["a1", "b1"] and out["makespan"] == 15.0
    assert {g["id"] for g in out["groups"]} == {"g1", "g2"}
    assert all(m["satisfied"] for m in out["missions"])


def test_allocate_text_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The text form lists each group's tasks with start and end times."""
    assert main(["allocate", _write(tmp_path, INSTANCE)]) == 0
    out = capsys.readouterr().out
    assert "group g1" in out and "a1" in out and "makespan: 15.0" in out


def test_allocate_infeasible_and_malformed(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    """Infeasible: exit 1 with the explanation; malformed: exit 2 naming the field."""
    bad = json.loads(json.dumps(INSTANCE))
    bad["tasks"][0]["skills"] = ["teleport"]
    assert main(["allocate", _write(tmp_path, bad)]) == 1
    assert "no_capable_group" in capsys.readouterr().out
    bad["tasks"][0]["site"] = "here"
    assert main(["allocate", _write(tmp_path, bad)]) == 2
    assert "tasks[0].site" in capsys.readouterr().err
    assert main(["allocate", str(tmp_path / "missing.json")]) == 2


def test_bench_allocate_runs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The benchmark runs one paper-sized case and writes its figures as JSON."""
    target = tmp_path / "bench.json"
    code = main(["bench", "allocate", "--seeds", "1", "--budget", "0.5", "--json", str(target)])
    assert code == 0
    (row,) = json.loads(target.read_text())["paper_cases"]
    assert row["tasks"] == 41 and row["groups"] == 5 and row["monitor_ok"]
    assert row["makespan"] <= row["greedy_makespan"]
    assert "ratio" in capsys.readouterr().out


def test_allocate_reads_standard_input(monkeypatch: pytest.MonkeyPatch,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    """'-' reads the instance from standard input."""
    import io

    monkeypatch.setattr("sys.stdin", io.StringIO(json.dumps(INSTANCE)))
    assert main(["allocate", "-", "--json", "--max-expansions", "50"]) == 0
    assert json.loads(capsys.readouterr().out)["trace"] == ["a1", "b1"]


@pytest.mark.parametrize(("option", "value"), [("--budget", "-1"), ("--budget", "nan"),
                                               ("--max-expansions", "-3")])
def test_allocate_refuses_bad_budgets(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                      option: str, value: str) -> None:
    """A negative or NaN budget exits 2 naming the option instead of searching nothing."""
    assert main(["allocate", _write(tmp_path, INSTANCE), option, value]) == 2
    captured = capsys.readouterr()
    assert option in captured.err and value in captured.err and captured.out == ""


@pytest.mark.parametrize("extra", [["--budget", "nan"], ["--seeds", "0"], ["--oracle", "-1"]])
def test_bench_allocate_refuses_bad_options(extra: list[str],
                                            capsys: pytest.CaptureFixture[str]) -> None:
    """A NaN budget, no seeds or a negative oracle count exits 2 naming the option."""
    assert main(["bench", "allocate", *extra]) == 2
    assert extra[0] in capsys.readouterr().err


ORCHARD_TOML = """
[domain]
name = "orchard"
exploration_skills = ["scan"]
[skills.scan]
primitive = "search"
[skills.sniff]
[skills.spray]
[skills.haul]
primitive = "carry"
[robot_types.kite]
skills = ["scan"]
[robot_types.crawler]
skills = ["sniff", "spray", "haul"]
[tasks.blight]
proposition = "bl"
required_skills = { sniff = 1, spray = 1 }
[tasks.windfall]
proposition = "wf"
required_skills = { haul = 1 }
"""
ORCHARD_MISSIONS = """
[[missions]]
name = "blight_first"
formula = "G(found_bl -> F done_bl) & G(found_bl -> (!start_wf W (start_bl | ended_bl)))"
"""


def test_bench_allocate_runs_on_another_domain(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    """`--domain`: a domain folder without a bench file gets the default case."""
    (tmp_path / "domain.toml").write_text(ORCHARD_TOML)
    (tmp_path / "missions.toml").write_text(ORCHARD_MISSIONS)
    target = tmp_path / "bench.json"
    assert main(["bench", "allocate", "--domain", str(tmp_path), "--seeds", "1", "--budget",
                 "0.3", "--json", str(target)]) == 0
    (row,) = json.loads(target.read_text())["paper_cases"]
    assert (row["tasks"], row["groups"], row["missions"]) == (15, 2, 2) and row["monitor_ok"]
    assert "case of orchard" in capsys.readouterr().out
