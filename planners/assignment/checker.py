"""Independent solution checker: does a result obey its instance, in continuous time?

Written apart from the models on purpose: it reads the raw JSON of instance and result,
shares no code with the solvers (no screening, no tick grid) and recomputes everything from
the definitions — skills, robot counts (table S3), one start per subtask for all its robots
(eq. 9) with every robot able to arrive in time, precedence (S21), per-robot sequencing with
travel = euclidean distance / speed (S22, from the robot's position for its first subtask),
the uncertainty budget (S23), start >= time (S26), one scheme per task in full, complete
accounting (every subtask scheduled or unassigned once) and the reported makespan (S18).
`check` returns human-readable violations; an empty list means the result is valid.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Mapping
from typing import Any

TOLERANCE = 1e-6


def _gap(a: list[float], b: list[float]) -> float:
    return math.sqrt((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2)


def check(instance: Mapping[str, Any], result: Mapping[str, Any]) -> list[str]:
    """All the ways `result` violates `instance` (raw JSON objects)."""
    try:
        return _check(instance, result)
    except (KeyError, TypeError, ValueError, IndexError) as error:
        return [f"malformed result or instance: {type(error).__name__}: {error}"]


def _check(instance: Mapping[str, Any], result: Mapping[str, Any]) -> list[str]:
    problems: list[str] = []
    now = float(instance.get("time", 0.0))
    robots = {r["id"]: r for r in instance["robots"]}
    subtasks = {s["id"]: s for s in instance["subtasks"]}
    schedule = list(result.get("schedule", []))
    entries: dict[str, Mapping[str, Any]] = {}
    for entry in schedule:
        name = entry["subtask"]
        if name not in subtasks:
            problems.append(f"schedule names unknown subtask {name!r}")
        elif name in entries:
            problems.append(f"subtask {name} is scheduled twice")
        else:
            entries[name] = entry
    unassigned = [u["subtask"] for u in result.get("unassigned", [])]
    for name in subtasks:
        count = (name in entries) + unassigned.count(name)
        if count != 1:
            problems.append(f"subtask {name} appears {count} times in schedule + unassigned")
    for u in result.get("unassigned", []):
        if not str(u.get("reason", "")).strip():
            problems.append(f"unassigned subtask {u['subtask']} has no reason")
    for name, entry in entries.items():
        problems += _check_entry(subtasks[name], entry, robots, now)
    problems += _check_precedence(subtasks, entries)
    problems += _check_robots(subtasks, entries, robots, now)
    problems += _check_budget_and_schemes(instance, subtasks, entries)
    ends = [float(e["end"]) for e in entries.values()]
    expected = max(ends) if ends else now
    if not math.isclose(float(result.get("makespan", math.nan)), expected, abs_tol=TOLERANCE):
        problems.append(f"reported makespan {result.get('makespan')} != latest end {expected}")
    if result.get("status") not in ("optimal", "feasible", "infeasible"):
        problems.append(f"unknown status {result.get('status')!r}")
    return problems


def _check_entry(subtask: Mapping[str, Any], entry: Mapping[str, Any],
                 robots: Mapping[str, Any], now: float) -> list[str]:
    problems = []
    name = subtask["id"]
    crew = list(entry["robots"])
    if len(set(crew)) != len(crew):
        problems.append(f"{name}: a robot is listed twice")
    if len(set(crew)) != int(subtask.get("robots", 1)):
        problems.append(f"{name}: needs {subtask.get('robots', 1)} robots, got {len(set(crew))}")
    for robot_id in crew:
        if robot_id not in robots:
            problems.append(f"{name}: unknown robot {robot_id}")
        elif subtask["skill"] not in robots[robot_id]["skills"]:
            problems.append(f"{name}: robot {robot_id} lacks skill {subtask['skill']}")
    start, end = float(entry["start"]), float(entry["end"])
    if start < now - TOLERANCE:
        problems.append(f"{name}: starts at {start}, before the decision time {now}")
    release = float(subtask.get("release", now))
    if start < release - TOLERANCE:
        problems.append(f"{name}: starts at {start}, before its release {release}")
    if not math.isclose(end - start, float(subtask["duration"]), abs_tol=TOLERANCE):
        problems.append(f"{name}: end - start = {end - start} != duration {subtask['duration']}")
    return problems


def _check_precedence(subtasks: Mapping[str, Any], entries: Mapping[str, Any]) -> list[str]:
    problems = []
    for name, entry in entries.items():
        for before in subtasks[name].get("after", []):
            if before not in entries:
                problems.append(f"{name}: scheduled without its predecessor {before}")
            elif float(entry["start"]) < float(entries[before]["end"]) - TOLERANCE:
                problems.append(f"{name}: starts before predecessor {before} ends")
    # zero-duration subtasks could satisfy the inequalities around a cycle: forbid cycles
    state: dict[str, int] = {}

    def visit(node: str) -> bool:
        state[node] = 1
        for before in subtasks[node].get("after", []):
            if before in entries and (state.get(before) == 1
                                      or (before not in state and visit(before))):
                return True
        state[node] = 2
        return False

    if any(node not in state and visit(node) for node in entries):
        problems.append("scheduled subtasks contain a cycle of 'after'")
    return problems


def _check_robots(subtasks: Mapping[str, Any], entries: Mapping[str, Any],
                  robots: Mapping[str, Any], now: float) -> list[str]:
    problems = []
    work: dict[str, list[Mapping[str, Any]]] = defaultdict(list)
    for entry in entries.values():
        for robot_id in set(entry["robots"]):
            if robot_id in robots:
                work[robot_id].append(entry)
    for robot_id, jobs in work.items():
        robot = robots[robot_id]
        speed = float(robot["speed"])
        jobs.sort(key=lambda e: (float(e["start"]), float(e["end"])))
        place = list(robot["position"])
        free = max(now, float(robot.get("available", now)))
        for job in jobs:
            target = list(subtasks[job["subtask"]]["location"])
            arrive = free + _gap(place, target) / speed
            if float(job["start"]) < arrive - TOLERANCE:
                problems.append(
                    f"robot {robot_id}: cannot reach {job['subtask']} by {job['start']} "
                    f"(free at {free:.3f}, arrives {arrive:.3f})"
                )
            place, free = target, float(job["end"])
    return problems


def _check_budget_and_schemes(instance: Mapping[str, Any], subtasks: Mapping[str, Any],
                              entries: Mapping[str, Any]) -> list[str]:
    problems = []
    risk = sum(1.0 - float(subtasks[n].get("success", 1.0)) for n in entries)
    budget = float(instance.get("uncertainty_budget", len(subtasks)))
    if risk > budget + TOLERANCE:
        problems.append(f"summed failure probability {risk:.6f} exceeds the budget {budget}")
    schemes: dict[str, dict[str, list[str]]] = defaultdict(lambda: defaultdict(list))
    for s in subtasks.values():
        if s.get("task") is not None and s.get("scheme") is not None:
            schemes[s["task"]][s["scheme"]].append(s["id"])
    for task, by_scheme in schemes.items():
        touched = [k for k, members in by_scheme.items() if any(m in entries for m in members)]
        if len(touched) > 1:
            problems.append(f"task {task}: several schemes dispatched ({', '.join(touched)})")
        for scheme in touched:
            missing = [m for m in by_scheme[scheme] if m not in entries]
            if missing:
                problems.append(f"task {task}: scheme {scheme} dispatched without {missing}")
    return problems
