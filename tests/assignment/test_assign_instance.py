"""Instance parsing: malformed input gets an error naming the field; JSON round-trips."""

from __future__ import annotations

import copy
from typing import Any

import pytest

from ltlswarm.planners.assignment.checker import check
from ltlswarm.planners.assignment.instance import InstanceError, parse_instance
from ltlswarm.planners.assignment.milp_literal import solve_literal

from helpers.assign_helpers import instance, robot, solve_checked, subtask

GOOD = instance([robot("a", ["x"], available=3.0)],
                [subtask("s", "x", task="t", scheme="A", priority=2.0, release=1.0)], time=1.0)


def _broken(path: list[Any], value: Any) -> dict[str, Any]:
    raw = copy.deepcopy(GOOD)
    target = raw
    for key in path[:-1]:
        target = target[key]
    if value is KeyError:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return raw


CASES = [
    (["robots"], "nope", "robots: expected a list"),
    (["robots", 0, "speed"], 0, "robots[0].speed: must be >= 0.001"),
    (["robots", 0, "position"], [1e12, 0], "robots[0].position[0]: must be <= 10000000.0"),
    (["subtasks", 0, "duration"], 1e15, "subtasks[0].duration: must be <= 100000000.0"),
    (["subtasks", 0, "release"], 1e300, "subtasks[0].release"),
    (["subtasks", 0, "priority"], 1e300, "subtasks[0].priority: must be <= 1000000.0"),
    (["robots", 0, "position"], [1], "robots[0].position"),
    (["robots", 0, "id"], "", "robots[0].id"),
    (["subtasks", 0, "duration"], -1, "subtasks[0].duration: must be >= 0"),
    (["subtasks", 0, "duration"], float("nan"), "subtasks[0].duration"),
    (["subtasks", 0, "success"], 1.5, "subtasks[0].success: must be <= 1"),
    (["subtasks", 0, "robots"], 0, "subtasks[0].robots"),
    (["subtasks", 0, "robots"], True, "subtasks[0].robots"),
    (["subtasks", 0, "skill"], KeyError, "subtasks[0].skill"),
    (["subtasks", 0, "after"], "s0", "subtasks[0].after: expected a list"),
    (["subtasks", 0, "task"], KeyError, "subtasks[0].scheme: a scheme needs a task"),
    (["uncertainty_budget"], -0.1, "uncertainty_budget"),
    (["time"], "now", "time"),
]


@pytest.mark.parametrize(("path", "value", "message"), CASES, ids=[c[2] for c in CASES])
def test_malformed_instance_names_the_field(path: list[Any], value: Any, message: str) -> None:
    """Every malformed field raises InstanceError with its path in the message."""
    with pytest.raises(InstanceError, match=message.replace("[", r"\[").replace("]", r"\]")):
        parse_instance(_broken(path, value))


def test_duplicate_ids_and_non_object_are_rejected() -> None:
    """Duplicate robot or subtask ids and a non-object instance are errors."""
    raw = copy.deepcopy(GOOD)
    raw["subtasks"].append(copy.deepcopy(raw["subtasks"][0]))
    with pytest.raises(InstanceError, match="duplicate id 's'"):
        parse_instance(raw)
    with pytest.raises(InstanceError, match="expected an object"):
        parse_instance([1, 2])


def test_round_trip_keeps_every_field() -> None:
    """parse(to_json(parse(x))) == parse(x), optional fields included."""
    parsed = parse_instance(GOOD)
    assert parse_instance(parsed.to_json()) == parsed
    assert parsed.robots[0].available == 3.0
    assert parsed.subtasks[0].release == 1.0 and parsed.subtasks[0].priority == 2.0


def test_times_before_now_are_clamped_to_now() -> None:
    """A release or availability in the past means 'now'."""
    raw = instance([robot("a", ["x"], available=0.0)], [subtask("s", "x", release=2.0)], time=5.0)
    parsed = parse_instance(raw)
    assert parsed.robots[0].available == 5.0 and parsed.subtasks[0].release == 5.0


def test_an_enormous_budget_means_everything_fits() -> None:
    """uncertainty_budget 1e300 (was a CP-SAT TypeError) dispatches all, like budget 1e3."""
    raw = instance([robot("a", ["x"])], [subtask(f"s{i}", "x", 2.0, success=0.5)
                                         for i in range(3)], budget=1e300)
    huge = solve_checked(raw)
    assert huge["status"] == "optimal" and len(huge["schedule"]) == 3
    assert huge["makespan"] == solve_checked({**raw, "uncertainty_budget": 1e3})["makespan"]
    literal = solve_literal(parse_instance(raw), seconds=10).to_json()
    assert check(raw, literal) == [] and len(literal["schedule"]) == 3
