"""Exhaustive oracle for tiny instances: the lexicographic optimum by brute force.

Independent of the models: it reads the raw instance JSON and re-implements the grid
(ceil to 0.1 s), the risk scaling and the dispatch weights from their definitions in
docs/assignment.md. It enumerates every dispatch set (per task: no scheme or one scheme in
full; per lone subtask: in or out), keeps those within the budget and closed under `after`,
and for the best value finds the least makespan, and among those the least priority-weighted
sum of end ticks (weight: the priority rounded, clamped to 1..100), over every choice of
robots per subtask and every order of the subtasks consistent with `after` (earliest starts
along that order: with positive durations every semi-active schedule arises from its start
order, and both levels are regular, so a semi-active schedule is optimal); with
`weighted_ends_first` the two levels are compared the other way round. Exponential:
meant for at most ~6 subtasks and ~3 robots.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any


def _ticks(seconds: float) -> int:
    return max(0, math.ceil(seconds * 10 - 1e-6))


def _risk(success: float) -> int:
    return max(0, math.ceil((1.0 - success) * 10_000 - 1e-6))


@dataclass(frozen=True)
class OracleAnswer:
    """Best dispatched value (integer weights), least makespan (ticks after `time`) and,
    at that makespan, least weighted sum of end ticks."""

    value: int
    makespan_ticks: int
    dispatched: frozenset[str]
    weighted_ends: int = 0


def _dispatch_sets(instance: Mapping[str, Any]) -> list[tuple[int, frozenset[str]]]:
    subtasks = instance["subtasks"]
    groups: dict[str, dict[str, list[str]]] = {}
    lone: list[Mapping[str, Any]] = []
    weight: dict[str, int] = {}
    for s in subtasks:
        w = max(1, round(float(s.get("priority", 1.0)) * 1000))
        if s.get("task") is not None and s.get("scheme") is not None:
            groups.setdefault(s["task"], {}).setdefault(s["scheme"], []).append(s["id"])
            weight[s["task"]] = max(weight.get(s["task"], 0), w)
        else:
            lone.append(s)
    choices: list[list[tuple[int, tuple[str, ...]]]] = []
    for task, schemes in groups.items():
        choices.append([(0, ())] + [(weight[task], tuple(m)) for m in schemes.values()])
    for s in lone:
        w = max(1, round(float(s.get("priority", 1.0)) * 1000))
        choices.append([(0, ()), (w, (s["id"],))])
    found = []
    for combo in itertools.product(*choices):
        value = sum(c[0] for c in combo)
        members = frozenset(m for c in combo for m in c[1])
        found.append((value, members))
    return found


def _admissible(instance: Mapping[str, Any], members: frozenset[str]) -> bool:
    by_id = {s["id"]: s for s in instance["subtasks"]}
    budget = math.floor(float(instance.get("uncertainty_budget", len(by_id))) * 10_000 + 1e-6)
    if sum(_risk(float(by_id[m].get("success", 1.0))) for m in members) > budget:
        return False
    return all(a in members for m in members for a in by_id[m].get("after", []))


def _end_weight(job: Mapping[str, Any]) -> int:
    return min(100, max(1, round(float(job.get("priority", 1.0)))))


def _better(cost: tuple[int, int], than: tuple[int, int] | None, flip: bool) -> bool:
    """`cost` (makespan, weighted ends) beats `than` (None: nothing yet); `flip` compares
    the weighted ends first."""
    return than is None or (cost[::-1] < than[::-1] if flip else cost < than)


def _least_cost(instance: Mapping[str, Any], members: frozenset[str], flip: bool
                ) -> tuple[int, int] | None:
    """Least (makespan, weighted sum of ends) over every order and crew choice, compared
    in that order, or the other way round with `flip`."""
    now = float(instance.get("time", 0.0))
    robots = instance["robots"]
    jobs = [s for s in instance["subtasks"] if s["id"] in members]
    crews = []
    for s in jobs:
        able = [r for r in range(len(robots)) if s["skill"] in robots[r]["skills"]]
        crews.append(list(itertools.combinations(able, int(s.get("robots", 1)))))
    best: tuple[int, int] | None = None
    for order in itertools.permutations(range(len(jobs))):
        seen: set[str] = set()
        consistent = True
        for j in order:
            if any(a not in seen for a in jobs[j].get("after", [])):
                consistent = False
                break
            seen.add(jobs[j]["id"])
        if not consistent:
            continue
        for crew in itertools.product(*crews):
            cost = _forward_pass(instance, now, jobs, order, crew)
            if _better(cost, best, flip):
                best = cost
    return best if jobs else (0, 0)


def _forward_pass(instance: Mapping[str, Any], now: float, jobs: list[Mapping[str, Any]],
                  order: tuple[int, ...], crew: tuple[tuple[int, ...], ...]
                  ) -> tuple[int, int]:
    robots = instance["robots"]
    free = [_ticks(max(0.0, float(r.get("available", now)) - now)) for r in robots]
    where: list[list[float] | None] = [None] * len(robots)
    end: dict[str, int] = {}
    span = summed = 0
    for j in order:
        job = jobs[j]
        begin = _ticks(max(0.0, float(job.get("release", now)) - now))
        for a in job.get("after", []):
            begin = max(begin, end[a])
        for r in crew[j]:
            previous = where[r]
            origin = previous if previous is not None else robots[r]["position"]
            gap = math.dist(origin[:2], job["location"][:2]) / float(robots[r]["speed"])
            begin = max(begin, free[r] + _ticks(gap))
        finish = begin + _ticks(float(job["duration"]))
        for r in crew[j]:
            free[r] = finish
            where[r] = job["location"]
        end[job["id"]] = finish
        span = max(span, finish)
        summed += _end_weight(job) * finish
    return span, summed


def solve_exhaustive(instance: Mapping[str, Any], *,
                     weighted_ends_first: bool = False) -> OracleAnswer:
    """The lexicographic optimum: highest dispatched value, least makespan, then least
    weighted sum of ends (those two swapped with `weighted_ends_first`)."""
    flip = weighted_ends_first
    candidates = sorted(_dispatch_sets(instance), key=lambda vm: -vm[0])
    best: OracleAnswer | None = None
    for value, members in candidates:
        if best is not None and value < best.value:
            break
        if not _admissible(instance, members):
            continue
        cost = _least_cost(instance, members, flip)
        if cost is None:  # not enough capable robots, or a cycle
            continue
        if _better(cost, None if best is None else (best.makespan_ticks, best.weighted_ends),
                   flip):
            best = OracleAnswer(value, cost[0], members, cost[1])
    assert best is not None  # the empty set is always admissible
    return best
