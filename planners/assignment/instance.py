"""Assignment instances and results: typed data, JSON in and out, validation.

An instance is what one edge knows at decision time `time` (seconds):

    {"time": 0.0,
     "robots": [{"id": "r1", "skills": ["look"], "position": [x, y], "speed": 2.0,
                 "available": 12.5}],                                  # available: optional
     "subtasks": [{"id": "s1", "skill": "look", "robots": 2, "duration": 10.0,
                   "success": 0.95, "location": [x, y], "after": ["s0"],
                   "task": "task1", "scheme": "s1",                    # optional pair
                   "priority": 1.0, "release": 3.0}],                  # optional
     "uncertainty_budget": 0.3}

Optional fields beyond the issue's list (all default to "no constraint"): a robot's
`available` is when it is free at `position` (it is finishing other work); a subtask's
`release` is its earliest start (a predecessor outside the instance is still running);
`priority` weights what gets dispatched (a task's weight is the largest priority among its
subtasks). Structural errors (wrong types, duplicate ids, negative durations) raise
`InstanceError` naming the offending path; semantic trouble (no capable robot, cycles,
budget) is reported per subtask in the result's `unassigned` instead.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

TICKS_PER_SECOND = 10
"""Time grid of the solvers: deciseconds. Durations and travel times are rounded UP to the
grid, so every schedule on the grid stays feasible in continuous time."""

BUDGET_SCALE = 10_000
"""Failure probabilities and the budget are scaled to integers with this factor (costs
rounded up, the budget rounded down: the integer budget never admits more risk)."""

MAX_SECONDS = 1e8
"""Largest duration or time accepted (about 3 years): keeps every tick count far from the
64-bit limits of the solvers."""
MAX_COORDINATE = 1e7
MIN_SPEED = 1e-3
MAX_PRIORITY = 1e6
"""Largest subtask priority: dispatch weights (priority x 1000, summed over units) stay far
from the 64-bit limits of the solvers (1e300 was a CP-SAT TypeError)."""
MAX_BUDGET_UNITS = 2**40
"""The scaled budget is capped here: a budget of 1.1e8 already admits every subtask of
any instance, and a larger one (1e300) would overflow the solvers' integer bounds."""


class InstanceError(ValueError):
    """A malformed instance; the message names the offending field path."""


@dataclass(frozen=True)
class Robot:
    """One robot of the group."""

    id: str
    skills: frozenset[str]
    position: tuple[float, float]
    speed: float
    available: float  # time (s) from which the robot is free at `position`


@dataclass(frozen=True)
class Subtask:
    """One subtask to schedule."""

    id: str
    skill: str
    robots: int  # how many robots with `skill` execute it together (table S3)
    duration: float
    success: float  # estimated success probability p̂
    location: tuple[float, float]
    after: tuple[str, ...]  # ids that must finish before this starts
    task: str | None = None
    scheme: str | None = None
    priority: float = 1.0
    release: float = 0.0


@dataclass(frozen=True)
class Instance:
    """A validated assignment instance."""

    time: float
    robots: tuple[Robot, ...]
    subtasks: tuple[Subtask, ...]
    uncertainty_budget: float

    def robot(self, robot_id: str) -> Robot:
        return next(r for r in self.robots if r.id == robot_id)

    def subtask(self, subtask_id: str) -> Subtask:
        return next(s for s in self.subtasks if s.id == subtask_id)

    def to_json(self) -> dict[str, Any]:
        return instance_to_json(self)


@dataclass(frozen=True)
class ScheduledSubtask:
    """One dispatched subtask: its robots start together at `start`."""

    subtask: str
    robots: tuple[str, ...]
    start: float
    end: float


@dataclass(frozen=True)
class Unassigned:
    """A subtask left out, and why."""

    subtask: str
    reason: str


@dataclass(frozen=True)
class Result:
    """What a solver returns. `status`: optimal / feasible / infeasible (see docs)."""

    status: str
    makespan: float
    schedule: tuple[ScheduledSubtask, ...]
    unassigned: tuple[Unassigned, ...]
    solve_seconds: float = 0.0
    proven: bool = False  # the makespan of this dispatch set is proven minimal
    solver: str = ""
    extra: Mapping[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {
            "status": self.status,
            "makespan": self.makespan,
            "schedule": [
                {"subtask": s.subtask, "robots": list(s.robots), "start": s.start, "end": s.end}
                for s in self.schedule
            ],
            "unassigned": [{"subtask": u.subtask, "reason": u.reason} for u in self.unassigned],
            "solve_seconds": self.solve_seconds,
            "proven": self.proven,
            "solver": self.solver,
        }


def to_ticks(seconds: float) -> int:
    """Seconds to grid ticks, rounded up (tolerating float noise such as 0.30000000000000004)."""
    return max(0, math.ceil(seconds * TICKS_PER_SECOND - 1e-6))


def from_ticks(ticks: int) -> float:
    return ticks / TICKS_PER_SECOND


def distance(a: Sequence[float], b: Sequence[float]) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


def travel_seconds(robot: Robot, origin: Sequence[float], target: Sequence[float]) -> float:
    """Travel time = euclidean distance / robot speed."""
    return distance(origin, target) / robot.speed


def risk_units(success: float) -> int:
    """Failure probability (1 - p̂) as an integer, rounded up."""
    return max(0, math.ceil((1.0 - success) * BUDGET_SCALE - 1e-6))


def budget_units(budget: float) -> int:
    """The budget as an integer, rounded down, capped at MAX_BUDGET_UNITS (same meaning)."""
    return min(MAX_BUDGET_UNITS, math.floor(budget * BUDGET_SCALE + 1e-6))


# --------------------------------------------------------------------------- parsing


def _number(value: Any, path: str, *, low: float | None = None, high: float | None = None,
            strict_low: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InstanceError(f"{path}: expected a finite number, got {value!r}")
    number = float(value)
    if low is not None and (number < low or (strict_low and number <= low)):
        relation = ">" if strict_low else ">="
        raise InstanceError(f"{path}: must be {relation} {low}, got {number}")
    if high is not None and number > high:
        raise InstanceError(f"{path}: must be <= {high}, got {number}")
    return number


def _text(value: Any, path: str) -> str:
    if not isinstance(value, str) or not value:
        raise InstanceError(f"{path}: expected a non-empty string, got {value!r}")
    return value


def _point(value: Any, path: str) -> tuple[float, float]:
    if not isinstance(value, list | tuple) or len(value) < 2:
        raise InstanceError(f"{path}: expected [x, y], got {value!r}")
    return (_number(value[0], f"{path}[0]", low=-MAX_COORDINATE, high=MAX_COORDINATE),
            _number(value[1], f"{path}[1]", low=-MAX_COORDINATE, high=MAX_COORDINATE))


def _mapping(value: Any, path: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise InstanceError(f"{path}: expected an object, got {type(value).__name__}")
    return value


def _list(value: Any, path: str) -> list[Any]:
    if not isinstance(value, list | tuple):
        raise InstanceError(f"{path}: expected a list, got {type(value).__name__}")
    return list(value)


def _robot(raw: Any, path: str, now: float) -> Robot:
    data = _mapping(raw, path)
    skills = _list(data.get("skills"), f"{path}.skills")
    return Robot(
        id=_text(data.get("id"), f"{path}.id"),
        skills=frozenset(_text(s, f"{path}.skills[{i}]") for i, s in enumerate(skills)),
        position=_point(data.get("position"), f"{path}.position"),
        speed=_number(data.get("speed"), f"{path}.speed", low=MIN_SPEED),
        available=max(now, _number(data.get("available", now), f"{path}.available",
                                   high=MAX_SECONDS)),
    )


def _subtask(raw: Any, path: str, now: float) -> Subtask:
    data = _mapping(raw, path)
    count = data.get("robots", 1)
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise InstanceError(f"{path}.robots: expected an integer >= 1, got {count!r}")
    task, scheme = data.get("task"), data.get("scheme")
    if scheme is not None and task is None:
        raise InstanceError(f"{path}.scheme: a scheme needs a task")
    after = _list(data.get("after", []), f"{path}.after")
    return Subtask(
        id=_text(data.get("id"), f"{path}.id"),
        skill=_text(data.get("skill"), f"{path}.skill"),
        robots=count,
        duration=_number(data.get("duration"), f"{path}.duration", low=0.0, high=MAX_SECONDS),
        success=_number(data.get("success", 1.0), f"{path}.success", low=0.0, high=1.0),
        location=_point(data.get("location"), f"{path}.location"),
        after=tuple(_text(a, f"{path}.after[{i}]") for i, a in enumerate(after)),
        task=None if task is None else _text(task, f"{path}.task"),
        scheme=None if scheme is None else _text(scheme, f"{path}.scheme"),
        priority=_number(data.get("priority", 1.0), f"{path}.priority", low=0.0,
                         high=MAX_PRIORITY),
        release=max(now, _number(data.get("release", now), f"{path}.release",
                                 high=MAX_SECONDS)),
    )


def _unique(ids: list[str], what: str) -> None:
    seen: set[str] = set()
    for identifier in ids:
        if identifier in seen:
            raise InstanceError(f"{what}: duplicate id {identifier!r}")
        seen.add(identifier)


def parse_instance(raw: Any) -> Instance:
    """Validate a JSON-like object and build an `Instance` (raises `InstanceError`)."""
    data = _mapping(raw, "instance")
    now = _number(data.get("time", 0.0), "time", high=MAX_SECONDS)
    robots = tuple(
        _robot(r, f"robots[{i}]", now) for i, r in enumerate(_list(data.get("robots"), "robots"))
    )
    subtasks = tuple(
        _subtask(s, f"subtasks[{i}]", now)
        for i, s in enumerate(_list(data.get("subtasks"), "subtasks"))
    )
    _unique([r.id for r in robots], "robots")
    _unique([s.id for s in subtasks], "subtasks")
    # No budget given: Σ(1 - p̂) over n subtasks never exceeds n, so n means "unbounded".
    budget = _number(data.get("uncertainty_budget", float(len(subtasks))),
                     "uncertainty_budget", low=0.0)
    return Instance(time=now, robots=robots, subtasks=subtasks, uncertainty_budget=budget)


def instance_to_json(instance: Instance) -> dict[str, Any]:
    """The inverse of `parse_instance` (optional fields always written)."""
    subtasks = []
    for s in instance.subtasks:
        entry: dict[str, Any] = {
            "id": s.id, "skill": s.skill, "robots": s.robots, "duration": s.duration,
            "success": s.success, "location": list(s.location), "after": list(s.after),
            "priority": s.priority, "release": s.release,
        }
        if s.task is not None:
            entry["task"] = s.task
        if s.scheme is not None:
            entry["scheme"] = s.scheme
        subtasks.append(entry)
    return {
        "time": instance.time,
        "robots": [
            {"id": r.id, "skills": sorted(r.skills), "position": list(r.position),
             "speed": r.speed, "available": r.available}
            for r in instance.robots
        ],
        "subtasks": subtasks,
        "uncertainty_budget": instance.uncertainty_budget,
    }
