"""Scenario and swarm files: the paper's swarm, group capabilities, clear errors on bad input."""

from __future__ import annotations

from collections import Counter

import pytest

from ltlswarm.planners.world import (
    ScenarioError,
    SwarmConfig,
    group_capability_gaps,
    load_scenario,
    load_swarm,
    make_operator,
)
from ltlswarm.protocols.operator_flow import RequestKind

from helpers.world_helpers import SCENARIOS, domain, write_scenario


def test_paper_swarm_has_40_robots_in_5_groups() -> None:
    """4 uheli, 10 uav, 6 dog, 10 tugv, 10 ugv; five groups; unique ids; known bodies."""
    swarm = load_swarm(SCENARIOS / "swarm_paper.toml", domain())
    assert Counter(r.type for r in swarm.robots) == {
        "uheli": 4,
        "uav": 10,
        "dog": 6,
        "tugv": 10,
        "ugv": 10,
    }
    assert len(swarm.groups) == 5
    assert len({r.id for r in swarm.robots}) == 40
    assert {r.body for r in swarm.robots if r.type == "dog"} == {"quadruped"}
    assert {r.body for r in swarm.robots if r.type in ("uav", "uheli")} == {"mavlink"}


def test_every_group_can_staff_every_task_type_of_table_s3() -> None:
    """Each group has enough robots with each skill for the robot counts of table S3."""
    swarm = load_swarm(SCENARIOS / "swarm_paper.toml", domain())
    assert group_capability_gaps(swarm, domain()) == {}


def test_capability_gaps_are_reported() -> None:
    """A group without a dog cannot rescue, operate or fix, and the gap says so."""
    swarm = load_swarm(SCENARIOS / "swarm_paper.toml", domain())
    no_dog = SwarmConfig(
        "cut", tuple(r for r in swarm.robots if not (r.group == "g2" and r.type == "dog"))
    )
    gaps = group_capability_gaps(no_dog, domain())
    assert set(gaps) == {"g2"}
    assert any("rescue needs 1 robots, group has 0" in g for g in gaps["g2"])


@pytest.mark.parametrize("difficulty", ["easy", "medium", "hard"])
def test_shipped_scenarios_load(difficulty: str) -> None:
    """Each shipped scenario parses, names the paper swarm and a scripted operator."""
    scenario = load_scenario(SCENARIOS / f"plant_{difficulty}.toml", domain())
    assert scenario.difficulty == difficulty and scenario.duration_s == 660.0
    assert scenario.swarm_path is not None and scenario.swarm_path.name == "swarm_paper.toml"
    flow, script = make_operator(scenario)
    assert script is not None
    request = flow.open("q", RequestKind.SCHEME_CONFIRMATION, "g1", 0.0)
    assert request.deadline == 15.0


def test_robot_override_changes_one_body(tmp_path) -> None:
    """A [[robot]] table switches one robot to a kinematic body; unknown ids are refused."""
    text = (SCENARIOS / "swarm_paper.toml").read_text()
    path = tmp_path / "swarm.toml"
    path.write_text(text + '\n[[robot]]\nid = "g1_dog1"\nbody = "kinematic"\n')
    swarm = load_swarm(path, domain())
    assert {r.id: r.body for r in swarm.robots}["g1_dog1"] == "kinematic"
    path.write_text(text + '\n[[robot]]\nid = "g9_dog1"\nbody = "kinematic"\n')
    with pytest.raises(ScenarioError, match="unknown robots"):
        load_swarm(path, domain())


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (('layout = "even"', 'layout = "spiral"'), "plant.layout"),
        (('difficulty = "easy"', 'difficulty = "nightmare"'), "difficulty"),
        (("[tasks]", "[tasks]\nvolcano = 3"), "not a task type"),
        (("[tasks]", "[tasks]\nwater = 3"), "not a task type"),
        (("[tasks]", "[tasks]\ntrapped_person = 5"), "more task features"),
        (("uheli = 150.0, ", ""), "lacks robot types"),
        (("misclassification_rate = 0.0", "misclassification_rate = 1.5"), "misclassification"),
        (("seed = 5", 'seed = "five"'), "seed"),
        (("[plant]", "[plant]\ncolour = 1"), "unknown fields"),
        (("effects = ", 'effects = "missing.toml"\n#'), "no such file"),
        (("[scenario]", "[scenario"), "cannot parse"),
        (("size_m = [1000.0, 1000.0]", "size_m = [1000.0]"), r"plant\.size_m: must be \[low"),
        (("size_m = [1000.0, 1000.0]", "size_m = [1000.0, nan]"), r"plant\.size_m: must be"),
        (("size_m = [1000.0, 1000.0]", "size_m = [900.0, 800.0]"), r"got \[900\.0, 800\.0\]"),
    ],
)
def test_bad_scenarios_name_the_problem(tmp_path, edit, message: str) -> None:
    """Malformed scenario files raise ScenarioError naming the key."""
    path = write_scenario(tmp_path)
    path.write_text(path.read_text().replace(*edit, 1))
    with pytest.raises(ScenarioError, match=message):
        load_scenario(path, domain())


def test_bad_explicit_feature_is_named(tmp_path) -> None:
    """A [[feature]] outside the plant or of an unknown type is refused."""
    from ltlswarm.planners.world import World

    for table, message in [
        ('type = "water"\nposition = [2000.0, 1.0]', "inside the plant"),
        ('type = "unicorn"\nposition = [1.0, 1.0]', "not a feature type"),
    ]:
        path = write_scenario(tmp_path, f"[[feature]]\n{table}\n")
        with pytest.raises(ScenarioError, match=message):
            World.from_config(path, domain())


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ('[[robot]]\nid = "g1_uav1"\nbody = "steam"\n', "body"),
        ('[[robot]]\nid = "g1_uav1"\nstart = [1.0]\n', "start"),
        ('[[robot]]\nbody = "kinematic"\n', "id"),
        ('[groups.g9]\nbase = "north"\nrobots = { uav = 1 }\n', "base"),
        ("[groups.g9]\nrobots = { submarine = 1 }\n", "not a robot type"),
    ],
)
def test_bad_swarm_files_name_the_problem(tmp_path, extra: str, message: str) -> None:
    """Malformed swarm files raise ScenarioError naming the key."""
    path = tmp_path / "swarm.toml"
    path.write_text((SCENARIOS / "swarm_paper.toml").read_text() + "\n" + extra)
    with pytest.raises(ScenarioError, match=message):
        load_swarm(path, domain())
