"""Edge cases: empty instances, zero durations, no missions, unsatisfied-at-start missions."""

from __future__ import annotations

from ltlswarm.planners.allocation.search import Allocator
from ltlswarm.planners.allocation.verify import plan_problems

from helpers.alloc_helpers import group, instance, task


def test_no_tasks_and_a_mission_already_satisfied() -> None:
    """No tasks and G !a: nothing to do, the empty plan is optimal with makespan 0."""
    result = Allocator(instance([("m", "G !a")], [], [group("g1")])).solve(budget=1.0)
    assert result.status == "optimal" and result.makespan == 0.0 and result.trace == ()


def test_no_tasks_but_a_mission_that_needs_one() -> None:
    """No tasks and F a: infeasible, the missing proposition is named."""
    result = Allocator(instance([("m", "F a")], [], [group("g1")])).solve(budget=1.0)
    assert result.status == "infeasible"
    assert result.explanations[0].kind == "missing_propositions"


def test_no_missions_is_pure_makespan_scheduling() -> None:
    """Without missions the search balances load: 4 tasks of 3 s on 2 groups take 6 s."""
    inst = instance([], [task(f"t{i}", "x", duration=3) for i in range(4)],
                    [group("g1"), group("g2")])
    result = Allocator(inst).solve(budget=2.0)
    assert result.status == "optimal" and result.makespan == 6.0
    assert plan_problems(inst, result) == []


def test_zero_durations_and_groups_available_later() -> None:
    """Zero-length tasks are fine; a busy group starts no earlier than available_at."""
    busy = group("late")
    busy = type(busy)(busy.id, busy.skills, busy.position, busy.speed, available_at=50.0)
    inst = instance([("m", "F a")], [task("a1", "a", duration=0.0)], [busy])
    result = Allocator(inst).solve(budget=1.0)
    assert result.makespan == 50.0 and result.groups[0].tasks[0].start == 50.0


def test_no_groups_at_all() -> None:
    """Tasks but no groups: every task is explained as having no capable group."""
    result = Allocator(instance([], [task("a1", "a"), task("b1", "b")], [])).solve(budget=1.0)
    assert result.status == "infeasible"
    assert {e.subject for e in result.explanations} == {"a1", "b1"}
