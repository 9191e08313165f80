"""Incremental use: new missions, tasks and lost groups continue from the current plans."""

from __future__ import annotations

import random

from ltlswarm.planners.allocation.exhaustive import exhaustive_optimum
from ltlswarm.planners.allocation.instance import Instance, Mission
from ltlswarm.planners.allocation.scenarios import paper_instance, random_small_instance
from ltlswarm.planners.allocation.search import Allocator
from ltlswarm.planners.allocation.verify import plan_problems

from helpers.alloc_helpers import group, instance, task


def _base() -> Instance:
    return instance([("m1", "F a & F b")],
                    [task("a1", "a", (10, 0), 5), task("b1", "b", (0, 10), 5)],
                    [group("g1", position=(0, 0)), group("g2", position=(0, 0))])


def test_add_task_extends_the_current_plan() -> None:
    """A new task is added to the incumbent's plans at once (first plan after 0 rounds)."""
    allocator = Allocator(_base())
    before = allocator.solve(budget=2.0)
    allocator.add_task(task("c1", "c", (5, 5), 2))
    quick = allocator.solve(max_expansions=0)  # only the dive from the re-seeded plan
    assert quick.feasible and set(quick.trace) == {"a1", "b1", "c1"}
    kept = [t for t in quick.trace if t != "c1"]
    assert kept == [t for t in before.trace]
    full = allocator.solve(budget=2.0)
    extended = Instance(_base().missions, (*_base().tasks, task("c1", "c", (5, 5), 2)),
                        _base().groups)
    assert plan_problems(extended, full) == []
    best = exhaustive_optimum(extended).objective
    assert full.objective is not None and best is not None
    assert abs(full.objective - best) < 1e-6


def test_add_mission_constrains_the_plans() -> None:
    """After adding !b U a, the returned plan completes a before b, and stays optimal."""
    allocator = Allocator(_base())
    allocator.solve(budget=2.0)
    allocator.add_mission(Mission("m2", "!a U b"))
    result = allocator.solve(budget=2.0)
    assert result.trace.index("b1") < result.trace.index("a1")
    assert [v.mission_id for v in result.missions] == ["m1", "m2"]
    assert all(v.satisfied for v in result.missions)


def test_remove_group_reallocates_its_tasks() -> None:
    """A lost group's tasks go to the others; plans that never used it are kept."""
    allocator = Allocator(_base())
    before = allocator.solve(budget=2.0)
    used = {plan.group_id for plan in before.groups if plan.tasks}
    assert used == {"g1", "g2"}
    allocator.remove_group("g2")
    after = allocator.solve(budget=2.0)
    assert [plan.group_id for plan in after.groups] == ["g1"]
    assert sorted(after.trace) == ["a1", "b1"]


def test_remove_task_and_unknown_ids() -> None:
    """A removed task disappears from the plans; unknown ids raise KeyError."""
    allocator = Allocator(_base())
    allocator.solve(budget=1.0)
    allocator.remove_task("a1")
    result = allocator.solve(budget=1.0)
    assert result.status == "infeasible"  # F a cannot be met any more: explained
    assert result.explanations[0].kind == "missing_propositions"
    try:
        allocator.remove_group("nope")
    except KeyError as error:
        assert "nope" in str(error)
    else:
        raise AssertionError("expected KeyError")


def test_incremental_matches_a_fresh_search_on_random_instances() -> None:
    """Adding the last task to a solved instance ends at the same optimum as starting over."""
    checked = 0
    for seed in range(25):
        full = random_small_instance(random.Random(1000 + seed), max_tasks=6)
        start = Instance(full.missions, full.tasks[:-1], full.groups, full.options)
        allocator = Allocator(start)
        allocator.solve(budget=5.0)
        allocator.add_task(full.tasks[-1])
        incremental = allocator.solve(budget=5.0)
        fresh = Allocator(full).solve(budget=5.0)
        assert incremental.status == fresh.status, seed
        if fresh.feasible:
            assert incremental.objective is not None and fresh.objective is not None, seed
            assert abs(incremental.objective - fresh.objective) < 1e-6, seed
            checked += 1
    assert checked >= 10


def test_paper_case_new_task_keeps_the_plan_anytime() -> None:
    """On the 41-task case a new task gets a full plan without a new search from scratch."""
    base = paper_instance(0)
    allocator = Allocator(Instance(base.missions, base.tasks[:-1], base.groups, base.options))
    allocator.solve(max_expansions=20)
    allocator.add_task(base.tasks[-1])
    result = allocator.solve(max_expansions=0)
    assert result.feasible and plan_problems(base, result) == []


def test_changes_accept_json_dicts_and_reject_unknown_ids() -> None:
    """The cloud may pass JSON dicts; unknown or duplicate ids are errors, not silent."""
    allocator = Allocator(_base())
    allocator.solve(budget=1.0)
    allocator.add_task({"id": "c1", "proposition": "c", "site": [1, 1], "duration": 1})
    allocator.add_group({"id": "g3", "skills": [], "position": [5, 5], "speed": 1})
    allocator.add_mission({"id": "m2", "formula": "F c"})
    result = allocator.solve(budget=1.0)
    assert result.feasible and "c1" in result.trace
    for bad in (lambda: allocator.remove_mission("nope"), lambda: allocator.remove_task("nope")):
        try:
            bad()
        except KeyError:
            pass
        else:
            raise AssertionError("expected KeyError")
    try:
        allocator.add_task({"id": "c1", "proposition": "c", "site": [1, 1], "duration": 1})
    except ValueError as error:
        assert "c1" in str(error)
    else:
        raise AssertionError("expected ValueError")
