"""Group allocation for the cloud: allocation instances from what the cloud knows (pure).

`allocate_batch` builds a `planners.allocation` instance from one batch mission, its
tasks and the live groups, runs the incremental tree search (`Allocator.solve`) with a
time budget, and returns each task's group and scheduled window. Tasks no live group can
do (it lacks a required skill) are left out before the search and returned as
`unassignable` with the missing skills, so one impossible task never blocks its batch.
Groups start where their current queue ends (`available_at`, `position`), so a new batch
is appended to the groups' existing work. No asyncio here: the cloud calls it in a
worker thread (`asyncio.to_thread`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from planners.allocation.instance import Group, Instance, Mission, Options, Task
from planners.allocation.search import Allocator


@dataclass(frozen=True)
class GroupView:
    """One group as the allocator sees it (skills of its live members)."""

    group_id: str
    skills: frozenset[str]
    position: tuple[float, float]
    speed: float
    available_at: float = 0.0

    def travel_time(self, a: tuple[float, float], b: tuple[float, float]) -> float:
        """Straight-line travel time between two sites."""
        return math.hypot(a[0] - b[0], a[1] - b[1]) / max(self.speed, 1e-3)


@dataclass(frozen=True)
class TaskToAllocate:
    """One task instance with what the allocator needs."""

    task_id: str
    proposition: str
    site: tuple[float, float]
    duration: float
    skills: frozenset[str]
    task_type: str = ""


@dataclass(frozen=True)
class Placement:
    """Where the allocation put one task."""

    task_id: str
    group_id: str
    start: float
    end: float


@dataclass(frozen=True)
class BatchAllocation:
    """Result of one allocation call."""

    placements: tuple[Placement, ...]  # in each group's order (by start)
    unassignable: dict[str, tuple[str, ...]]  # task id -> skills no live group has
    status: str  # the search's status (optimal, feasible, infeasible, unknown, empty)
    explanation: str = ""  # why nothing could be placed, when status is infeasible/unknown


def missing_skills(task: TaskToAllocate, groups: Sequence[GroupView]) -> tuple[str, ...]:
    """Skills the closest group lacks (empty when some group can do the task)."""
    if not groups:
        return tuple(sorted(task.skills))
    gaps = sorted((sorted(task.skills - g.skills) for g in groups), key=len)
    return tuple(gaps[0])


def allocate_batch(
    mission_id: str,
    formula: str,
    tasks: Sequence[TaskToAllocate],
    groups: Sequence[GroupView],
    *,
    budget_s: float = 0.5,
    seed: int = 0,
) -> BatchAllocation:
    """Allocate a batch mission's tasks to groups (see the module docstring)."""
    unassignable = {}
    for task in tasks:
        gap = missing_skills(task, groups)
        if gap:
            unassignable[task.task_id] = gap
    placeable = [t for t in tasks if t.task_id not in unassignable]
    if not placeable:
        return BatchAllocation((), unassignable, "empty")
    instance = Instance(
        missions=(Mission(mission_id, formula),) if formula != "true" else (),
        tasks=tuple(
            Task(t.task_id, t.proposition, t.site, t.duration, t.skills, t.task_type or "")
            for t in placeable
        ),
        groups=tuple(
            Group(g.group_id, g.skills, g.position, max(g.speed, 1e-3), g.available_at)
            for g in groups
        ),
        options=Options(seed=seed),
    )
    allocator = Allocator(instance)
    result = allocator.solve(budget=budget_s)
    if not result.feasible:
        reasons = "; ".join(f"{e.kind} {e.subject}: {e.message}" for e in result.explanations)
        return BatchAllocation((), unassignable, result.status, reasons or "no plan in budget")
    placements = [
        Placement(t.task_id, plan.group_id, float(t.start), float(t.end))
        for plan in result.groups
        for t in sorted(plan.tasks, key=lambda s: s.start)
    ]
    return BatchAllocation(tuple(placements), unassignable, result.status)


def nearest_placements(
    tasks: Sequence[TaskToAllocate], groups: Sequence[GroupView]
) -> tuple[Placement, ...]:
    """Fallback when the search returns no plan: each task to the capable group free first."""
    free = {g.group_id: (g.available_at, g.position) for g in groups}
    placements = []
    for task in tasks:
        capable = [g for g in groups if task.skills <= g.skills]
        if not capable:
            continue

        def finish(g: GroupView, task: TaskToAllocate = task) -> float:
            at, where = free[g.group_id]
            return at + g.travel_time(where, task.site) + task.duration

        chosen = min(capable, key=lambda g: (finish(g), g.group_id))
        end = finish(chosen)
        placements.append(Placement(task.task_id, chosen.group_id, end - task.duration, end))
        free[chosen.group_id] = (end, task.site)
    return tuple(placements)


def best_group_for(
    task: TaskToAllocate, groups: Iterable[GroupView], *, budget_s: float = 0.2
) -> Placement | None:
    """The group that completes one task first (escalation); None if no group can."""
    capable = [g for g in groups if task.skills <= g.skills]
    if not capable:
        return None
    result = allocate_batch(
        f"escalate_{task.task_id}", f"F {task.proposition}", [task], capable, budget_s=budget_s
    )
    return result.placements[0] if result.placements else None


def queue_end(
    windows: Iterable[tuple[float, tuple[float, float]]], now: float, base: tuple[float, float]
) -> tuple[float, tuple[float, float]]:
    """When and where a group is free: the end and site of its latest open task, or now/base."""
    latest = max(windows, key=lambda w: w[0], default=None)
    if latest is None or latest[0] <= now or not math.isfinite(latest[0]):
        return now, base
    return latest[0], latest[1]
