"""The allocation benchmark generator runs on any domain's data, not only the plant's.

A made-up domain (other task types, propositions, skills and robot types, built with
`build_domain`) gets a case from defaults alone; its derived missions follow its declared
ones; a small case of it matches exhaustive enumeration. The plant's bench file agrees
with the plant's declared missions, and bad bench data names the key.
"""

from __future__ import annotations

import pytest

from ltlswarm.planners.allocation.exhaustive import exhaustive_optimum
from ltlswarm.planners.allocation.greedy import greedy_allocation
from ltlswarm.planners.allocation.scenarios import (
    BenchSpecError,
    bench_instance,
    bench_spec,
    derived_missions,
    paper_instance,
    spec_from_data,
)
from ltlswarm.planners.allocation.search import Allocator
from ltlswarm.planners.allocation.verify import plan_problems
from ltlswarm.planners.ltl import parse
from ltlswarm.planners.subtasks.domain import build_domain, load_domain
from ltlswarm.planners.subtasks.domain_model import Domain

ORCHARD = {
    "domain": {"name": "orchard", "exploration_skills": ["scan"],
               "exploration_duration_s": 45.0},
    "skills": {"scan": {"primitive": "search", "duration_s": 50.0},
               "sniff": {"duration_s": 10.0}, "prune": {"duration_s": 40.0},
               "haul": {"primitive": "carry", "duration_s": 25.0},
               "spray": {"duration_s": 15.0}},
    "robot_types": {
        "kite": {"platform": "multirotor", "max_speed_mps": 6.0, "skills": ["scan"]},
        "crawler": {"platform": "wheeled", "max_speed_mps": 1.5,
                    "skills": ["sniff", "spray", "haul"]},
        "goat": {"platform": "quadruped", "max_speed_mps": 1.0,
                 "skills": ["sniff", "prune", "haul"]},
    },
    "tasks": {
        "blight": {"proposition": "bl", "required_skills": {"sniff": 1, "spray": 1}},
        "windfall": {"proposition": "wf", "required_skills": {"haul": 2}},
        "overgrowth": {"proposition": "og", "required_skills": {"sniff": 1, "prune": 1}},
    },
    "missions": [
        {"name": "answered", "formula": "G(found_bl -> F done_bl) & G(found_wf -> F done_wf)"},
        {"name": "blight_first",
         "formula": "G(found_bl -> (!start_og W (start_bl | ended_bl))) & "
                    "G(found_bl -> (!start_wf W (start_bl | ended_bl)))"},
    ],
}


def orchard(**changes: dict) -> Domain:
    return build_domain({**ORCHARD, **changes}, source="<orchard>")


def test_a_made_up_domain_gets_a_case_from_defaults() -> None:
    """Five instances per task type lasting its skills' durations, exploration tasks of
    its first exploration skill, one group per robot type: every task has a group."""
    spec = spec_from_data(orchard(), {})
    assert [(d.proposition, d.count, d.duration) for d in spec.draws] == [
        ("bl", 5, 25.0), ("wf", 5, 25.0), ("og", 5, 50.0), ("explore", 5, 45.0)]
    assert [(g.id, g.speed) for g in spec.groups] == [
        ("kite", 6.0), ("crawler", 1.5), ("goat", 1.0)]
    instance = bench_instance(spec, seed=4, area=200.0)
    assert len(instance.tasks) == 20 and len({t.id for t in instance.tasks}) == 20
    assert all(any(g.can_do(t) for g in instance.groups) for t in instance.tasks)
    assert bench_instance(spec, seed=4, area=200.0) == instance  # deterministic


def test_default_groups_are_the_domain_s_example_groups() -> None:
    """With example groups (groups.toml), the defaults are those, with their robots'
    own skills and the slowest robot's speed."""
    domain = orchard(groups={"team": {"robots": [
        {"id": "k1", "type": "kite"}, {"id": "c1", "type": "crawler", "skills": ["sniff"]}]}})
    (team,) = spec_from_data(domain, {}).groups
    assert (team.id, team.skills, team.speed) == ("team", frozenset({"scan", "sniff"}), 1.5)


def test_derived_missions_follow_the_declared_ones() -> None:
    """The types blight waits for none, the others wait for it; bl and wf must be done."""
    missions = derived_missions(orchard())
    assert [(m.id, parse(m.formula)) for m in missions] == [
        ("order_1", parse("!(wf | og) U bl")), ("complete", parse("F bl & F wf"))]
    assert derived_missions(orchard(missions=[])) == ()


def test_a_made_up_domain_case_is_planned_and_checked() -> None:
    """The default case of the made-up domain: a feasible plan that passes the mission
    check and is no worse than the greedy baseline."""
    instance = bench_instance(spec_from_data(orchard(), {}), seed=1, area=150.0)
    allocator = Allocator(instance)
    result = allocator.solve(max_expansions=40)
    assert result.feasible and plan_problems(instance, result) == []
    greedy = greedy_allocation(instance, allocator.sync).makespan
    assert result.makespan is not None and greedy is not None and result.makespan <= greedy


@pytest.mark.parametrize("seed", range(6))
def test_a_small_made_up_case_matches_exhaustive_enumeration(seed: int) -> None:
    """Counts from the data: a case small enough to enumerate, optimal with the search."""
    data = {"tasks": {"blight": {"count": 2}, "windfall": {"count": 1},
                      "overgrowth": {"count": 1, "duration_s": 30.0}},
            "exploration": {"count": 1},
            "groups": {"air": {"kite": 1}, "ground": {"crawler": 2, "goat": 1},
                       "crew": {"goat": 1, "crawler": 1}}}
    instance = bench_instance(spec_from_data(orchard(), data), seed=seed, area=100.0)
    allocator = Allocator(instance)
    result = allocator.solve(budget=10.0)
    oracle = exhaustive_optimum(instance, allocator.sync)
    assert oracle.makespan is not None and result.makespan is not None
    assert result.makespan == pytest.approx(oracle.makespan, rel=1e-6)
    assert plan_problems(instance, result, allocator.sync) == []


def test_the_plant_bench_file_keeps_the_declared_order() -> None:
    """The plant's stated bench missions include the order derived from its declared
    missions (missions.toml), and its case is the paper-sized one."""
    plant = load_domain()
    spec = bench_spec(plant)
    stated = {parse(m.formula) for m in spec.missions}
    derived = [m for m in derived_missions(plant) if m.id.startswith("order_")]
    assert len(derived) == 2 and {parse(m.formula) for m in derived} <= stated
    instance = paper_instance(0)
    assert (len(instance.tasks), len(instance.groups), len(instance.missions)) == (41, 5, 6)
    assert spec.removed_group in {g.id for g in instance.groups}


@pytest.mark.parametrize(("data", "message"), [
    ({"tasks": {"frost": {}}}, "tasks.frost"),
    ({"groups": {"g": {"yak": 1}}}, "groups.g"),
    ({"groups": {"g": {"goat": 0}}}, "groups.g"),
    ({"tasks": {"blight": {"count": -1}}}, "tasks.blight"),
    ({"exploration": {"skills": ["fly"]}}, "exploration.skills"),
    ({"missions": [{"id": "m"}]}, "missions[0]"),
    ({"online": {"remove_group": "nobody"}}, "online.remove_group"),
])
def test_bad_bench_data_names_the_key(data: dict, message: str) -> None:
    with pytest.raises(BenchSpecError, match=message.replace("[", r"\[")):
        spec_from_data(orchard(), data, "bench.toml")
