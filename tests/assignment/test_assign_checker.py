"""The independent checker catches every kind of broken solution (mutation tests)."""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any

import pytest

from ltlswarm.planners.assignment.checker import check

from helpers.assign_helpers import instance, robot, solve_checked, subtask

RAW = instance(
    [robot("a", ["x", "y"], 0, 0), robot("b", ["x"], 5, 0), robot("c", ["y"], 0, 5)],
    [
        subtask("s1", "x", 3.0, robots=2, at=(2, 2), success=0.9),
        subtask("s2", "y", 2.0, at=(4, 4), after=["s1"], task="t", scheme="A"),
        subtask("s3", "y", 9.0, at=(4, 4), task="t", scheme="B"),
        subtask("s4", "x", 1.0, at=(0, 0)),
    ],
    budget=0.15,
)


def _entry(result: dict[str, Any], name: str) -> dict[str, Any]:
    return next(e for e in result["schedule"] if e["subtask"] == name)


def _shift(result: dict[str, Any], name: str, delta: float) -> None:
    entry = _entry(result, name)
    entry["start"] += delta
    entry["end"] += delta


MUTATIONS: dict[str, tuple[Callable[[dict[str, Any]], None], str]] = {
    "early start": (lambda r: _shift(r, "s1", -1.5), "cannot reach"),
    "before now": (lambda r: _shift(r, "s4", -10.0), "before the decision time"),
    "wrong duration": (lambda r: _entry(r, "s4").update(end=_entry(r, "s4")["end"] + 1),
                       "duration"),
    "missing robot": (lambda r: _entry(r, "s1")["robots"].pop(), "needs 2 robots"),
    "robot lacks skill": (lambda r: _entry(r, "s2").update(robots=["b"]), "lacks skill"),
    "unknown robot": (lambda r: _entry(r, "s4").update(robots=["zz"]), "unknown robot"),
    "precedence": (lambda r: _shift(r, "s2", -_entry(r, "s2")["start"]), "predecessor s1"),
    "makespan": (lambda r: r.update(makespan=r["makespan"] + 1), "reported makespan"),
    "lost subtask": (lambda r: r["unassigned"].pop(), "appears 0 times"),
    "duplicate": (lambda r: r["schedule"].append(copy.deepcopy(r["schedule"][0])), "twice"),
    "status": (lambda r: r.update(status="great"), "unknown status"),
}


@pytest.fixture(scope="module")
def valid() -> dict[str, Any]:
    return solve_checked(RAW)


def test_the_solution_under_mutation_is_valid(valid: dict[str, Any]) -> None:
    """The base solution dispatches s1, s2, s4 and passes the checker."""
    assert {e["subtask"] for e in valid["schedule"]} == {"s1", "s2", "s4"}
    assert check(RAW, valid) == []


@pytest.mark.parametrize("name", sorted(MUTATIONS))
def test_checker_flags_mutation(valid: dict[str, Any], name: str) -> None:
    """Each mutation of a valid solution is reported with a matching message."""
    mutate, expected = MUTATIONS[name]
    broken = copy.deepcopy(valid)
    mutate(broken)
    problems = check(RAW, broken)
    assert any(expected in p for p in problems), problems


def test_checker_flags_budget_and_two_schemes() -> None:
    """Over-budget dispatch and two schemes of one task are both caught."""
    result = {
        "status": "feasible", "makespan": 25.0, "unassigned": [],
        "schedule": [
            {"subtask": "s1", "robots": ["a", "b"], "start": 3.0, "end": 6.0},
            {"subtask": "s2", "robots": ["c"], "start": 6.0, "end": 8.0},
            {"subtask": "s3", "robots": ["c"], "start": 8.0, "end": 17.0},
            {"subtask": "s4", "robots": ["b"], "start": 24.0, "end": 25.0},
        ],
    }
    raw = copy.deepcopy(RAW)
    raw["subtasks"][3]["success"] = 0.9
    problems = check(raw, result)
    assert any("exceeds the budget" in p for p in problems), problems
    assert any("several schemes" in p for p in problems), problems


def test_checker_flags_a_partial_scheme_and_a_zero_length_cycle() -> None:
    """A scheme dispatched without all its subtasks, and a cycle of zero-length subtasks."""
    raw = instance([robot("a", ["x"])],
                   [subtask("p", "x", 0.0, after=["q"]), subtask("q", "x", 0.0, after=["p"]),
                    subtask("m1", "x", 1.0, task="t", scheme="A"),
                    subtask("m2", "x", 1.0, task="t", scheme="A")])
    result = {"status": "feasible", "makespan": 1.0, "unassigned": [
        {"subtask": "m2", "reason": "left out"}], "schedule": [
        {"subtask": "p", "robots": ["a"], "start": 0.0, "end": 0.0},
        {"subtask": "q", "robots": ["a"], "start": 0.0, "end": 0.0},
        {"subtask": "m1", "robots": ["a"], "start": 0.0, "end": 1.0}]}
    problems = check(raw, result)
    assert any("cycle" in p for p in problems), problems
    assert any("without ['m2']" in p for p in problems), problems
