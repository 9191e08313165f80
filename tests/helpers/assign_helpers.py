"""Shared helpers of the assignment tests: solve, check, and small hand-made instances."""

from __future__ import annotations

from typing import Any

from ltlswarm.planners.assignment.checker import check
from ltlswarm.planners.assignment.cpsat_model import solve
from ltlswarm.planners.assignment.instance import parse_instance
from ltlswarm.planners.assignment.rolling import RollingDispatcher

SEED = 7
WORKERS = 2


def solve_checked(raw: dict[str, Any], seconds: float = 10.0) -> dict[str, Any]:
    """Solve with CP-SAT (2 workers, fixed seed) and assert the checker finds nothing."""
    result = solve(parse_instance(raw), seconds=seconds, workers=WORKERS, seed=SEED).to_json()
    problems = check(raw, result)
    assert problems == [], problems
    return result


def robot(rid: str, skills: list[str], x: float = 0.0, y: float = 0.0,
          speed: float = 1.0, **extra: Any) -> dict[str, Any]:
    return {"id": rid, "skills": skills, "position": [x, y], "speed": speed, **extra}


def subtask(sid: str, skill: str, duration: float = 5.0, *, robots: int = 1,
            success: float = 1.0, at: tuple[float, float] = (0.0, 0.0),
            after: list[str] | None = None, **extra: Any) -> dict[str, Any]:
    return {"id": sid, "skill": skill, "robots": robots, "duration": duration,
            "success": success, "location": list(at), "after": after or [], **extra}


def instance(robots: list[dict[str, Any]], subtasks: list[dict[str, Any]],
             budget: float = 10.0, time: float = 0.0) -> dict[str, Any]:
    return {"time": time, "robots": robots, "subtasks": subtasks, "uncertainty_budget": budget}


def by_subtask(result: dict[str, Any]) -> dict[str, dict[str, Any]]:
    return {entry["subtask"]: entry for entry in result["schedule"]}


def reasons(result: dict[str, Any]) -> dict[str, str]:
    return {entry["subtask"]: entry["reason"] for entry in result["unassigned"]}


def dispatched_value(raw: dict[str, Any], dispatched: set[str]) -> int:
    """Dispatched value by the documented rule (task weight = max priority of its subtasks)."""
    value, tasks = 0, dict[str, int]()
    for s in raw["subtasks"]:
        w = max(1, round(s.get("priority", 1.0) * 1000))
        if s.get("scheme") is not None:
            tasks[s["task"]] = max(tasks.get(s["task"], 0), w)
        elif s["id"] in dispatched:
            value += w
    touched = {s["task"] for s in raw["subtasks"] if s.get("scheme") and s["id"] in dispatched}
    return value + sum(tasks[t] for t in touched)


def rolling_dispatcher(robots: list[dict[str, Any]], **options: Any) -> RollingDispatcher:
    """A dispatcher with the tests' defaults (2 s per solve, budget 100, seed 7)."""
    options.setdefault("seconds", 2.0)
    return RollingDispatcher(robots, uncertainty_budget=options.pop("budget", 100.0),
                             seed=7, **options)
