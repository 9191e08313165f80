"""The realistic assignment generator runs on any domain's data, not only the plant's.

A made-up domain (other skills, robot types and task types, built with `build_domain`):
its robots but the search-only ones form the fleet, schemes are padded with its
exploration and carrying skills, and CP-SAT's plans pass the checker and match
exhaustive search on small instances.
"""

from __future__ import annotations

import random

import pytest

from ltlswarm.planners.assignment.exhaustive import solve_exhaustive
from ltlswarm.planners.assignment.generate import realistic_instance
from ltlswarm.planners.assignment.instance import TICKS_PER_SECOND, parse_instance
from ltlswarm.planners.subtasks.domain import build_domain
from ltlswarm.planners.subtasks.domain_model import Domain

from helpers.assign_helpers import solve_checked

ORCHARD = {
    "domain": {"name": "orchard", "exploration_skills": ["scan"], "exploration_success": 0.6},
    "skills": {"scan": {"primitive": "search", "duration_s": 50.0, "success": 0.99},
               "sniff": {"duration_s": 10.0}, "prune": {"duration_s": 40.0, "success": 0.8},
               "haul": {"primitive": "carry", "duration_s": 25.0},
               "spray": {"duration_s": 15.0}},
    "robot_types": {
        "kite": {"platform": "multirotor", "max_speed_mps": 6.0, "skills": ["scan"]},
        "crawler": {"platform": "wheeled", "max_speed_mps": 1.5,
                    "skills": ["scan", "sniff", "spray", "haul"]},
        "goat": {"platform": "quadruped", "max_speed_mps": 1.0,
                 "skills": ["scan", "sniff", "prune", "haul"]},
    },
    "tasks": {
        "blight": {"proposition": "bl", "required_skills": {"sniff": 1, "spray": 1}},
        "windfall": {"proposition": "wf", "required_skills": {"haul": 2}},
        "overgrowth": {"proposition": "og", "required_skills": {"sniff": 2, "prune": 1}},
    },
}


def orchard() -> Domain:
    return build_domain(ORCHARD, source="<orchard>")


def test_the_fleet_and_the_steps_come_from_the_domain() -> None:
    """No search-only robot in the fleet; every step's skill is the domain's, padded steps
    are its exploration and carrying skills, exploration steps get its success."""
    domain = orchard()
    raw = realistic_instance(random.Random(2), tasks=6, robots=5, steps=4, domain=domain)
    parse_instance(raw)
    assert {r["id"].rstrip("0123456789") for r in raw["robots"]} == {"crawler", "goat"}
    skills = {s["skill"] for s in raw["subtasks"]}
    required = {skill for t in ORCHARD["tasks"].values() for skill in t["required_skills"]}
    assert skills <= required | {"scan", "haul"} and "scan" in skills
    assert {s["success"] for s in raw["subtasks"] if s["skill"] == "scan"} == {0.6}


@pytest.mark.parametrize("seed", range(8))
def test_made_up_instances_solve_to_the_exhaustive_optimum(seed: int) -> None:
    """Small instances of the made-up domain: CP-SAT's plan passes the checker and has
    the exhaustive optimum's value and makespan."""
    raw = realistic_instance(random.Random(seed), tasks=1, robots=3, steps=4,
                             schemes=1 + seed % 2, area=30.0, domain=orchard())
    result = solve_checked(raw)
    oracle = solve_exhaustive(raw)
    assert result["status"] == "optimal" and result["proven"]
    assert round((result["makespan"] - raw["time"]) * TICKS_PER_SECOND) == oracle.makespan_ticks
