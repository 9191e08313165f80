"""The second domain, urban flood response, end to end from data only.

configs/domain/urban_flood (its own skills, robot types, task types and missions) with
configs/scenarios/flood_easy.toml: the demo runs in lockstep, every declared flood mission
is judged in report.json, and an independent check of its ordering rules — read from the
missions file's text, over the global trace, without automata (helpers.order_check) —
finds exactly the violations the report lists. Among them a rule of a shape the plant has
not: a pumping task waits for a live wire to be DONE, not only started.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ltlswarm.actors.deploy.builder import MissionSetup
from ltlswarm.planners.subtasks.domain import load_domain
from ltlswarm.tools import demo_cmd

from helpers.order_check import order_rules, order_violations, reported_violations

CONFIGS = Path(demo_cmd.__file__).resolve().parents[1] / "configs"
FLOOD = CONFIGS / "domain" / "urban_flood"


def test_the_flood_domain_loads_with_its_own_words_and_rules() -> None:
    flood, plant = load_domain(FLOOD), load_domain()
    assert not set(flood.skills) & set(plant.skills)
    assert not set(flood.robot_types) & set(plant.robot_types)
    assert not set(flood.task_types()) & set(plant.task_types())
    rules = order_rules(FLOOD)
    assert {m.name for m in flood.missions} == {"flood_response", *rules}
    assert ("lw", "fb", "done") in rules["power_before_water"]
    assert ("sr", "fb", "start") in rules["people_first"]


@pytest.mark.slow
async def test_the_flood_demo_runs_from_data_and_reports_every_order_violation(
    tmp_path,
) -> None:
    setup = MissionSetup.load(CONFIGS / "scenarios" / "flood_easy.toml",
                              operator_policy="scripted")
    assert setup.domain.name == "urban_flood"
    assert await demo_cmd.main(setup, tmp_path, quiet=True, lockstep=True) == 0
    report = json.loads((tmp_path / "report.json").read_text())
    ltl = report["ltl"]
    rules = order_rules(FLOOD)
    assert {m["name"] for m in ltl["missions"]} == {"flood_response", *rules}
    assert all(m["verdict"] in ("satisfied", "unmet", "violated") for m in ltl["missions"])
    for name, mission_rules in rules.items():
        assert reported_violations(ltl, name, mission_rules) == order_violations(
            ltl["trace"], mission_rules), name
    tasks = report["tasks"]
    assert tasks["completed"] > 0
    assert tasks["completed"] + tasks["failed"] + tasks["open"] == tasks["found"]
    types = {t["type"] for t in tasks["list"]}
    assert types <= set(setup.domain.task_types()) | {"exploration", "search_area"}


def test_the_order_check_itself() -> None:
    """A basement pumped while a known live wire runs (not done) breaks the done-rule; a
    rescue boat launched then keeps the start-rule."""
    rules = {("lw", "fb", "done"), ("lw", "sr", "start")}
    trace = [
        {"task": "w", "type": "lw", "kind": "found", "time": 1.0},
        {"task": "b", "type": "fb", "kind": "found", "time": 2.0},
        {"task": "s", "type": "sr", "kind": "found", "time": 2.5},
        {"task": "w", "type": "lw", "kind": "start", "time": 3.0},
        {"task": "s", "type": "sr", "kind": "start", "time": 4.0},
        {"task": "b", "type": "fb", "kind": "start", "time": 5.0},
        {"task": "w", "type": "lw", "kind": "done", "time": 6.0},
    ]
    assert order_violations(trace, rules) == {("w", "b")}
    later = [*trace[:5], {"task": "w", "type": "lw", "kind": "done", "time": 4.5}, trace[5]]
    assert order_violations(later, rules) == set()
