"""Group allocation for the cloud: allocation instances from what the cloud knows (pure).

Tasks, groups and placements are `ltlswarm.planners.allocation`'s own `Task`, `Group` and
`ScheduledTask` (the cloud builds tasks and groups from its state:
`CloudBase.to_allocate`, `CloudBase.group_views`). `allocate_batch` builds an
allocation instance from one batch mission, its tasks and the live groups, runs the
incremental tree search (`Allocator.solve`) with a time budget, and returns each task's
group and scheduled window. Tasks no live group can do (it lacks a required skill) are
left out before the search and returned as `unassignable` with the missing skills, so one
impossible task never blocks its batch. Groups start where their current queue ends
(`available_at`, `position`), so a new batch is appended to the groups' existing work.
No asyncio here: the cloud calls it in a worker thread (`asyncio.to_thread`).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from ltlswarm.planners.allocation.instance import Group, Instance, Mission, Options, Task
from ltlswarm.planners.allocation.search import Allocator
from ltlswarm.planners.allocation.timing import ScheduledTask


@dataclass(frozen=True)
class BatchAllocation:
    """Result of one allocation call."""

    placements: tuple[ScheduledTask, ...]  # in each group's order (by start)
    unassignable: dict[str, tuple[str, ...]]  # task id -> skills no live group has
    status: str  # the search's status (optimal, feasible, infeasible, unknown, empty)
    explanation: str = ""  # why nothing could be placed, when status is infeasible/unknown


def missing_skills(task: Task, groups: Sequence[Group]) -> tuple[str, ...]:
    """Skills the closest group lacks (empty when some group can do the task)."""
    if not groups:
        return tuple(sorted(task.skills))
    gaps = sorted((sorted(task.skills - g.skills) for g in groups), key=len)
    return tuple(gaps[0])


def allocate_batch(
    mission_id: str,
    formula: str,
    tasks: Sequence[Task],
    groups: Sequence[Group],
    *,
    budget_s: float = 0.5,
    seed: int = 0,
) -> BatchAllocation:
    """Allocate a batch mission's tasks to groups (see the module docstring)."""
    unassignable = {}
    for task in tasks:
        gap = missing_skills(task, groups)
        if gap:
            unassignable[task.id] = gap
    placeable = [t for t in tasks if t.id not in unassignable]
    if not placeable:
        return BatchAllocation((), unassignable, "empty")
    instance = Instance(
        missions=(Mission(mission_id, formula),) if formula != "true" else (),
        tasks=tuple(placeable),
        groups=tuple(groups),
        options=Options(seed=seed),
    )
    allocator = Allocator(instance)
    result = allocator.solve(budget=budget_s)
    if not result.feasible:
        reasons = "; ".join(f"{e.kind} {e.subject}: {e.message}" for e in result.explanations)
        return BatchAllocation((), unassignable, result.status, reasons or "no plan in budget")
    placements = [
        ScheduledTask(t.task_id, plan.group_id, float(t.start), float(t.end), float(t.travel))
        for plan in result.groups
        for t in sorted(plan.tasks, key=lambda s: s.start)
    ]
    return BatchAllocation(tuple(placements), unassignable, result.status)


def nearest_placements(tasks: Sequence[Task], groups: Sequence[Group]) -> tuple[ScheduledTask, ...]:
    """Fallback when the search returns no plan: each task to the capable group free first."""
    free = {g.id: (g.available_at, g.position) for g in groups}
    placements = []
    for task in tasks:
        capable = [g for g in groups if g.can_do(task)]
        if not capable:
            continue

        def finish(g: Group, task: Task = task) -> float:
            at, where = free[g.id]
            return at + g.travel_time(where, task.site) + task.duration

        chosen = min(capable, key=lambda g: (finish(g), g.id))
        end = finish(chosen)
        travel = chosen.travel_time(free[chosen.id][1], task.site)
        placements.append(ScheduledTask(task.id, chosen.id, end - task.duration, end, travel))
        free[chosen.id] = (end, task.site)
    return tuple(placements)


def best_group_for(
    task: Task, groups: Iterable[Group], *, budget_s: float = 0.2
) -> ScheduledTask | None:
    """The group that completes one task first (escalation); None if no group can."""
    capable = [g for g in groups if g.can_do(task)]
    if not capable:
        return None
    result = allocate_batch(
        f"escalate_{task.id}", f"F {task.proposition}", [task], capable, budget_s=budget_s
    )
    return result.placements[0] if result.placements else None


