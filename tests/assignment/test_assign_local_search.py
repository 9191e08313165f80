"""The local-search start plan: valid, never worse than the list schedules, never below the
optimum, same dispatched value; and both solver setups of the benchmark stay exact."""

from __future__ import annotations

import random

import pytest

from ltlswarm.planners.assignment.checker import check
from ltlswarm.planners.assignment.cpsat_model import BASELINE, SolverOptions, solve
from ltlswarm.planners.assignment.discrete import Discretised, build_result, discretise, plan_cost
from ltlswarm.planners.assignment.dispatch_level import best_dispatch
from ltlswarm.planners.assignment.exhaustive import solve_exhaustive
from ltlswarm.planners.assignment.generate import realistic_instance, small_instance
from ltlswarm.planners.assignment.greedy import (
    alternatives,
    earliest_first_schedule,
    greedy_schedule,
)
from ltlswarm.planners.assignment.instance import TICKS_PER_SECOND, parse_instance
from ltlswarm.planners.assignment.local_search import SearchLimits, improved_schedule

LIMITS = SearchLimits(evaluations=1500, seconds=5.0)


def _value(data: Discretised, dispatched: set[int]) -> float:
    """Summed weight of the units with one option dispatched in full."""
    return sum(unit.weight for unit in data.screened.units
               if any(all(data.index(m) in dispatched for m in members)
                      for _, members in unit.options))


def _raw(seed: int) -> dict:
    rng = random.Random(seed)
    if seed % 2:
        return small_instance(rng, subtasks=6, robots=3)
    return realistic_instance(rng, tasks=3, robots=6, steps=4, schemes=1 + seed % 4 // 2)


@pytest.mark.parametrize("seed", range(24))
def test_search_plans_are_valid_and_no_worse_than_list_schedules(seed: int) -> None:
    """Checker-valid, same dispatched value, makespan <= both list schedules."""
    raw = _raw(seed)
    data = discretise(parse_instance(raw))
    dispatched = set(best_dispatch(data, seconds=5.0, workers=2, seed=0).dispatched)
    assignment, start = improved_schedule(data, dispatched, seed=seed, limits=LIMITS)
    result = build_result(data, assignment, start, status="feasible", proven=False,
                          seconds=0.0, solver="local-search")
    assert check(raw, result.to_json()) == []
    assert _value(data, set(assignment)) == _value(data, dispatched)
    span = plan_cost(data, assignment, start)[0]
    for heuristic in (greedy_schedule, earliest_first_schedule):
        assert span <= plan_cost(data, *heuristic(data, dispatched))[0]


@pytest.mark.parametrize("seed", range(2000, 2030))
def test_search_never_beats_the_exhaustive_optimum(seed: int) -> None:
    """Loose budget: the heuristic's makespan is at least the oracle's optimum."""
    raw = small_instance(random.Random(seed), subtasks=6, robots=3, budget=5.0)
    data = discretise(parse_instance(raw))
    dispatched = set(best_dispatch(data, seconds=5.0, workers=2, seed=0).dispatched)
    assignment, start = improved_schedule(data, dispatched, seed=0, limits=LIMITS)
    oracle = solve_exhaustive(raw)
    if dispatched:
        assert plan_cost(data, assignment, start)[0] >= oracle.makespan_ticks


def test_search_is_deterministic_for_a_seed() -> None:
    """Same seed and evaluation budget: the same plan (no wall-clock cap reached)."""
    data = discretise(parse_instance(_raw(0)))
    dispatched = set(best_dispatch(data, seconds=5.0, workers=2, seed=0).dispatched)
    first = improved_schedule(data, dispatched, seed=3, limits=LIMITS)
    assert improved_schedule(data, dispatched, seed=3, limits=LIMITS) == first


def test_alternatives_swap_one_scheme_within_the_budget() -> None:
    """Each alternative differs in exactly one task's scheme and keeps the budget."""
    raw = realistic_instance(random.Random(5), tasks=3, robots=6, steps=3, schemes=2)
    data = discretise(parse_instance(raw))
    dispatched = set(best_dispatch(data, seconds=5.0, workers=2, seed=0).dispatched)
    found = alternatives(data, dispatched)
    assert found[0] == dispatched and len(found) == 1 + 3
    for other in found[1:]:
        assert sum(data.risk[i] for i in other) <= data.budget
        assert len(other ^ dispatched) == 6  # 3 steps leave, 3 steps of the other scheme come


def test_empty_dispatch_set_gives_an_empty_plan() -> None:
    """Nothing to dispatch: nothing planned, no error."""
    data = discretise(parse_instance(_raw(1)))
    assert improved_schedule(data, set(), limits=LIMITS) == ({}, {})


@pytest.mark.parametrize("seed", range(3000, 3012))
@pytest.mark.parametrize("options", [BASELINE, SolverOptions()], ids=["baseline", "ours"])
def test_both_setups_match_exhaustive_search(seed: int, options: SolverOptions) -> None:
    """The benchmark's baseline and the default setup prove the same, optimal makespan."""
    raw = small_instance(random.Random(seed), subtasks=6, robots=3)
    result = solve(parse_instance(raw), seconds=10.0, seed=7, options=options)
    assert check(raw, result.to_json()) == [] and result.proven
    oracle = solve_exhaustive(raw)
    assert round((result.makespan - raw["time"]) * TICKS_PER_SECOND) == oracle.makespan_ticks


def test_a_bound_too_short_for_cp_sat_returns_the_search_plan() -> None:
    """A bound below the model's build cost: the checked start plan, not proven."""
    raw = realistic_instance(random.Random(11), tasks=4, robots=8, steps=4, schemes=2)
    result = solve(parse_instance(raw), seconds=0.02, seed=0)
    assert result.solver == "local-search" and not result.proven
    assert result.status == "feasible" and result.schedule
    assert check(raw, result.to_json()) == []
