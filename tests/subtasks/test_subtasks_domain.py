"""Domain data: the shipped chemical-plant domain matches the paper, bad files are named."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from ltlswarm.planners.subtasks import DEFAULT_DOMAIN_DIR, DomainError, load_domain

from helpers.paper_tables import TABLE_S2

# Table S3 of the paper, verbatim (its skill names; counts in its order).
TABLE_S3 = {
    "alkane_gas_flame": ("inspect, operate, liquid_spray, monitor", (2, 1, 1, 2)),
    "high_temp_liquid_flame": ("inspect, lay, liquid_spray, monitor", (2, 2, 1, 2)),
    "high-voltage_electrical_flame": ("inspect, liquid_spray, monitor, operate, lay",
                                      (2, 1, 2, 1, 1)),
    "trapped_person": ("inspect, clean_up, rescue, monitor", (2, 2, 1, 2)),
    "poisoned_person": ("inspect, rescue, gas_spray, monitor", (2, 1, 1, 2)),
    "hydrogen_sulfide_leakage": ("inspect, ignite, monitor, solid_spray", (2, 1, 2, 1)),
    "damaged_tank": ("liquid_spray, monitor, fix", (1, 2, 1)),
}
RESOURCES = {"valve", "switch", "water", "foam", "activated_carbon", "asbestos_felt", "oxygen",
             "metal_net", "antidote"}


def test_robot_types_match_table_s2() -> None:
    """Every robot type has exactly the skills and the 2.0 m/s speed of table S2."""
    domain = load_domain()
    assert {k: set(v.skills) for k, v in domain.robot_types.items()} == TABLE_S2
    assert all(r.max_speed_mps == 2.0 for r in domain.robot_types.values())


def test_tasks_match_table_s3_through_aliases() -> None:
    """Table S3's skill names resolve to table S2 names with the same robot counts."""
    domain = load_domain()
    assert set(domain.task_types()) == set(TABLE_S3)
    for task, (skills, counts) in TABLE_S3.items():
        expected = [(domain.canonical_skill(s.strip()), c)
                    for s, c in zip(skills.split(","), counts, strict=True)]
        assert list(domain.task(task).required_skills) == expected, task


def test_resources_and_feature_kinds() -> None:
    """The nine resources are resource features; every task has an LTL proposition."""
    domain = load_domain()
    assert set(domain.resources) == RESOURCES
    assert {n for n, f in domain.feature_types.items() if f.kind == "resource"} == RESOURCES
    props = [domain.task(t).proposition for t in domain.task_types()]
    assert None not in props
    assert sorted(p for p in props if p is not None) == sorted(
        ["af", "htlf", "hvf", "tp", "poi", "h2s", "tank"])


def test_every_task_has_a_plan() -> None:
    """The plan library holds the paper's plan for every task type."""
    domain = load_domain()
    assert {p.task_type for p in domain.plans} == set(domain.task_types())
    assert "asbestos felt" in domain.plans_for("high_temp_liquid_flame")[0].text


def test_unknown_names_resolve_to_none() -> None:
    """Lookups of unknown names return None rather than guessing."""
    domain = load_domain()
    assert domain.canonical_skill("teleport") is None
    assert domain.canonical_resource("mental_net") is None
    with pytest.raises(KeyError, match="unknown task type"):
        domain.task("water")


def _copy(tmp_path: Path) -> Path:
    target = tmp_path / "dom"
    shutil.copytree(DEFAULT_DOMAIN_DIR, target)
    return target


def test_bad_robot_skill_is_named(tmp_path: Path) -> None:
    """A robot type with a skill the domain lacks is rejected with file and key."""
    target = _copy(tmp_path)
    text = (target / "domain.toml").read_text().replace('skills = ["global_exploration"]',
                                                        'skills = ["teleport"]')
    (target / "domain.toml").write_text(text)
    with pytest.raises(DomainError, match=r"robot_types\.uheli.*teleport"):
        load_domain(target)


def test_bad_plan_task_type_is_named(tmp_path: Path) -> None:
    """A plan for a task type the domain lacks is rejected."""
    target = _copy(tmp_path)
    text = (target / "plans.toml").read_text().replace('task_type = "damaged_tank"',
                                                       'task_type = "alien_invasion"')
    (target / "plans.toml").write_text(text)
    with pytest.raises(DomainError, match="alien_invasion"):
        load_domain(target)


def test_malformed_file_and_missing_folder(tmp_path: Path) -> None:
    """Unparseable files and missing folders raise DomainError, not a crash."""
    with pytest.raises(DomainError, match="no such domain"):
        load_domain(tmp_path / "nope")
    bad = tmp_path / "domain.toml"
    bad.write_text("[skills\n")
    with pytest.raises(DomainError, match="cannot parse"):
        load_domain(bad)


def test_json_single_file_domain(tmp_path: Path) -> None:
    """A one-file JSON domain for another field loads without code changes."""
    data = {
        "domain": {"name": "farm"},
        "skills": {"harvest": {"description": "pick fruit"}, "carry": {}},
        "robot_types": {"picker": {"skills": ["harvest", "carry"], "max_speed_mps": 1.0}},
        "tasks": {"ripe_orchard": {"required_skills": {"harvest": 2, "carry": 1}}},
        "resources": {"crate": {"used_by": ["carry"]}},
        "plans": [{"task_type": "ripe_orchard", "text": "Harvest the fruit, then carry it."}],
    }
    path = tmp_path / "farm.json"
    path.write_text(json.dumps(data))
    domain = load_domain(path)
    assert domain.name == "farm" and domain.task("ripe_orchard").robot_count("harvest") == 2
    assert domain.feature_types["crate"].kind == "resource"
