"""Robustness: hostile instance data, memory trimming, local improvement, the paper case."""

from __future__ import annotations

import json

from hypothesis import given, settings
from hypothesis import strategies as st

from ltlswarm.planners.allocation.greedy import greedy_allocation
from ltlswarm.planners.allocation.improve import improve_incumbent
from ltlswarm.planners.allocation.instance import InstanceError, instance_from_data
from ltlswarm.planners.allocation.scenarios import paper_instance
from ltlswarm.planners.allocation.search import Allocator
from ltlswarm.planners.allocation.verify import plan_problems

from helpers.alloc_helpers import group, instance, task

json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=5),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=8), inner,
                                                                 max_size=4),
    max_leaves=12,
)
FIELDS = ["missions", "tasks", "groups", "options", "id", "formula", "proposition", "type",
          "site", "duration", "skills", "position", "speed", "available_at", "H", "eta1"]


@settings(max_examples=300, deadline=None)
@given(st.dictionaries(st.sampled_from(FIELDS), json_values, max_size=5))
def test_garbage_instances_raise_only_instance_error(data: dict) -> None:
    """Random JSON-shaped garbage either parses or raises InstanceError, nothing else."""
    try:
        instance_from_data(data)
    except InstanceError as error:
        assert ":" in str(error)  # names a path


@settings(max_examples=100, deadline=None)
@given(st.lists(st.fixed_dictionaries({
    "id": st.text(min_size=1, max_size=3),
    "proposition": st.text(min_size=1, max_size=3),
    "site": st.lists(st.floats(allow_nan=True), min_size=0, max_size=3),
    "duration": st.floats(allow_nan=True) | st.integers(-5, 5),
}), max_size=3))
def test_garbage_tasks_raise_only_instance_error(tasks: list) -> None:
    """Malformed task lists give InstanceError naming a tasks[...] path."""
    try:
        instance_from_data({"tasks": tasks, "groups": [], "missions": []})
    except InstanceError as error:
        assert str(error).startswith("tasks[")


def test_trimmed_frontier_never_claims_optimality() -> None:
    """When memory trimming dropped open nodes, exhaustion is not reported as optimal."""
    allocator = Allocator(paper_instance(0))
    allocator.frontier.max_open = 200
    result = allocator.solve(max_expansions=40)
    assert allocator.frontier.trimmed
    assert result.status == "feasible"
    assert plan_problems(paper_instance(0), result) == []


def test_local_improvement_only_improves_and_stays_valid() -> None:
    """Starting from a poor incumbent (one group does everything), improvement helps."""
    inst = instance([("m", "F a & F b")],
                    [task(f"t{i}", "ab"[i % 2], (10.0 * i, 0), 5) for i in range(6)],
                    [group("g1"), group("g2"), group("g3")])
    allocator = Allocator(inst)
    node = allocator.root
    for t in range(6):
        step = allocator.child(node, t, 0)
        assert step is not None, t
        node = step
    allocator.offer_complete(node)
    before = allocator.incumbent_objective
    assert improve_incumbent(allocator, lambda: False) >= 1
    assert allocator.incumbent_objective < before
    assert plan_problems(inst, allocator.best()) == []


def test_paper_case_plans_pass_the_monitor_and_beat_greedy() -> None:
    """The 41-task case: a valid, monitor-checked plan no worse than the greedy baseline."""
    for seed in range(2):
        inst = paper_instance(seed)
        allocator = Allocator(inst)
        result = allocator.solve(max_expansions=60)
        assert result.feasible and plan_problems(inst, result) == []
        assert len(result.trace) == 41
        greedy = greedy_allocation(inst, allocator.sync).makespan
        assert result.makespan is not None and greedy is not None
        assert result.makespan <= greedy


def test_result_json_is_serialisable_for_every_status() -> None:
    """to_json() of feasible and infeasible results is plain JSON (no inf, no objects)."""
    feasible = Allocator(instance([("m", "F a")], [task("a1", "a")], [group("g")])).solve(1.0)
    infeasible = Allocator(instance([("m", "F z")], [task("a1", "a")], [group("g")])).solve(1.0)
    for result in (feasible, infeasible):
        text = json.dumps(result.to_json(), allow_nan=False)
        assert json.loads(text)["status"] == result.status


def test_deterministic_for_a_seed() -> None:
    """The same instance and seed with an expansion budget give the same plan."""
    inst = paper_instance(3)
    first = Allocator(inst).solve(max_expansions=30)
    second = Allocator(inst).solve(max_expansions=30)
    assert first.trace == second.trace and first.makespan == second.makespan


def test_completion_oracle_handles_thousands_of_tasks() -> None:
    """The completion oracle is iterative: 3000 remaining letters hit no recursion limit."""
    from ltlswarm.planners.allocation.feasibility import CompletionOracle
    from ltlswarm.planners.allocation.missions import MissionBank, ltl_mission

    bank = MissionBank([("m", ltl_mission("G(a -> F b) & F a"))])
    oracle = CompletionOracle(bank, ["a", "b"])
    assert oracle.can_finish(bank.initial(), (2000, 1000))
    assert not oracle.can_finish(bank.initial(), (2000, 0))
    witness = oracle.witness(bank.initial(), (3, 1))
    assert witness is not None and witness[-1] == "b"
