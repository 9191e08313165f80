"""Semantics the paper leaves open: letters, several instances of a type, unrelated tasks."""

from __future__ import annotations

from ltlswarm.planners.allocation.instance import Instance
from ltlswarm.planners.allocation.result import AllocationResult
from ltlswarm.planners.allocation.search import Allocator
from ltlswarm.planners.allocation.verify import plan_problems

from helpers.alloc_helpers import group, instance, task


def _solve(inst: Instance) -> AllocationResult:
    result = Allocator(inst).solve(budget=5.0)
    assert result.status == "optimal", result.explanations
    assert plan_problems(inst, result) == []
    return result


def test_every_instance_of_a_type_is_its_own_letter() -> None:
    """G(a -> F b) with two a's and one b: the b must complete after BOTH a's."""
    inst = instance([("m", "G(a -> F b)")],
                    [task("a1", "a", duration=1), task("a2", "a", duration=10),
                     task("b1", "b", duration=1)],
                    [group("g1"), group("g2"), group("g3")])
    result = _solve(inst)
    assert result.trace[-1] == "b1"
    ends = {t.task_id: t.end for plan in result.groups for t in plan.tasks}
    assert ends["b1"] >= max(ends["a1"], ends["a2"])


def test_all_instances_are_allocated_even_if_one_would_satisfy() -> None:
    """F a is satisfied by one a, yet all three a instances are allocated (eq. S4)."""
    inst = instance([("m", "F a")], [task(f"a{i}", "a", duration=2) for i in range(3)],
                    [group("g1"), group("g2")])
    result = _solve(inst)
    assert sorted(result.trace) == ["a0", "a1", "a2"]
    assert result.makespan == 4.0  # two groups, three unit-free tasks of 2 s


def test_task_of_no_mission_is_allocated_and_reads_as_empty_letter() -> None:
    """A task whose proposition no mission mentions is allocated; for `a U b` it must wait."""
    inst = instance([("m", "a U b")],
                    [task("x1", "x", duration=1), task("b1", "b", duration=5)],
                    [group("g1"), group("g2")])
    result = _solve(inst)
    # x1 is the empty letter for `a U b`, which breaks it unless b already happened.
    assert result.trace == ("b1", "x1")
    assert result.makespan == 5.0  # x1 runs in parallel and completes (ties) after b1


def test_precedence_orders_completions() -> None:
    """!b U a: the first a completes before any b, across groups."""
    inst = instance([("m", "!b U a")],
                    [task("b1", "b", duration=1), task("a1", "a", duration=10)],
                    [group("g1"), group("g2")])
    result = _solve(inst)
    assert result.trace == ("a1", "b1")
    assert result.makespan == 10.0


def test_skills_restrict_groups() -> None:
    """Each task goes to a group that has all of its required skills."""
    inst = instance([("m", "F a & F b")],
                    [task("a1", "a", skills=["fly"]), task("b1", "b", skills=["dig"])],
                    [group("air", ["fly"]), group("ground", ["dig"])])
    result = _solve(inst)
    assert [t.task_id for t in result.plan_of("air").tasks] == ["a1"]
    assert [t.task_id for t in result.plan_of("ground").tasks] == ["b1"]


def test_paper_selection_rule_also_reaches_the_optimum() -> None:
    """selection='paper' (chi of eq. S10 as printed) finds the same optimum on a small case."""
    tasks = [task("a1", "a", (5, 0), 3), task("b1", "b", (0, 5), 2), task("c1", "c", (5, 5), 4)]
    groups = [group("g1", position=(0, 0)), group("g2", position=(5, 5))]
    missions = [("m1", "F(a & F b)"), ("m2", "G(b -> F c)")]
    bound = Allocator(instance(missions, tasks, groups)).solve(budget=5.0)
    paper = Allocator(instance(missions, tasks, groups, selection="paper")).solve(budget=5.0)
    assert paper.status == bound.status == "optimal"
    assert paper.objective == bound.objective
