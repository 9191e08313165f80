"""Oracle: CP-SAT and the literal MILP match exhaustive search on random small instances."""

from __future__ import annotations

import math
import random

import pytest

from ltlswarm.planners.assignment.checker import check
from ltlswarm.planners.assignment.cpsat_model import SolverOptions, solve
from ltlswarm.planners.assignment.exhaustive import solve_exhaustive
from ltlswarm.planners.assignment.generate import small_instance
from ltlswarm.planners.assignment.instance import TICKS_PER_SECOND, parse_instance
from ltlswarm.planners.assignment.milp_literal import solve_literal

from helpers.assign_helpers import dispatched_value, solve_checked


def _weighted_ends(raw: dict, result: dict) -> int:
    """The third objective level of a result, recomputed from the instance's priorities."""
    by_id = {s["id"]: s for s in raw["subtasks"]}
    total = 0
    for entry in result["schedule"]:
        job = by_id[entry["subtask"]]
        start = round((entry["start"] - raw["time"]) * TICKS_PER_SECOND)
        end = start + math.ceil(float(job["duration"]) * TICKS_PER_SECOND - 1e-6)
        total += min(100, max(1, round(float(job.get("priority", 1.0))))) * end
    return total


def _compare(raw: dict) -> None:
    result = solve_checked(raw)
    oracle = solve_exhaustive(raw)
    ours = round((result["makespan"] - raw["time"]) * TICKS_PER_SECOND)
    assert result["status"] in ("optimal", "infeasible") and result["proven"]
    assert ours == oracle.makespan_ticks, (ours, oracle)
    assert _weighted_ends(raw, result) == oracle.weighted_ends, (result["schedule"], oracle)
    dispatched = {e["subtask"] for e in result["schedule"]}
    weight = dispatched_value(raw, dispatched)
    assert weight == oracle.value, (dispatched, oracle)
    literal = solve_literal(parse_instance(raw), seconds=20).to_json()
    assert check(raw, literal) == []
    assert round((literal["makespan"] - raw["time"]) * TICKS_PER_SECOND) == oracle.makespan_ticks


@pytest.mark.parametrize("seed", range(100))
def test_matches_exhaustive_search_with_random_budgets(seed: int) -> None:
    """Random budgets, schemes, releases and priorities: same value, makespan and
    weighted ends."""
    _compare(small_instance(random.Random(seed), subtasks=6, robots=3))


@pytest.mark.parametrize("seed", range(1000, 1060))
def test_matches_exhaustive_search_when_everything_fits(seed: int) -> None:
    """Loose budget, so scheduling (travel, sync, order) decides: same makespan."""
    _compare(small_instance(random.Random(seed), subtasks=6, robots=3, budget=5.0))


@pytest.mark.parametrize("seed", range(2000, 2060))
def test_weighted_ends_first_matches_exhaustive_search(seed: int) -> None:
    """The online dispatcher's order of levels (value, weighted ends, makespan): CP-SAT
    proves the same optimum as brute force, and it differs from makespan-first somewhere."""
    raw = small_instance(random.Random(seed), subtasks=6, robots=3, budget=5.0)
    options = SolverOptions(weighted_ends_first=True)
    result = solve(parse_instance(raw), seconds=20.0, options=options).to_json()
    assert check(raw, result) == []
    oracle = solve_exhaustive(raw, weighted_ends_first=True)
    assert result["proven"]
    assert _weighted_ends(raw, result) == oracle.weighted_ends, (result["schedule"], oracle)
    ours = round((result["makespan"] - raw["time"]) * TICKS_PER_SECOND)
    assert ours == oracle.makespan_ticks


def test_the_two_orders_of_levels_disagree_on_some_small_instance() -> None:
    """Not a vacuous option: on some of the oracle instances swapping the levels gives a
    longer makespan and a smaller weighted sum of ends."""
    differ = 0
    for seed in range(2000, 2060):
        raw = small_instance(random.Random(seed), subtasks=6, robots=3, budget=5.0)
        a = solve_exhaustive(raw)
        b = solve_exhaustive(raw, weighted_ends_first=True)
        assert b.weighted_ends <= a.weighted_ends and a.makespan_ticks <= b.makespan_ticks
        differ += (a.makespan_ticks, a.weighted_ends) != (b.makespan_ticks, b.weighted_ends)
    assert differ > 0
