"""The independent plan check can fail: each corruption of a valid plan is reported."""

from __future__ import annotations

from dataclasses import replace

import pytest

from ltlswarm.planners.allocation.instance import Instance
from ltlswarm.planners.allocation.missions import SyncConstraints
from ltlswarm.planners.allocation.result import AllocationResult
from ltlswarm.planners.allocation.search import Allocator
from ltlswarm.planners.allocation.verify import plan_problems

from helpers.alloc_helpers import group, instance, task


@pytest.fixture(scope="module")
def solved() -> tuple[Instance, AllocationResult]:
    inst = instance([("order", "!b U a"), ("all", "F a & F b")],
                    [task("a1", "a", site=(10, 0), duration=5, skills=["x"]),
                     task("b1", "b", site=(0, 10), duration=3)],
                    [group("g1", ["x"]), group("g2", [], speed=2.0)])
    result = Allocator(inst).solve(budget=2.0)
    assert result.status == "optimal" and result.trace == ("a1", "b1")
    assert plan_problems(inst, result) == []
    return inst, result


def _shift(result: AllocationResult, task_id: str, by: float) -> AllocationResult:
    plans = tuple(replace(p, tasks=tuple(replace(t, start=t.start + by, end=t.end + by)
                                         if t.task_id == task_id else t for t in p.tasks))
                  for p in result.groups)
    return replace(result, groups=plans)


def test_wrong_makespan_either_way_is_reported(solved: tuple[Instance, AllocationResult]
                                               ) -> None:
    """A reported makespan above or below the latest end is a problem."""
    inst, result = solved
    for wrong in (result.makespan + 5.0, result.makespan - 5.0):  # type: ignore[operator]
        assert any("makespan" in p for p in plan_problems(inst, replace(result, makespan=wrong)))


def test_start_before_travel_and_wrong_group_are_reported(
        solved: tuple[Instance, AllocationResult]) -> None:
    """Starting before the group can arrive, or on a group without the skills, is caught."""
    inst, result = solved
    assert any("starts at" in p for p in plan_problems(inst, _shift(result, "a1", -1.0)))
    g1, g2 = result.groups
    swapped = replace(result, groups=(replace(g1, group_id="g2"), replace(g2, group_id="g1")))
    assert any("lacks skills" in p for p in plan_problems(inst, swapped))


def test_reordered_trace_violates_the_mission(solved: tuple[Instance, AllocationResult]
                                              ) -> None:
    """b before a breaks `!b U a`: the monitor's verdict and the completion order say so."""
    inst, result = solved
    problems = plan_problems(inst, replace(result, trace=("b1", "a1")))
    assert any("mission 'order' is violated" in p for p in problems)


def test_sync_constraints_are_checked(solved: tuple[Instance, AllocationResult]) -> None:
    """b1 overlaps a1: fine without sync, a problem when a and b are exclusive."""
    inst, result = solved
    assert plan_problems(inst, result, SyncConstraints()) == []
    exclusive = SyncConstraints(exclusion=frozenset({("a", "b")}))
    assert any("exclusive" in p for p in plan_problems(inst, result, exclusive))
    preceded = SyncConstraints(precedence=frozenset({("a", "b")}))
    assert any("precedes" in p for p in plan_problems(inst, _shift(result, "b1", -3.0), preceded))
