"""The list-scheduling fallbacks are always valid plans (they answer when CP-SAT cannot)."""

from __future__ import annotations

import random

import pytest

from ltlswarm.planners.assignment.checker import check
from ltlswarm.planners.assignment.discrete import build_result, discretise
from ltlswarm.planners.assignment.dispatch_level import best_dispatch
from ltlswarm.planners.assignment.generate import realistic_instance, small_instance
from ltlswarm.planners.assignment.greedy import earliest_first_schedule, greedy_schedule
from ltlswarm.planners.assignment.instance import parse_instance


@pytest.mark.parametrize("seed", range(30))
@pytest.mark.parametrize("heuristic", [greedy_schedule, earliest_first_schedule])
def test_greedy_plans_pass_the_checker(seed: int, heuristic) -> None:
    """Both heuristics give checker-valid plans on small and realistic instances."""
    rng = random.Random(seed)
    raw = (small_instance(rng, subtasks=6, robots=3) if seed % 2
           else realistic_instance(rng, tasks=3, robots=6, steps=4, schemes=2))
    data = discretise(parse_instance(raw))
    choice = best_dispatch(data, seconds=5.0, workers=2, seed=0)
    assignment, start = heuristic(data, set(choice.dispatched))
    result = build_result(data, assignment, start, status="feasible", proven=False,
                          seconds=0.0, solver="greedy")
    assert check(raw, result.to_json()) == []


def test_greedy_rejects_a_set_missing_a_predecessor() -> None:
    """A dispatched set without a predecessor is a caller error, named as such."""
    raw = {"time": 0, "robots": [{"id": "a", "skills": ["x"], "position": [0, 0], "speed": 1}],
           "subtasks": [{"id": "p", "skill": "x", "duration": 1, "location": [0, 0]},
                        {"id": "q", "skill": "x", "duration": 1, "location": [0, 0],
                         "after": ["p"]}]}
    data = discretise(parse_instance(raw))
    with pytest.raises(ValueError, match="not closed"):
        greedy_schedule(data, {data.index("q")})
    with pytest.raises(ValueError, match="not closed"):
        earliest_first_schedule(data, {data.index("q")})
